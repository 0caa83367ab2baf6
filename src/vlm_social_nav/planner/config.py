"""DWAConfig: every parameter of the planner, with its unit, in one place.

C = alpha*C_goal + beta*C_obst + gamma*C_social (paper eq. 1) plus the helper critics
(heading, speed), each critic's cost normalised to about [0, 1] so the weights compare.
"""

from __future__ import annotations

import dataclasses
import math

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from vlm_social_nav.types import RobotLimits

DEFAULT_CRITICS: tuple[str, ...] = ("path", "heading", "speed", "obstacle", "social")


class DWAConfig(BaseModel):
    """Configuration of `DWAPlanner`. Unknown fields are an error (catches typos)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    limits: RobotLimits = Field(
        default_factory=RobotLimits,
        description="kinematic limits and footprint radius (TurtleBot 2 defaults, see types.py)",
    )
    dt: float = Field(0.1, gt=0, description="control period and rollout step [s]")
    horizon: float = Field(2.5, gt=0, description="rollout length (DWB sim_time) [s]")
    v_samples: int = Field(21, ge=1, le=1000, description="linear velocity samples [-]")
    w_samples: int = Field(41, ge=1, le=1000, description="angular velocity samples [-]")

    critics: tuple[str, ...] = Field(
        DEFAULT_CRITICS, description="critic names, scored in this order (see planner.critics)"
    )
    alpha: float = Field(
        1.0,
        ge=0,
        description="weight of the goal term (paper eq. 1): the path critic (free-space path "
        "distance, the default) and the straight-line goal critic [-]",
    )
    beta: float = Field(1.0, ge=0, description="weight of the obstacle critic (paper eq. 1) [-]")
    gamma: float = Field(1.0, ge=0, description="weight of the social critic (paper eq. 1) [-]")
    heading_weight: float = Field(0.3, ge=0, description="weight of the heading critic [-]")
    speed_weight: float = Field(0.3, ge=0, description="weight of the speed critic [-]")
    extra_weights: dict[str, float] = Field(
        default_factory=dict,
        description="weights of critics that declare no weight field of their own, by name [-]",
    )

    w_l: float = Field(4.0, ge=0, description="linear term of C_social (paper eq. 4) [1/(m/s)]")
    w_a: float = Field(1.5, ge=0, description="angular term of C_social (paper eq. 4) [1/(rad/s)]")

    safety_margin: float = Field(
        0.03, ge=0, description="clearance below which a pose counts as colliding [m]"
    )
    obstacle_influence: float = Field(
        0.5, gt=0, description="clearance beyond which the obstacle cost is zero [m]"
    )
    obstacle_lookahead: float | None = Field(
        None,
        gt=0,
        description="shortest path along which the obstacle critic looks, whatever the speed "
        "(the rollout continued straight); None: max_speed * horizon [m]",
    )
    lookahead_samples: int = Field(
        12, ge=1, le=1000, description="samples on the obstacle critic's straight continuation [-]"
    )
    braking_check: bool = Field(
        True,
        description="classic DWA admissibility: the stopping distance must fit in the free space",
    )
    grid_resolution: float = Field(
        0.05, gt=0, le=0.5, description="cell size of the local distance grid [m]"
    )
    free_space_probe: float = Field(
        1.0, ge=0, description="look-ahead of the safe stop's turn toward free space [m]"
    )
    heading_fade: float = Field(
        0.3, ge=0, description="within this distance of the goal the heading cost fades out [m]"
    )
    path_cell: float = Field(
        0.1, gt=0, le=1.0, description="cell size of the path critic's navigation grid [m]"
    )
    path_refresh: int = Field(
        10,
        ge=1,
        description="the path critic rebuilds its navigation grid every this many plans (and "
        "when the goal moves or the robot leaves the grid) [plans]",
    )
    path_max_cells: int = Field(
        40000,
        ge=4,
        description="most cells of the navigation grid; a larger box shrinks to a square around "
        "the robot [-]",
    )
    path_min_extent: float = Field(
        1.0,
        ge=0,
        description="obstacle clusters smaller than this both ways (people, pillars) are left "
        "out of the navigation grid, to the local critics [m]",
    )
    path_margin: float = Field(
        3.0, gt=0, description="the navigation grid covers robot and goal plus this margin [m]"
    )

    @field_validator("limits", mode="before")
    @classmethod
    def _limits_from_dict(cls, value: object) -> object:
        if not isinstance(value, dict):
            return value
        allowed = [f.name for f in dataclasses.fields(RobotLimits)]
        unknown = sorted(set(value) - set(allowed))
        if unknown:
            raise ValueError(f"unknown RobotLimits field(s) {unknown}; allowed: {allowed}")
        for name, number in value.items():
            if isinstance(number, bool) or not isinstance(number, (int, float)):
                raise ValueError(f"RobotLimits.{name}={number!r} must be a number")
        return RobotLimits(**{k: float(v) for k, v in value.items()})  # validates itself

    @field_validator("dt", "horizon", "alpha", "beta", "gamma", "w_l", "w_a")
    @classmethod
    def _finite(cls, value: float) -> float:
        if not math.isfinite(value):
            raise ValueError(f"must be finite, got {value!r}")
        return value

    @field_validator("extra_weights")
    @classmethod
    def _weights_finite(cls, value: dict[str, float]) -> dict[str, float]:
        for name, weight in value.items():
            if not (math.isfinite(weight) and weight >= 0):
                raise ValueError(f"extra_weights[{name!r}]={weight!r} must be finite and >= 0")
        return value

    @model_validator(mode="after")
    def _horizon_covers_a_step(self) -> DWAConfig:
        if self.horizon < self.dt:
            raise ValueError(f"horizon={self.horizon} s must be >= dt={self.dt} s")
        if len(set(self.critics)) != len(self.critics):
            raise ValueError(f"critics={self.critics!r} names a critic twice")
        return self

    @property
    def lookahead_length(self) -> float:
        """`obstacle_lookahead`, or the farthest the robot can drive in the horizon [m]."""
        if self.obstacle_lookahead is not None:
            return self.obstacle_lookahead
        return self.limits.max_speed * self.steps * self.dt

    @property
    def steps(self) -> int:
        """Rollout length in control periods."""
        return max(1, round(self.horizon / self.dt))
