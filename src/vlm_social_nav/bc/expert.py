"""The demonstrator: a documented, human-like controller for recording BC demonstrations.

Stands in for the human teleoperators of SCAND (the paper's BC data): it sees what a driver
sees (the laser scan and where the goal is) and drives like one, in three steps per tick:

1. Heading, social-force style (Helbing & Molnar 1995): an attraction towards the goal plus a
   repulsion from the nearest scan point of each angular sector (so a long wall pushes like
   one obstacle, not like its hundreds of beams) within `influence` metres, strength
   `repulsion * exp((contact - d) / falloff)`, weighted anisotropically (points ahead count
   fully, points behind `behind_weight`) the way people attend to what is in front of them.
2. Speed, a human-like profile: a cruise speed below the robot's maximum, eased down when the
   goal is near (constant deceleration, v = sqrt(2 a d)), slowed in proportion to the free
   space ahead, and cut when the heading is far off (cos of the heading error).
3. Smoothness: the change of v and w per tick is bounded by comfortable accelerations.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import ConfigDict, Field

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.types import Command, LaserScan, RobotLimits, RobotState, world_to_robot

_LIMITS = RobotLimits()


class ExpertConfig(FiniteModel):
    """Gains and comfort limits of the demonstrator."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    cruise_speed: float = Field(0.5, gt=0, description="preferred walking-pace speed [m/s]")
    comfort_decel: float = Field(0.25, gt=0, description="deceleration towards the goal [m/s^2]")
    accel: float = Field(0.25, gt=0, description="largest change of v per second [m/s^2]")
    yaw_accel: float = Field(2.5, gt=0, description="largest change of w per second [rad/s^2]")
    max_yaw_rate: float = Field(1.2, gt=0, description="largest |w| it uses [rad/s]")
    heading_gain: float = Field(1.8, gt=0, description="w per rad of heading error [1/s]")
    repulsion: float = Field(1.2, ge=0, description="repulsion strength at contact [-]")
    falloff: float = Field(0.35, gt=0, description="repulsion decay length [m]")
    influence: float = Field(2.0, gt=0, description="scan points beyond this are ignored [m]")
    sectors: int = Field(36, ge=4, description="one repulsive point (the nearest) per sector")
    behind_weight: float = Field(0.2, ge=0, le=1, description="weight of points behind [-]")
    robot_radius: float = Field(_LIMITS.radius, gt=0, description="footprint radius [m]")
    safety_margin: float = Field(0.25, ge=0, description="free space kept around the body [m]")
    slow_distance: float = Field(
        1.2, gt=0, description="slow down when an obstacle ahead is closer than this [m]"
    )


class HumanLikeExpert:
    """Observation pieces -> Command, stateful only for the acceleration limits."""

    def __init__(self, config: ExpertConfig | None = None, dt: float = 0.1):
        self.config = config or ExpertConfig()
        self.dt = dt
        self.last = Command(0.0, 0.0)

    def reset(self) -> None:
        self.last = Command(0.0, 0.0)

    def act(
        self,
        state: RobotState,
        goal: tuple[float, float],
        scan: LaserScan | None,
        obstacles_world: np.ndarray | None = None,
    ) -> Command:
        c = self.config
        g = world_to_robot(np.array([goal], dtype=float), state)[0]
        dist_goal = float(np.hypot(*g))
        if scan is not None:
            pts = scan.points()
        else:
            pts = world_to_robot(
                np.zeros((0, 2)) if obstacles_world is None else obstacles_world, state
            )
        force = g / max(dist_goal, 1e-6)
        ahead_free = math.inf
        if len(pts):
            d = np.hypot(pts[:, 0], pts[:, 1])
            near = (d < c.influence) & (d > 1e-6)
            p, dn = pts[near], d[near]
            sector = (np.arctan2(p[:, 1], p[:, 0]) + math.pi) / (2 * math.pi) * c.sectors
            sector = np.minimum(sector.astype(int), c.sectors - 1)
            order = np.lexsort((dn, sector))
            _, first = np.unique(sector[order], return_index=True)
            p, dn = p[order][first], dn[order][first]
            contact = c.robot_radius + c.safety_margin
            cos_phi = p[:, 0] / dn
            weight = c.behind_weight + (1 - c.behind_weight) * (1 + cos_phi) / 2
            push = c.repulsion * np.exp((contact - dn) / c.falloff) * weight
            force = force - np.sum((p / dn[:, None]) * push[:, None], axis=0)
            corridor = (p[:, 0] > 0) & (np.abs(p[:, 1]) < c.robot_radius + c.safety_margin)
            if np.any(corridor):
                ahead_free = float(np.min(p[corridor, 0])) - c.robot_radius
        heading_error = math.atan2(force[1], force[0])
        v = min(c.cruise_speed, math.sqrt(2 * c.comfort_decel * dist_goal))
        if ahead_free < c.slow_distance:
            v *= max(ahead_free - c.safety_margin, 0.0) / (c.slow_distance - c.safety_margin)
        v *= max(math.cos(heading_error), 0.0)
        w = float(np.clip(c.heading_gain * heading_error, -c.max_yaw_rate, c.max_yaw_rate))
        v = float(np.clip(v, self.last.v - c.accel * self.dt, self.last.v + c.accel * self.dt))
        w = float(
            np.clip(w, self.last.w - c.yaw_accel * self.dt, self.last.w + c.yaw_accel * self.dt)
        )
        self.last = Command(max(v, 0.0), w)
        return self.last
