"""The record of one episode: what `vsn run` writes as episode.json and what metrics read.

Plain dataclasses with a lossless JSON round trip. Everything the metrics need is here, so a
metric is a pure function of an EpisodeRecord (no simulator, no policy).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from vlm_social_nav.types import PedestrianStep

__all__ = ["EpisodeRecord", "Outcome", "PedestrianStep", "StepRecord"]

Outcome = str  # "success" | "collision" | "timeout"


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
    detections: list[dict[str, Any]] = field(default_factory=list)  # Detection as dicts
    advice: dict[str, Any] | None = None  # active advice (behavior, v_h, w_h, weight, age, ...)
    queries: list[dict[str, Any]] = field(default_factory=list)  # VLM queries started/finished


@dataclass
class EpisodeRecord:
    scenario: str
    seed: int
    policy: str
    outcome: Outcome
    dt: float  # control period [s]
    robot_radius: float  # [m]
    start: tuple[float, float]  # world [m]
    goal: tuple[float, float]
    goal_tolerance: float  # [m]
    timeout: float  # [s]
    expected: str  # the social behaviour the protocol expects (scenario file)
    walls: list[tuple[float, float, float, float]] = field(default_factory=list)  # x1,y1,x2,y2
    doors: list[dict[str, Any]] = field(default_factory=list)  # door zones from the scenario
    events: list[dict[str, Any]] = field(default_factory=list)  # e.g. gesture start times
    steps: list[StepRecord] = field(default_factory=list)
    info: dict[str, Any] = field(default_factory=dict)  # policy statistics, timing, vlm spec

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
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> EpisodeRecord:
        data = dict(data)
        steps = []
        for s in data.pop("steps", []):
            s = dict(s)
            peds = [PedestrianStep(**p) for p in s.pop("pedestrians", [])]
            steps.append(StepRecord(pedestrians=peds, **s))
        data["start"] = tuple(data["start"])
        data["goal"] = tuple(data["goal"])
        data["walls"] = [tuple(w) for w in data.get("walls", [])]
        return cls(steps=steps, **data)

    def save(self, path: str | Path) -> None:
        """Write JSON atomically (a temp file renamed), so no half-written file is left."""
        path = Path(path)
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_text(json.dumps(self.to_dict(), indent=1, sort_keys=True))
        tmp.replace(path)

    @classmethod
    def load(cls, path: str | Path) -> EpisodeRecord:
        return cls.from_dict(json.loads(Path(path).read_text()))
