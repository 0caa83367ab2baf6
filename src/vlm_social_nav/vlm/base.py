"""The one small protocol every VLM backend implements, its errors, and the spec registry.

A backend is chosen by a spec string `SCHEME[:ARG]` (`openai:gpt-4o`, `hf:/models/llava`,
`replay:log.jsonl`, `oracle`). Each backend module registers its scheme with
`@register_backend("scheme")` (optionally with the pydantic model of its options);
`make_backend(spec)` builds one. A backend is one file in this package: the registry imports
the package's modules on the first look-up, and a scheme registered twice is an error.

A backend also declares whether it is deterministic (`register_backend(..., deterministic=)`):
the same questions get the same answers with the same reported latency (oracle, replay,
fault injection over either). A real VLM is not: its answers vary and its measured latency
feeds the simulated clock, so the bench and `vsn run` log its queries by default
(`is_deterministic`), for `replay:` to reproduce the run exactly.

Whatever a backend returns goes through `bound_reply` before anyone parses, logs or prints it
(the advisor's worker, `vsn ask`): the values of secret environment variables are redacted
(`vlm_social_nav.secrets`, a server may echo the API key) and the text is cut to
`max_answer_chars` characters (default `DEFAULT_MAX_ANSWER_CHARS`); the characters cut are
counted in `VLMReply.dropped_chars`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, Protocol, runtime_checkable

import numpy as np
from pydantic import BaseModel, ValidationError

from vlm_social_nav.io import InputError, format_validation_error
from vlm_social_nav.registry import Registry
from vlm_social_nav.secrets import redact
from vlm_social_nav.types import RobotState, SceneDescription, TrackedPerson


@dataclass(frozen=True)
class VLMRequest:
    """One question to a VLM: the prompt and the robot's camera frame."""

    prompt: str
    image: np.ndarray | None = None  # HxWx3 uint8 RGB
    scene: SceneDescription | None = None  # simulator ground truth; only `oracle` reads it
    # True when the caller runs on simulated time (the advisor's "simulated" mode): backends
    # that add delay (fault injection, replay) report it in VLMReply.latency_s, never sleep.
    simulated: bool = False
    # The caller's own deadline for this query (the advisor's query_timeout_s) [s]: a backend
    # that can stop waiting sooner does (openai: min(its timeout_s, this)). None: its own only.
    timeout_s: float | None = None
    # The tracked people (world frame) and the robot's state the prompt was made from (the
    # advisor's; None where there is no tracker, e.g. `vsn ask`): the "People around you"
    # lines in numbers. A real VLM reads the prompt's words; the `student` reads these.
    people: tuple[TrackedPerson, ...] | None = None
    state: RobotState | None = None


@dataclass(frozen=True)
class VLMReply:
    """A VLM's raw answer and how long it took."""

    text: str
    latency_s: float  # [s]: measured for real backends, simulated by the fault injector
    # characters of the answer dropped by the caps (`bound_reply`, a backend's body cap) [chars]
    dropped_chars: int = 0


DEFAULT_MAX_ANSWER_CHARS = 4096  # answer text kept for parsing, logs and records [characters]


def bound_reply(reply: VLMReply, max_chars: int = DEFAULT_MAX_ANSWER_CHARS) -> VLMReply:
    """`reply` with its text redacted (`secrets.redact`) and cut to `max_chars` characters;
    the characters cut are added to `dropped_chars`. Redaction comes first, so that a key
    across the cut is never half kept."""
    text = redact(reply.text)
    if len(text) <= max_chars and text == reply.text:
        return reply
    dropped = max(len(text) - max_chars, 0)
    return replace(reply, text=text[:max_chars], dropped_chars=reply.dropped_chars + dropped)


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


def reads_image(backend: VLMBackend) -> bool:
    """Does `backend` look at `VLMRequest.image`? True unless it declares `reads_image =
    False` (the oracle reads only the simulator's scene): the advisor then sends no frame,
    so the simulator renders none for it."""
    return bool(getattr(backend, "reads_image", True))


BackendFactory = Callable[..., VLMBackend]
BACKENDS: Registry[BackendFactory] = Registry("VLM backend scheme", package="vlm_social_nav.vlm")
BACKEND_OPTIONS: Registry[type[BaseModel]] = Registry("VLM backend options model")
# scheme -> f(arg) -> bool: does the backend of "scheme:arg" answer deterministically?
BACKEND_DETERMINISM: Registry[Callable[[str], bool]] = Registry("VLM backend determinism")


def register_backend(
    scheme: str,
    options: type[BaseModel] | None = None,
    deterministic: bool | Callable[[str], bool] = False,
) -> Callable[[BackendFactory], BackendFactory]:
    """Register a factory `f(arg: str, **options) -> VLMBackend` under `scheme`.

    `options`: the pydantic model of the factory's keyword options, when it has one; callers
    ask it what the backend accepts (the policy gives a backend with a `rules` option the
    advisor's rule set) instead of checking the scheme's name. `deterministic`: True when the
    same questions always get the same answers and reported latencies, or a function of the
    spec's argument (a wrapper is as deterministic as what it wraps); default False, the safe
    side (a real VLM: its queries are logged). A taken scheme is an error.
    """

    def decorate(factory: BackendFactory) -> BackendFactory:
        BACKENDS.add(scheme, factory)
        if options is not None:
            BACKEND_OPTIONS.add(scheme, options)
        if callable(deterministic):
            BACKEND_DETERMINISM.add(scheme, deterministic)
        else:
            BACKEND_DETERMINISM.add(scheme, _constant(bool(deterministic)))
        return factory

    return decorate


def _constant(value: bool) -> Callable[[str], bool]:
    def answer(arg: str) -> bool:
        return value

    return answer


def is_deterministic(spec: str) -> bool:
    """True when the backend of `spec` answers the same questions with the same text and the
    same reported latency every time (so a simulated episode with it is reproducible from
    its seed); False for a real VLM, or a backend that declared nothing."""
    scheme = _scheme(spec)
    if scheme not in BACKEND_DETERMINISM:
        return False
    return BACKEND_DETERMINISM.get(scheme)(spec.partition(":")[2])


def backend_schemes() -> list[str]:
    return BACKENDS.names()


def backend_options_model(spec: str) -> type[BaseModel] | None:
    """The options model the backend of `spec` registered, or None (it declared none)."""
    scheme = _scheme(spec)
    return BACKEND_OPTIONS.get(scheme) if scheme in BACKEND_OPTIONS else None


def make_backend(spec: str, **options: Any) -> VLMBackend:
    """Build the backend named by `spec` ("scheme" or "scheme:arg").

    Raises ValueError naming the allowed schemes for an unknown or malformed spec, and an
    InputError naming the spec and the field for options its model rejects (NaN, a typo).
    """
    factory = BACKENDS.get(_scheme(spec))
    try:
        return factory(spec.partition(":")[2], **options)
    except ValidationError as exc:
        model = backend_options_model(spec)  # lists the allowed keys when it is the one
        model = model if model is not None and model.__name__ == exc.title else None
        raise InputError(format_validation_error(f"VLM {spec!r}", exc, model)) from None


def _scheme(spec: str) -> str:
    """The scheme of `spec`; ValueError naming the allowed schemes when none is registered."""
    scheme = spec.partition(":")[0]
    if scheme not in BACKENDS:
        raise ValueError(
            f"unknown VLM spec {spec!r}: the scheme must be one of {backend_schemes()} "
            "(for example 'openai:gpt-4o', 'hf:/path/to/model', 'replay:log.jsonl', 'oracle')"
        )
    return scheme
