"""A fault-injecting wrapper around any backend, for tests and robustness benchmarks.

`FaultyVLM(inner, latency_s=3.0, error_rate=0.1, seed=1)` adds latency (fixed, plus a uniform
draw up to `latency_jitter_s`; or drawn per query from a distribution, `latency_distribution`),
stalls (the call takes `stall_s`, far past any sane timeout),
HTTP errors, nonsense answers and wrong answers (a well-formed "Move DIRECTION with SPEED" other
than the inner backend's) at the given rates. Every query draws the same seven numbers
from one `numpy.random.Generator(seed)`, so the faults of a run are a pure function of the
seed and of the order of the queries.

On simulated time (`VLMRequest.simulated`, the advisor's "simulated" mode) nothing sleeps: the
drawn delay is reported in `VLMReply.latency_s` (and as `latency_s` on a raised error), and
the advisor releases the answer when the simulated clock gets there. On a real clock the
wrapper sleeps the delay.

As a spec: `faulty:INNER_SPEC?key=value&...`, e.g. `faulty:oracle?latency_s=3&error_rate=0.2`.

Latency distributions (`latency_distribution`, written as `parse_latency` reads them, the forms
`vsn sweep --latencies` takes):
- `SECONDS` ("fixed"): every query takes latency_s (+ the jitter);
- `lognormal:MEDIAN_S:SIGMA`: latency_s * exp(SIGMA * z), z standard normal: median
  MEDIAN_S [s], SIGMA the standard deviation of ln(latency) [-] (0.4: half the queries within
  about x/1.3 of the median, 95 % within x/2.2); a VLM's latency is skewed this way;
- `uniform:LO_S:HI_S`: uniform in [LO_S, HI_S) [s].
The draw uses the query's first uniform number (the one the jitter uses), so a distribution
changes no other fault of a seeded run.
"""

from __future__ import annotations

import math
import threading
import time
from statistics import NormalDist
from typing import Any, Literal

import numpy as np
from pydantic import ConfigDict, Field, model_validator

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
    reads_image,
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
        0.0,
        ge=0,
        description="extra latency drawn uniformly in [0, latency_jitter_s) [s] (fixed "
        "latency only)",
    )
    latency_distribution: Literal["fixed", "lognormal", "uniform"] = Field(
        "fixed",
        description="how each query's latency is drawn: fixed (latency_s + jitter, the "
        "default), lognormal (median latency_s, latency_sigma) or uniform (latency_s to "
        "latency_high_s); see the module docstring",
    )
    latency_sigma: float = Field(
        0.0,
        ge=0,
        le=3,
        description="lognormal: standard deviation of ln(latency) [-]; default 0",
    )
    latency_high_s: float = Field(
        0.0, ge=0, description="uniform: the upper end of the latency, >= latency_s [s]"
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

    @model_validator(mode="after")
    def _distribution_fields(self) -> FaultConfig:
        kind = self.latency_distribution
        if kind != "fixed" and self.latency_jitter_s:
            raise ValueError(f"latency_jitter_s applies to a fixed latency, not to {kind}")
        if kind == "uniform" and self.latency_high_s < self.latency_s:
            raise ValueError(
                f"uniform latency: latency_high_s={self.latency_high_s:g} must be >= "
                f"latency_s={self.latency_s:g}"
            )
        return self

    def draw_latency(self, u: float) -> float:
        """The latency [s] of a query whose uniform draw in [0, 1) is `u`."""
        if self.latency_distribution == "lognormal":
            z = NormalDist().inv_cdf(min(max(u, 1e-12), 1.0 - 1e-12))
            return self.latency_s * math.exp(self.latency_sigma * z)
        if self.latency_distribution == "uniform":
            return self.latency_s + (self.latency_high_s - self.latency_s) * u
        return self.latency_s + self.latency_jitter_s * u


# the forms a latency spec takes (parse_latency, vsn sweep --latencies)
LATENCY_FORMS = "SECONDS, lognormal:MEDIAN_S:SIGMA, uniform:LO_S:HI_S"
MAX_LATENCY_S = 3600.0  # [s] the largest latency (fixed, median or bound) a spec may give


def parse_latency(text: str | float) -> dict[str, Any]:
    """A latency spec -> the FaultConfig fields that give it (module docstring: the forms).

    ValueError, one line naming the value and the allowed forms, for anything else, and for
    seconds outside [0, MAX_LATENCY_S] or a sigma outside [0, 3]."""
    spec = str(text).strip()
    bad = f"latency {spec!r} is not one of {LATENCY_FORMS} (seconds in [0, {MAX_LATENCY_S:g}])"
    kind, *args = spec.split(":")
    try:
        numbers = [float(kind)] if not args else [float(a) for a in args]
    except ValueError:
        raise ValueError(bad) from None
    if not all(math.isfinite(x) for x in numbers):
        raise ValueError(bad)
    if not args:
        fields: dict[str, Any] = {"latency_s": numbers[0]}
        seconds = numbers
    elif kind == "lognormal" and len(numbers) == 2:
        fields = {"latency_distribution": "lognormal", "latency_s": numbers[0]}
        fields["latency_sigma"] = numbers[1]
        seconds = numbers[:1]
        if not 0.0 <= numbers[1] <= 3.0:
            raise ValueError(f"{bad}: SIGMA must be in [0, 3]")
    elif kind == "uniform" and len(numbers) == 2:
        fields = {"latency_distribution": "uniform", "latency_s": numbers[0]}
        fields["latency_high_s"] = numbers[1]
        seconds = numbers
        if numbers[1] < numbers[0]:
            raise ValueError(f"{bad}: HI_S must be >= LO_S")
    else:
        raise ValueError(bad)
    if not all(0.0 <= x <= MAX_LATENCY_S for x in seconds):
        raise ValueError(bad)
    return fields


def latency_label(fields: dict[str, Any]) -> str:
    """The canonical spec of `parse_latency`'s fields: "3", "lognormal:2.5:0.4", "uniform:1:4"."""
    kind = fields.get("latency_distribution", "fixed")
    if kind == "lognormal":
        return f"lognormal:{fields['latency_s']:g}:{fields['latency_sigma']:g}"
    if kind == "uniform":
        return f"uniform:{fields['latency_s']:g}:{fields['latency_high_s']:g}"
    return f"{fields['latency_s']:g}"


class FaultyVLM:
    """Wraps `inner`; see the module docstring."""

    def __init__(self, inner: VLMBackend, **faults: Any) -> None:
        self.inner = inner
        self.config = FaultConfig(**faults)
        self.name = f"faulty:{inner.name}"
        self.reads_image = reads_image(inner)
        self._rng = np.random.default_rng(self.config.seed)
        self._lock = threading.Lock()

    def _draw(self) -> tuple[float, bool, bool, bool, int, bool, int]:
        with self._lock:
            u = self._rng.random(5)
            pick = int(self._rng.integers(len(NONSENSE_ANSWERS)))
            wrong_pick = int(self._rng.integers(len(VALID_ANSWERS) - 1))
        c = self.config
        delay = c.draw_latency(float(u[0]))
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
