"""A fault-injecting wrapper around any backend, for tests and robustness benchmarks.

`FaultyVLM(inner, latency_s=3.0, error_rate=0.1, seed=1)` adds latency (fixed, plus a uniform
draw up to `latency_jitter_s`), stalls (the call takes `stall_s`, far past any sane timeout),
HTTP errors, nonsense answers and wrong answers (a well-formed "Move DIRECTION with SPEED" other
than the inner backend's) at the given rates. Every query draws the same seven numbers
from one `numpy.random.Generator(seed)`, so the faults of a run are a pure function of the
seed and of the order of the queries.

On simulated time (`VLMRequest.simulated`, the advisor's "simulated" mode) nothing sleeps: the
drawn delay is reported in `VLMReply.latency_s` (and as `latency_s` on a raised error), and
the advisor releases the answer when the simulated clock gets there. On a real clock the
wrapper sleeps the delay.

As a spec: `faulty:INNER_SPEC?key=value&...`, e.g. `faulty:oracle?latency_s=3&error_rate=0.2`.
"""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np
from pydantic import ConfigDict, Field

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.types import DIRECTIONS, SPEEDS
from vlm_social_nav.vlm.base import (
    VLMBackend,
    VLMHTTPError,
    VLMReply,
    VLMRequest,
    VLMTimeout,
    is_deterministic,
    make_backend,
    register_backend,
)

NONSENSE_ANSWERS: tuple[str, ...] = (
    "I'm sorry, I can't help with that.",
    "The image shows a hallway.",
    "Move left with stop. Move right with speed up.",
    "Move DIRECTION with SPEED",
    "",
    "%%%% ### 42",
    "options for DIRECTION: left, straight, right",
)

# Every well-formed answer, the pool wrong answers are drawn from.
VALID_ANSWERS: tuple[str, ...] = tuple(f"Move {d} with {s}" for d in DIRECTIONS for s in SPEEDS)


class FaultConfig(FiniteModel):
    """What to inject; rates are probabilities per query."""

    model_config = ConfigDict(extra="forbid")

    latency_s: float = Field(0.0, ge=0, description="fixed latency added to every query [s]")
    latency_jitter_s: float = Field(
        0.0, ge=0, description="extra latency drawn uniformly in [0, latency_jitter_s) [s]"
    )
    timeout_rate: float = Field(
        0.0, ge=0, le=1, description="probability that a query stalls for stall_s"
    )
    stall_s: float = Field(
        60.0, gt=0, description="how long a stalled query takes before it fails [s]"
    )
    error_rate: float = Field(0.0, ge=0, le=1, description="probability of an HTTP 500 error")
    nonsense_rate: float = Field(
        0.0, ge=0, le=1, description="probability that the answer is replaced by nonsense"
    )
    wrong_rate: float = Field(
        0.0,
        ge=0,
        le=1,
        description="probability that the answer is replaced by a well-formed but different "
        "'Move DIRECTION with SPEED' (drawn uniformly from the other 11)",
    )
    seed: int = Field(0, description="seed of the fault draws")


class FaultyVLM:
    """Wraps `inner`; see the module docstring."""

    def __init__(self, inner: VLMBackend, **faults: Any) -> None:
        self.inner = inner
        self.config = FaultConfig(**faults)
        self.name = f"faulty:{inner.name}"
        self._rng = np.random.default_rng(self.config.seed)
        self._lock = threading.Lock()

    def _draw(self) -> tuple[float, bool, bool, bool, int, bool, int]:
        with self._lock:
            u = self._rng.random(5)
            pick = int(self._rng.integers(len(NONSENSE_ANSWERS)))
            wrong_pick = int(self._rng.integers(len(VALID_ANSWERS) - 1))
        c = self.config
        delay = c.latency_s + c.latency_jitter_s * float(u[0])
        return (
            delay,
            u[1] < c.timeout_rate,
            u[2] < c.error_rate,
            u[3] < c.nonsense_rate,
            pick,
            u[4] < c.wrong_rate,
            wrong_pick,
        )

    def query(self, request: VLMRequest) -> VLMReply:
        delay, stall, error, nonsense, pick, wrong, wrong_pick = self._draw()
        wait = not request.simulated
        if stall:
            if not wait:
                return VLMReply(text="", latency_s=self.config.stall_s)
            time.sleep(self.config.stall_s)
            raise VLMTimeout(f"{self.name}: injected stall of {self.config.stall_s:g} s")
        if error:
            if wait:
                time.sleep(delay)
            exc = VLMHTTPError(f"{self.name}: injected HTTP 500 Internal Server Error")
            exc.latency_s = delay  # type: ignore[attr-defined]
            raise exc
        reply = self.inner.query(request)
        if wait:
            time.sleep(delay)
        text = reply.text
        if nonsense:
            text = NONSENSE_ANSWERS[pick]
        elif wrong:
            text = wrong_answer(reply.text, wrong_pick)
        return VLMReply(text=text, latency_s=reply.latency_s + delay)


def wrong_answer(right: str, pick: int) -> str:
    """The `pick`-th (0..10) well-formed answer other than `right`.

    `right` is matched by its exact format, case and spaces aside; an answer in another format
    (prose) excludes nothing, so then any of the 12 may come, index `pick`.
    """
    normal = " ".join(right.lower().split()).rstrip(".")
    others = [a for a in VALID_ANSWERS if a.lower() != normal]
    return others[pick % len(others)]


def _parse_value(text: str) -> Any:
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return text


def _inner_spec(arg: str) -> str:
    return arg.rpartition("?")[0] if "?" in arg else arg


def _deterministic(arg: str) -> bool:
    """The faults are drawn from a seeded generator: as deterministic as the inner backend."""
    return is_deterministic(_inner_spec(arg))


@register_backend("faulty", options=FaultConfig, deterministic=_deterministic)
def make_faulty(arg: str, **options: Any) -> FaultyVLM:
    """`faulty:INNER_SPEC?key=value&...`; keyword options override the query string."""
    inner_spec, _, query = arg.rpartition("?") if "?" in arg else (arg, "", "")
    if not inner_spec:
        raise ValueError("VLM spec 'faulty:INNER_SPEC?key=value' needs an inner spec")
    faults: dict[str, Any] = {}
    for pair in filter(None, query.split("&")):
        key, sep, value = pair.partition("=")
        if not sep or key not in FaultConfig.model_fields:
            raise ValueError(
                f"VLM spec 'faulty:{arg}': {pair!r} is not key=value with a key in "
                f"{sorted(FaultConfig.model_fields)}"
            )
        faults[key] = _parse_value(value)
    faults.update(options)
    return FaultyVLM(make_backend(inner_spec), **faults)
