"""The BC model's input: a downsampled laser scan and the goal in the robot frame.

    x = [scan sector minima / max_range (scan_sectors values, 1 = nothing near),
         goal distance / goal_range (clipped to 1), cos(goal bearing), sin(goal bearing)]

The same features come from a live Observation (policy) and from a bag (training), so the two
cannot drift apart.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import ConfigDict, Field

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.types import LaserScan, RobotState, world_to_robot


class FeatureConfig(FiniteModel):
    """How the scan and the goal are turned into the model's input vector."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    scan_sectors: int = Field(36, ge=4, le=720, description="angular sectors over 360 deg")
    max_range: float = Field(4.0, gt=0, description="ranges are clipped to this [m]")
    goal_range: float = Field(5.0, gt=0, description="goal distance is clipped to this [m]")

    @property
    def size(self) -> int:
        return self.scan_sectors + 3


def sector_ranges(angles: np.ndarray, ranges: np.ndarray, config: FeatureConfig) -> np.ndarray:
    """Minimum range per sector (sector 0 starts at -pi), clipped to max_range, over max_range."""
    out = np.full(config.scan_sectors, config.max_range)
    r = np.asarray(ranges, dtype=float)
    ok = np.isfinite(r) & (r > 0)
    if np.any(ok):
        a = (np.asarray(angles, dtype=float)[ok] + math.pi) % (2 * math.pi)
        idx = np.minimum(
            (a / (2 * math.pi) * config.scan_sectors).astype(int), config.scan_sectors - 1
        )
        np.minimum.at(out, idx, np.minimum(r[ok], config.max_range))
    return out / config.max_range


def scan_features(scan: LaserScan, config: FeatureConfig) -> np.ndarray:
    """The scan part of the input, from a LaserScan (robot frame)."""
    return sector_ranges(scan.angles, scan.ranges, config)


def points_features(points_robot: np.ndarray, config: FeatureConfig) -> np.ndarray:
    """The scan part from obstacle points (N, 2) in the robot frame (when there is no scan)."""
    p = np.asarray(points_robot, dtype=float).reshape(-1, 2)
    return sector_ranges(np.arctan2(p[:, 1], p[:, 0]), np.hypot(p[:, 0], p[:, 1]), config)


def goal_features(
    state: RobotState, goal: tuple[float, float], config: FeatureConfig
) -> np.ndarray:
    """[distance / goal_range (<= 1), cos(bearing), sin(bearing)] of the goal, robot frame."""
    gx, gy = world_to_robot(np.array([goal], dtype=float), state)[0]
    dist = math.hypot(gx, gy)
    bearing = math.atan2(gy, gx)
    return np.array([min(dist / config.goal_range, 1.0), math.cos(bearing), math.sin(bearing)])


def features(
    state: RobotState,
    goal: tuple[float, float],
    scan: LaserScan | None,
    obstacles_world: np.ndarray | None,
    config: FeatureConfig,
) -> np.ndarray:
    """The full input vector; the scan is used when present, else the world obstacle points."""
    if scan is not None:
        s = scan_features(scan, config)
    else:
        pts = np.zeros((0, 2)) if obstacles_world is None else obstacles_world
        s = points_features(world_to_robot(pts, state), config)
    return np.concatenate([s, goal_features(state, goal, config)]).astype(np.float32)
