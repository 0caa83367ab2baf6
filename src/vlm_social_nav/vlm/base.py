"""The one small protocol every VLM backend implements, its errors, and the spec registry.

A backend is chosen by a spec string `SCHEME[:ARG]` (`openai:gpt-4o`, `hf:/models/llava`,
`replay:log.jsonl`, `oracle`). Each backend module registers its scheme with
`@register_backend("scheme")` (optionally with the pydantic model of its options);
`make_backend(spec)` builds one. A backend is one file in this package: the registry imports
the package's modules on the first look-up, and a scheme registered twice is an error.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
from pydantic import BaseModel

from vlm_social_nav.registry import Registry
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
BACKENDS: Registry[BackendFactory] = Registry("VLM backend scheme", package="vlm_social_nav.vlm")
BACKEND_OPTIONS: Registry[type[BaseModel]] = Registry("VLM backend options model")


def register_backend(
    scheme: str, options: type[BaseModel] | None = None
) -> Callable[[BackendFactory], BackendFactory]:
    """Register a factory `f(arg: str, **options) -> VLMBackend` under `scheme`.

    `options`: the pydantic model of the factory's keyword options, when it has one; callers
    ask it what the backend accepts (the policy gives a backend with a `rules` option the
    advisor's rule set) instead of checking the scheme's name. A taken scheme is an error.
    """

    def decorate(factory: BackendFactory) -> BackendFactory:
        BACKENDS.add(scheme, factory)
        if options is not None:
            BACKEND_OPTIONS.add(scheme, options)
        return factory

    return decorate


def backend_schemes() -> list[str]:
    return BACKENDS.names()


def backend_options_model(spec: str) -> type[BaseModel] | None:
    """The options model the backend of `spec` registered, or None (it declared none)."""
    scheme = _scheme(spec)
    return BACKEND_OPTIONS.get(scheme) if scheme in BACKEND_OPTIONS else None


def make_backend(spec: str, **options: Any) -> VLMBackend:
    """Build the backend named by `spec` ("scheme" or "scheme:arg").

    Raises ValueError naming the allowed schemes for an unknown or malformed spec.
    """
    return BACKENDS.get(_scheme(spec))(spec.partition(":")[2], **options)


def _scheme(spec: str) -> str:
    """The scheme of `spec`; ValueError naming the allowed schemes when none is registered."""
    scheme = spec.partition(":")[0]
    if scheme not in BACKENDS:
        raise ValueError(
            f"unknown VLM spec {spec!r}: the scheme must be one of {backend_schemes()} "
            "(for example 'openai:gpt-4o', 'hf:/path/to/model', 'replay:log.jsonl', 'oracle')"
        )
    return scheme
