"""A planar lidar: the horizontal ring of a VLP-16, cast with `mujoco.mj_multiRay`.

All beams leave one point (the sensor on the robot) in one call; the robot's own body is
excluded, the floor cannot be hit by horizontal beams. Range noise is Gaussian, drawn from the
episode's generator.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from pydantic import ConfigDict, Field

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.types import LaserScan


class LidarConfig(FiniteModel):
    """Defaults: a Velodyne VLP-16's horizontal ring on a TurtleBot 2's top plate."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    beams: int = Field(360, ge=4, le=4096, description="beams over the field of view")
    fov: float = Field(2 * math.pi, gt=0.0, le=2 * math.pi, description="field of view [rad]")
    range_min: float = Field(0.1, ge=0.0, description="closer returns are dropped [m]")
    range_max: float = Field(30.0, gt=0.0, description="maximum range [m] (VLP-16: 100 m)")
    noise_std: float = Field(0.02, ge=0.0, description="Gaussian range noise, std [m]")
    height: float = Field(0.45, gt=0.0, description="beam height above the floor [m]")


class Lidar:
    """Casts the configured beams in a MuJoCo world from a robot pose."""

    def __init__(self, model: mujoco.MjModel, config: LidarConfig, exclude_body: int) -> None:
        self.model = model
        self.config = config
        self.exclude_body = exclude_body
        n = config.beams
        full_circle = math.isclose(config.fov, 2 * math.pi)
        self.angle_increment = config.fov / n if full_circle else config.fov / max(n - 1, 1)
        self.angle_min = -math.pi if full_circle else -config.fov / 2
        self.angles = self.angle_min + self.angle_increment * np.arange(n)
        self._vec = np.zeros((n, 3))
        self._geomid = np.zeros(n, dtype=np.int32)
        self._dist = np.zeros(n)

    def scan(
        self, data: mujoco.MjData, x: float, y: float, theta: float,
        rng: np.random.Generator | None,
    ) -> tuple[LaserScan, np.ndarray]:
        """The scan in the robot frame and the world-frame hit points (M, 2)."""
        cfg = self.config
        world_angles = theta + self.angles
        self._vec[:, 0] = np.cos(world_angles)
        self._vec[:, 1] = np.sin(world_angles)
        origin = np.array([x, y, cfg.height])
        mujoco.mj_multiRay(
            self.model, data, origin, self._vec.reshape(-1), None, True, self.exclude_body,
            self._geomid, self._dist, None, cfg.beams, cfg.range_max,
        )
        ranges = self._dist.copy()
        hit = (self._geomid >= 0) & (ranges >= 0)
        if rng is not None and cfg.noise_std > 0:
            ranges = ranges + rng.normal(0.0, cfg.noise_std, size=ranges.shape)
        hit &= (ranges >= cfg.range_min) & (ranges <= cfg.range_max)
        ranges = np.where(hit, ranges, np.inf)
        points = np.stack(
            [x + ranges[hit] * self._vec[hit, 0], y + ranges[hit] * self._vec[hit, 1]], axis=1
        )
        scan = LaserScan(
            ranges=ranges, angle_min=self.angle_min, angle_increment=self.angle_increment,
            range_max=cfg.range_max,
        )
        return scan, points
