"""What drives the robot: a policy maps an Observation to a Command, one control tick at a time.

Policies register by name (`@register_policy("dwa")`); `make_policy(name, **options)` builds
one. Adding a policy is adding one module to this package.
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

from vlm_social_nav.types import Command, Observation, StepInfo


@runtime_checkable
class Policy(Protocol):
    name: str

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode (clear advice, histories); `seed` for any randomness."""

    def act(self, obs: Observation) -> Command:
        """Return the command for this tick. Must return promptly; never waits for a VLM."""

    def step_info(self) -> StepInfo:
        """What the last tick saw and did (detections, advice, query events) for the records."""

    def close(self) -> None:
        """Release threads, models, files."""


PolicyFactory = Callable[..., Policy]
_REGISTRY: dict[str, PolicyFactory] = {}


def register_policy(name: str) -> Callable[[PolicyFactory], PolicyFactory]:
    def decorate(factory: PolicyFactory) -> PolicyFactory:
        _REGISTRY[name] = factory
        return factory

    return decorate


def _import_policy_modules() -> None:
    import vlm_social_nav.policies as package

    for info in pkgutil.iter_modules(package.__path__):
        importlib.import_module(f"{package.__name__}.{info.name}")


def policy_names() -> list[str]:
    _import_policy_modules()
    return sorted(_REGISTRY)


def make_policy(name: str, **options: Any) -> Policy:
    """Build the policy registered as `name`; ValueError names the allowed ones."""
    _import_policy_modules()
    if name not in _REGISTRY:
        raise ValueError(f"unknown policy {name!r}: allowed are {sorted(_REGISTRY)}")
    return _REGISTRY[name](**options)
