"""The record of one episode: what `vsn run` writes as episode.json and what metrics read.

Plain dataclasses with a lossless JSON round trip. Everything the metrics need is here, so a
metric is a pure function of an EpisodeRecord (no simulator, no policy).

In JSON an advice is stored once, when it comes in force, not at every step: the record's
`advices` lists them in order without their per-step fields (`ADVICE_STEP_FIELDS`: weight and
age), and a step's `advice` is `{"index": i, "weight": ..., "age": ...}` or null. In Python a
`StepRecord.advice` is the whole `Advice`, as before. An episode.json written before (every
step's advice in full) is read too.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from vlm_social_nav.io import InputError, write_json_atomic
from vlm_social_nav.sim.termination import Termination
from vlm_social_nav.types import (
    Advice,
    Detection,
    DoorZone,
    PedestrianEvent,
    PedestrianStep,
    QueryEvent,
    TrackedPerson,
)

__all__ = ["EpisodeRecord", "PedestrianStep", "StepRecord", "Termination"]

ADVICE_STEP_FIELDS = ("weight", "age")  # the fields of an advice that change at every step


def pack_advices(steps: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Replace each step's full advice by its index in the returned list of distinct advices
    (a new entry whenever the advice, less ADVICE_STEP_FIELDS, differs from the last)."""
    advices: list[dict[str, Any]] = []
    for step in steps:
        advice = step.get("advice")
        if advice is None:
            continue
        base = {k: v for k, v in advice.items() if k not in ADVICE_STEP_FIELDS}
        if not advices or advices[-1] != base:
            advices.append(base)
        step["advice"] = {"index": len(advices) - 1, **{k: advice[k] for k in ADVICE_STEP_FIELDS}}
    return advices


def unpack_advices(steps: list[dict[str, Any]], advices: list[dict[str, Any]]) -> None:
    """The inverse of `pack_advices`: each step's full advice back in place."""
    for step in steps:
        advice = step.get("advice")
        if advice is None or "index" not in advice:
            continue
        index = advice["index"]
        if not isinstance(index, int) or not 0 <= index < len(advices):
            raise ValueError(
                f"episode record: a step's advice index {index!r} is not in 0..{len(advices) - 1}"
            )
        step["advice"] = {**advices[index], **{k: advice[k] for k in ADVICE_STEP_FIELDS}}


@dataclass
class StepRecord:
    t: float  # [s]
    x: float  # robot pose, world [m]
    y: float
    theta: float  # [rad]
    v: float  # robot velocity at this step [m/s]
    w: float  # [rad/s]
    cmd_v: float  # command chosen at this step [m/s]
    cmd_w: float  # [rad/s]
    pedestrians: list[PedestrianStep] = field(default_factory=list)
    detections: list[Detection] = field(default_factory=list)  # what the detector saw
    advice: Advice | None = None  # the advice the planner used at this step
    queries: list[QueryEvent] = field(default_factory=list)  # VLM queries started/finished
    tracks: list[TrackedPerson] = field(default_factory=list)  # the policy's people tracks

    def to_dict(self) -> dict[str, Any]:
        return {
            "t": self.t,
            "x": self.x,
            "y": self.y,
            "theta": self.theta,
            "v": self.v,
            "w": self.w,
            "cmd_v": self.cmd_v,
            "cmd_w": self.cmd_w,
            "pedestrians": [asdict(p) for p in self.pedestrians],
            "detections": [d.to_dict() for d in self.detections],
            "advice": None if self.advice is None else self.advice.to_dict(),
            "queries": [q.to_dict() for q in self.queries],
            "tracks": [p.to_dict() for p in self.tracks],
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> StepRecord:
        data = dict(data)
        advice = data.pop("advice", None)
        return cls(
            pedestrians=[PedestrianStep(**p) for p in data.pop("pedestrians", [])],
            detections=[Detection.from_dict(d) for d in data.pop("detections", [])],
            advice=None if advice is None else Advice.from_dict(advice),
            queries=[QueryEvent.from_dict(q) for q in data.pop("queries", [])],
            tracks=[TrackedPerson.from_dict(p) for p in data.pop("tracks", [])],
            **data,
        )


@dataclass
class EpisodeRecord:
    scenario: str
    seed: int
    policy: str
    termination: Termination  # how the world ended it: "collision" | "goal" | "timeout"
    dt: float  # control period [s]
    robot_radius: float  # [m]
    start: tuple[float, float]  # world [m]
    goal: tuple[float, float]
    goal_tolerance: float  # [m]
    timeout: float  # [s]
    expected: str  # the social behaviour the protocol expects (scenario file)
    walls: list[tuple[float, float, float, float]] = field(default_factory=list)  # x1,y1,x2,y2
    doors: list[DoorZone] = field(default_factory=list)  # door zones from the scenario
    # pedestrian ids of the people who stand or walk together (the scenario's groups)
    groups: list[tuple[int, ...]] = field(default_factory=list)
    events: list[PedestrianEvent] = field(default_factory=list)  # e.g. gesture start times
    steps: list[StepRecord] = field(default_factory=list)
    info: dict[str, Any] = field(default_factory=dict)  # policy statistics, timing, vlm spec
    # what produced it (vlm_social_nav.provenance): version, commit, command, config hash,
    # machine; {} in a record written before it was kept
    provenance: dict[str, Any] = field(default_factory=dict)

    # -- arrays for the metrics -------------------------------------------------------------
    def times(self) -> np.ndarray:
        return np.array([s.t for s in self.steps], dtype=float)

    def robot_xy(self) -> np.ndarray:
        return np.array([[s.x, s.y] for s in self.steps], dtype=float).reshape(-1, 2)

    def robot_vw(self) -> np.ndarray:
        return np.array([[s.v, s.w] for s in self.steps], dtype=float).reshape(-1, 2)

    def pedestrian_ids(self) -> list[int]:
        return sorted({p.id for s in self.steps for p in s.pedestrians})

    # -- JSON --------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        data = {f.name: getattr(self, f.name) for f in fields(self)}
        data["start"] = list(self.start)
        data["goal"] = list(self.goal)
        data["walls"] = [list(w) for w in self.walls]
        data["doors"] = [d.to_dict() for d in self.doors]
        data["groups"] = [list(g) for g in self.groups]
        data["events"] = [e.to_dict() for e in self.events]
        data["steps"] = [s.to_dict() for s in self.steps]
        data["advices"] = pack_advices(data["steps"])
        data["info"] = dict(self.info)
        data["provenance"] = dict(self.provenance)
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> EpisodeRecord:
        data = dict(data)
        steps = [dict(s) for s in data.get("steps", [])]
        unpack_advices(steps, data.pop("advices", []))
        data["steps"] = [StepRecord.from_dict(s) for s in steps]
        data["start"] = tuple(data["start"])
        data["goal"] = tuple(data["goal"])
        data["walls"] = [tuple(w) for w in data.get("walls", [])]
        data["doors"] = [DoorZone.from_dict(d) for d in data.get("doors", [])]
        data["groups"] = [tuple(int(i) for i in g) for g in data.get("groups", [])]
        data["events"] = [PedestrianEvent.from_dict(e) for e in data.get("events", [])]
        if "outcome" in data:  # an episode.json written before the termination was renamed
            old = data.pop("outcome")
            data["termination"] = "goal" if old == "success" else old
        return cls(**data)

    def save(self, path: str | Path) -> None:
        """Write JSON atomically (a temp file renamed), so no half-written file is left."""
        write_json_atomic(path, self.to_dict(), indent=1, newline=False)

    @classmethod
    def load(cls, path: str | Path) -> EpisodeRecord:
        """Read an episode.json; InputError naming the file and field if a number is bad."""
        record = cls.from_dict(json.loads(Path(path).read_text()))
        check_record(record, str(path))
        return record


def _number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def check_record(record: EpisodeRecord, source: str) -> None:
    """InputError (one line naming `source` and the field) unless every number the metrics
    read is finite, the periods, radii and tolerances are positive and time never goes back."""

    def bad(where: str, allowed: str, value: object) -> InputError:
        return InputError(f"{source}: {where} must be {allowed} (got {value!r})")

    for name in ("dt", "robot_radius", "goal_tolerance", "timeout"):
        value = getattr(record, name)
        if not (_number(value) and value > 0):
            raise bad(name, "a finite number > 0", value)
    for name in ("start", "goal"):
        value = getattr(record, name)
        if len(value) != 2 or not all(_number(v) for v in value):
            raise bad(name, "two finite numbers [x, y]", value)
    for i, wall in enumerate(record.walls):
        if len(wall) != 4 or not all(_number(v) for v in wall):
            raise bad(f"walls[{i}]", "four finite numbers [x1, y1, x2, y2]", wall)
    last_t = -math.inf
    for i, step in enumerate(record.steps):
        for name in ("t", "x", "y", "theta", "v", "w", "cmd_v", "cmd_w"):
            value = getattr(step, name)
            if not _number(value):
                raise bad(f"steps[{i}].{name}", "a finite number", value)
        if step.t < last_t:
            raise bad(f"steps[{i}].t", f"at least the previous step's t = {last_t}", step.t)
        last_t = step.t
        for j, person in enumerate(step.pedestrians):
            for name in ("x", "y", "vx", "vy", "radius"):
                value = getattr(person, name)
                if not _number(value) or (name == "radius" and value <= 0):
                    allowed = "a finite number > 0" if name == "radius" else "a finite number"
                    raise bad(f"steps[{i}].pedestrians[{j}].{name}", allowed, value)
