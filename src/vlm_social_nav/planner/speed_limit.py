"""The social speed limit: near people the planner's top speed drops with distance.

As in human-aware navigation (e.g. Kruse et al. 2013, "Human-aware robot navigation: a
survey"; the speed-by-proximity rules of ROS's social layers), the admissible linear speed is
capped by the clearance d [m] to the nearest tracked person, surface to surface (centre
distance minus the robot's and the person's radii):

    v_cap(d) = v_min_social + (v_max - v_min_social) * clip((d - d_near) / (d_far - d_near), 0, 1)

so v_cap = v_min_social within d_near, the robot's own max_speed beyond d_far, a straight
line between. People behind the robot (their centre behind the robot's centre along its
heading) do not count unless `behind` is set: braking for a person coming up from behind only
lets them run into the robot (seen in the pedestrian-overtaking scene: the robot slowed from
0.54 to 0.21 m/s as a person closed in at 1.3 m/s, and was hit from behind). A person abreast
or ahead always counts.

The cap lowers the dynamic window's upper bound, never below the window's lower bound (the
current speed minus max_accel dt): it never asks for more braking than the robot has, it only
stops the planner from choosing to speed up, and brakes as hard as allowed while
the robot is faster than the cap. A late VLM answer then finds the robot slower and farther
back, so stopping for it costs less distance.

Off (None) in plain DWA (`DWAConfig.social_speed_limit`); on by default in the vlm_social_nav
policy (`policies/vlm_social_nav.py`). Only the tracked people count (`plan(..., people=...)`);
without tracks nothing is capped.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

from pydantic import ConfigDict, Field, model_validator

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.planner.window import DynamicWindow
from vlm_social_nav.types import RobotState, TrackedPerson

ABREAST_TOLERANCE = 1e-9  # [m] along the heading: closer to the robot's centre is abreast


class SocialSpeedLimitConfig(FiniteModel):
    """The social speed limit's settings (module docstring: the function)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    v_min_social: float = Field(
        0.3,
        ge=0,
        allow_inf_nan=False,
        description="top speed with the nearest person within d_near [m/s] (above the robot's "
        "max_speed it caps nothing)",
    )
    d_near: float = Field(
        0.5,
        ge=0,
        allow_inf_nan=False,
        description="clearance to the nearest person (surface to surface) at and below which the "
        "top speed is v_min_social [m]",
    )
    d_far: float = Field(
        2.0,
        gt=0,
        allow_inf_nan=False,
        description="clearance at and beyond which the top speed is the robot's max_speed [m]",
    )

    behind: bool = Field(
        False,
        description="count the people behind the robot too (centre behind the robot's centre "
        "along its heading) [-]; default False: slowing for a person coming up from behind "
        "only shortens the gap",
    )

    @model_validator(mode="after")
    def _far_beyond_near(self) -> SocialSpeedLimitConfig:
        if self.d_far <= self.d_near:
            raise ValueError(f"d_far={self.d_far} m must be > d_near={self.d_near} m")
        return self


def social_speed_cap(clearance: float, max_speed: float, config: SocialSpeedLimitConfig) -> float:
    """v_cap(d) [m/s] for clearance `clearance` [m] (inf: no person) and top speed `max_speed`."""
    low = min(config.v_min_social, max_speed)
    if math.isinf(clearance):
        return float(max_speed)
    ramp = (clearance - config.d_near) / (config.d_far - config.d_near)
    return float(low + (max_speed - low) * min(max(ramp, 0.0), 1.0))


def nearest_person_clearance(
    state: RobotState,
    people: Sequence[TrackedPerson],
    robot_radius: float,
    behind: bool = True,
) -> float:
    """Surface-to-surface distance [m] from the robot to the nearest person (inf: none);
    negative where the bodies overlap. `behind=False` leaves out the people whose centre is
    behind the robot's centre along its heading (dx cos(theta) + dy sin(theta) < 0, within
    ABREAST_TOLERANCE: a person exactly abreast counts whatever the rounding of cos and sin)."""
    c, s = math.cos(state.theta), math.sin(state.theta)
    return min(
        (
            math.hypot(p.x - state.x, p.y - state.y) - robot_radius - p.radius
            for p in people
            if behind or (p.x - state.x) * c + (p.y - state.y) * s >= -ABREAST_TOLERANCE
        ),
        default=math.inf,
    )


def cap_window(window: DynamicWindow, cap: float) -> DynamicWindow:
    """The window with its top linear speed lowered to `cap` [m/s], never below its lowest
    speed (the hardest braking the robot has): the window is never empty."""
    return replace(window, v_max=max(window.v_min, min(window.v_max, cap)))
