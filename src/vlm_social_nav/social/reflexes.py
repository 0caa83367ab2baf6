"""Reflexes (beyond the paper): precautions that start at the tick perception sees a cue.

A slow VLM answers seconds after a cue appears; a reflex acts at once. Each reflex rule is one
small unit registered by name (`@register_reflex("name")`, like the planner's critics), with
its own pydantic config: when it fires (from this tick's detections, the tracked people and
the robot's state, nothing else) and the precaution it asks for, as a "Move DIRECTION with
SPEED" behaviour that goes through eq. 3 like an answer (from the speed at the cue's onset).
Its urgency orders cues for pre-emption (`social.advisor`): gesture 3 > person approaching 2 >
door in use 1 > person 0.

Rules (defaults in their configs):

- `gesture`: a `gesture` detection (score >= the advisor's `min_score`) -> "straight with
  stop"; it overrides VLM advice asked before the gesture appeared (a stop is the safe side).
- `approach`: a tracked person walking toward the robot (speed toward it >= `min_speed`) and
  head-on (against the robot's heading, sideways at most `head_on_ratio` times as fast),
  within `range`, whose constant-velocity closest approach to the moving robot comes within
  `clearance` in at most `ttca_s` -> "slow down" on the rule set's side.
- `door`: a `door` detection and a tracked person ahead within `range` walking toward the
  robot (>= `min_speed`) whom the robot would meet within `horizon_s` (distance over the
  closing speed): the door is in use -> "straight with stop" (wait outside). Firm, like the
  gesture's.

A reflex acts while its cue lasts (and `hold_s` after), over VLM advice asked before the cue
appeared (`overrides_vlm`); an answer to a question asked after it replaces the reflex, except
that a `firm` rule's reflex (the gesture's and the door's, by default) gives way only to an
answer that asks no more speed than it does: with 10 % wrong answers, one "right with constant"
arriving just after a stop gesture would otherwise carry the robot past the gesturing person,
and a student's "right with slow down" at a door in use carried the robot into the door toward
the person coming through (docs/eval.md, "A door in use is a firm stop").

Imports: `vlm_social_nav.types`, `vlm_social_nav.finite` and pydantic only.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

from pydantic import ConfigDict, Field

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.types import Behavior, Detection, RobotState, Speed, TrackedPerson

# Urgency of the detection kinds (a reflex rule has its own): gesture > door > person.
CUE_URGENCY: dict[str, int] = {"gesture": 3, "door": 1, "person": 0}


class ReflexRuleConfig(FiniteModel):
    """What every reflex rule has: the precaution, and how long it outlives its cue."""

    model_config = ConfigDict(extra="forbid")

    direction: Literal["left", "straight", "right", "rules"] = Field(
        "straight",
        description="DIRECTION of the precaution; 'rules': the rule set's passing side "
        "(right, left with the left-hand rules)",
    )
    speed: Speed = Field("stop", description="SPEED of the precaution (eq. 3 at the cue's onset)")
    hold_s: float = Field(
        0.5, ge=0, description="the reflex lasts this long after its cue was last seen [s]"
    )
    overrides_vlm: bool = Field(
        True,
        description="True: acts over VLM advice asked before the cue appeared (the VLM did "
        "not know of it); False: only while no VLM advice is in force",
    )
    firm: bool = Field(
        False,
        description="True: while the cue lasts, an answer replaces the reflex only if it asks "
        "no more speed (v_h no higher than the reflex's): a wrong 'constant' cannot call off "
        "a stop gesture; False: any answer asked after the cue appeared replaces it",
    )


@dataclass(frozen=True)
class ReflexContext:
    """What a rule sees at one tick (world frame for the state and the tracks)."""

    detections: Sequence[Detection]
    people: Sequence[TrackedPerson]
    state: RobotState
    min_score: float  # detection confidence gate (the advisor's)


class ReflexRule:
    """One reflex: `fires(context)` says whether its cue is present this tick."""

    name: ClassVar[str] = ""
    urgency: ClassVar[int] = 0
    cue: ClassVar[str] = ""  # the kind of cue it is about ("gesture", "person", "door")
    config_type: ClassVar[type[ReflexRuleConfig]] = ReflexRuleConfig

    def __init__(self, config: ReflexRuleConfig) -> None:
        self.config = config

    def fires(self, context: ReflexContext) -> bool:
        raise NotImplementedError

    def behavior(self, side: Literal["left", "right"]) -> Behavior:
        """The precaution; `side` is the rule set's passing side."""
        direction = side if self.config.direction == "rules" else self.config.direction
        return Behavior(direction=direction, speed=self.config.speed)


_REFLEXES: dict[str, type[ReflexRule]] = {}


def register_reflex(name: str) -> Callable[[type[ReflexRule]], type[ReflexRule]]:
    def register(cls: type[ReflexRule]) -> type[ReflexRule]:
        cls.name = name
        _REFLEXES[name] = cls
        return cls

    return register


def reflex_names() -> list[str]:
    return sorted(_REFLEXES)


def make_reflexes(configs: dict[str, dict[str, Any]], where: str) -> list[ReflexRule]:
    """The rules named in `configs` (name -> mapping of its config's fields), in that order."""
    rules = []
    for name, options in configs.items():
        cls = _REFLEXES.get(name)
        if cls is None:
            raise ValueError(f"{where} has reflex {name!r}; allowed are {reflex_names()}")
        try:
            rules.append(cls(cls.config_type.model_validate(options or {})))
        except ValueError as exc:
            first = str(exc).splitlines()
            raise ValueError(f"{where}.{name}: {' '.join(first[:3])}") from None
    return rules


def speed_toward(x: float, y: float, vx: float, vy: float) -> float:
    """The person's speed toward the robot at the origin [m/s] (> 0: coming closer)."""
    d = math.hypot(x, y)
    return 0.0 if d == 0 else -(x * vx + y * vy) / d


def closest_approach(x: float, y: float, rvx: float, rvy: float) -> tuple[float, float]:
    """(time [s], distance [m]) of the closest approach of a point at (x, y) moving with the
    relative velocity (rvx, rvy) to the origin; time 0 when it does not come closer."""
    v2 = rvx * rvx + rvy * rvy
    t = 0.0 if v2 == 0 else max(0.0, -(x * rvx + y * rvy) / v2)
    return t, math.hypot(x + rvx * t, y + rvy * t)


class GestureConfig(ReflexRuleConfig):
    hold_s: float = Field(
        1.0, ge=0, description="the reflex lasts this long after the gesture was last seen [s]"
    )
    firm: bool = Field(
        True,
        description="a stop gesture is obeyed while it is shown: only an answer asking no "
        "more speed than the stop replaces the reflex",
    )


@register_reflex("gesture")
class GestureReflex(ReflexRule):
    urgency = 3
    cue = "gesture"
    config_type = GestureConfig

    def fires(self, context: ReflexContext) -> bool:
        return any(d.kind == "gesture" and d.score >= context.min_score for d in context.detections)


class ApproachConfig(ReflexRuleConfig):
    direction: Literal["left", "straight", "right", "rules"] = Field(
        "rules", description="DIRECTION: the rule set's side"
    )
    speed: Speed = Field("slow down", description="SPEED of the precaution")
    range: float = Field(8.0, gt=0, description="people farther than this are ignored [m]")
    min_speed: float = Field(
        0.2, ge=0, description="the person's own speed toward the robot, at least [m/s]"
    )
    ttca_s: float = Field(4.0, gt=0, description="closest approach within this time [s]")
    clearance: float = Field(
        1.0, gt=0, description="closest approach (centres) at most this distance [m]"
    )
    head_on_ratio: float = Field(
        1.0,
        ge=0,
        description="head-on only: the person's sideways speed at most this times their "
        "speed toward the robot's heading (1: within 45 degrees); a person crossing the "
        "path is the VLM's (keeping to a side would follow them)",
    )


@register_reflex("approach")
class ApproachReflex(ReflexRule):
    urgency = 2
    cue = "person"
    config_type = ApproachConfig
    config: ApproachConfig

    def fires(self, context: ReflexContext) -> bool:
        c, state = self.config, context.state
        for p in context.people:
            x, y, vx, vy = p.seen_from(state)
            if math.hypot(x, y) > c.range or speed_toward(x, y, vx, vy) < c.min_speed:
                continue
            if vx >= 0 or abs(vy) > c.head_on_ratio * -vx:  # not coming head-on
                continue
            t, d = closest_approach(x, y, vx - state.v, vy)
            if 0 < t <= c.ttca_s and d <= c.clearance:
                return True
        return False


class DoorConfig(ReflexRuleConfig):
    range: float = Field(8.0, gt=0, description="a person ahead within this distance [m]")
    min_speed: float = Field(
        0.2, ge=0, description="the person's own speed toward the robot, at least [m/s]"
    )
    horizon_s: float = Field(
        4.0,
        gt=0,
        description="the person and the robot meet (distance / closing speed) within this "
        "time [s]: the Kobuki needs 2.3 s to stop from 0.7 m/s (0.3 m/s^2), plus margin",
    )
    firm: bool = Field(
        True,
        description="wait outside while the door is in use: only an answer asking no more "
        "speed than the stop replaces the reflex (a wrong 'slow down' would carry the robot "
        "into the door toward the person coming through)",
    )


@register_reflex("door")
class DoorReflex(ReflexRule):
    urgency = 1
    cue = "door"
    config_type = DoorConfig
    config: DoorConfig

    def fires(self, context: ReflexContext) -> bool:
        if not any(d.kind == "door" and d.score >= context.min_score for d in context.detections):
            return False
        c, state = self.config, context.state
        for p in context.people:
            x, y, vx, vy = p.seen_from(state)
            d = math.hypot(x, y)
            own = speed_toward(x, y, vx, vy)
            if x <= 0 or d > c.range or own < c.min_speed:
                continue
            closing = own + state.v * x / d  # the robot's speed toward the person adds
            if d <= closing * c.horizon_s:
                return True
        return False


DEFAULT_REFLEXES: dict[str, dict[str, Any]] = {"gesture": {}, "approach": {}, "door": {}}
