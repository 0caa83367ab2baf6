"""The one small protocol every VLM backend implements, its errors, and the spec registry.

A backend is chosen by a spec string `SCHEME[:ARG]` (`openai:gpt-4o`, `hf:/models/llava`,
`replay:log.jsonl`, `oracle`). Each backend module registers its scheme with
`@register_backend("scheme")`; `make_backend(spec)` builds one.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from vlm_social_nav.types import SceneDescription


@dataclass(frozen=True)
class VLMRequest:
    """One question to a VLM: the prompt and the robot's camera frame."""

    prompt: str
    image: np.ndarray | None = None  # HxWx3 uint8 RGB
    scene: SceneDescription | None = None  # simulator ground truth; only `oracle` reads it
    # True when the caller runs on simulated time (the advisor's "simulated" mode): backends
    # that add delay (fault injection, replay) report it in VLMReply.latency_s, never sleep.
    simulated: bool = False


@dataclass(frozen=True)
class VLMReply:
    """A VLM's raw answer and how long it took."""

    text: str
    latency_s: float  # [s]: measured for real backends, simulated by the fault injector


class VLMError(Exception):
    """A VLM query failed. `kind` names the failure for the advisor's statistics."""

    kind = "error"


class VLMTimeout(VLMError):
    kind = "timeout"


class VLMHTTPError(VLMError):
    kind = "http_error"


class VLMConnectionError(VLMError):
    kind = "connection_error"


@runtime_checkable
class VLMBackend(Protocol):
    """Answers a prompt about an image. May block; the advisor calls it off the control thread."""

    name: str

    def query(self, request: VLMRequest) -> VLMReply: ...


BackendFactory = Callable[..., VLMBackend]
_REGISTRY: dict[str, BackendFactory] = {}


def register_backend(scheme: str) -> Callable[[BackendFactory], BackendFactory]:
    """Register a factory `f(arg: str, **options) -> VLMBackend` under `scheme`."""

    def decorate(factory: BackendFactory) -> BackendFactory:
        _REGISTRY[scheme] = factory
        return factory

    return decorate


def _import_backend_modules() -> None:
    """Import every module of this package once, so each registers its scheme.

    Adding a backend is adding one file: nothing else lists the backends.
    """
    import importlib
    import pkgutil

    import vlm_social_nav.vlm as package

    for info in pkgutil.iter_modules(package.__path__):
        importlib.import_module(f"{package.__name__}.{info.name}")


def backend_schemes() -> list[str]:
    _import_backend_modules()
    return sorted(_REGISTRY)


def make_backend(spec: str, **options: Any) -> VLMBackend:
    """Build the backend named by `spec` ("scheme" or "scheme:arg").

    Raises ValueError naming the allowed schemes for an unknown or malformed spec.
    """
    _import_backend_modules()
    scheme, _, arg = spec.partition(":")
    if scheme not in _REGISTRY:
        raise ValueError(
            f"unknown VLM spec {spec!r}: the scheme must be one of {backend_schemes()} "
            "(for example 'openai:gpt-4o', 'hf:/path/to/model', 'replay:log.jsonl', 'oracle')"
        )
    return _REGISTRY[scheme](arg, **options)
