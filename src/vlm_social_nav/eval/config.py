"""MetricsConfig: every threshold the judge and the metrics use, with its unit, in one place."""

from __future__ import annotations

from typing import Literal

from pydantic import ConfigDict, Field

from vlm_social_nav.finite import FiniteModel

NearMissRule = Literal["robot_closing", "moving"]


class MetricsConfig(FiniteModel):
    """Every threshold the judge and the metrics use, with its unit."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    goal_tolerance: float | None = Field(
        None, description="goal tolerance [m]; None uses the record's (the scenario file's)"
    )
    intervention_distance: float = Field(
        0.10,
        description="a person's clearance [m] below which a supervisor would intervene; counts "
        "as a collision (see near_miss_rule), as the paper counted manual interventions",
    )
    near_miss_rule: NearMissRule = Field(
        "robot_closing",
        description="when a clearance below intervention_distance counts against the robot: "
        "'robot_closing' only while the robot's own velocity toward that person exceeds "
        "closing_speed (it closes the gap; a person walking up to or following the robot does "
        "not count); 'moving' whenever |v| >= stop_speed (the rule before issue 14)",
    )
    closing_speed: float = Field(
        0.05,
        ge=0.0,
        description="rule 'robot_closing': the robot's velocity component toward a person "
        "above this [m/s] closes the gap (the same 0.05 m/s as stop_speed, so both rules agree "
        "for a robot driving straight at a person)",
    )
    stop_speed: float = Field(0.05, description="|v| below this [m/s] counts as stopped")
    stop_hold: float = Field(1.0, description="a stop must be held this long [s]")
    gesture_reaction_window: float = Field(
        6.0, description="the stop must begin within this time after the gesture starts [s]"
    )
    gesture_min_clearance: float = Field(
        0.75,
        description="the stop must begin with the gesturing person at least this clear [m]: "
        "outside intimate space (0.45 m) with margin, i.e. before getting close",
    )
    wall_half_thickness: float = Field(
        0.05,
        description="walls are logged as centre segments; the footprint touches one closer "
        "than this [m] (half the scenario's default 0.1 m thickness)",
    )
    intimate_distance: float = Field(0.45, description="intimate space radius [m] (Hall)")
    personal_distance: float = Field(1.2, description="personal space radius [m] (Hall)")
    social_distance: float = Field(
        3.6, description="social space [m]: a pedestrian closer than this is influenced (delay)"
    )
    still_speed: float = Field(0.01, description="|v| below this [m/s] is not moving (HuNavSim)")
    still_yaw_rate: float = Field(
        0.02, description="|w| below this [rad/s] is not moving (HuNavSim)"
    )
    ttc_horizon: float = Field(
        10.0, description="time-to-collision is capped at this [s] (no conflict = the cap)"
    )
    min_free_speed: float = Field(
        0.1, description="pedestrians whose free speed is below this [m/s] have no delay"
    )
    personal_space: float = Field(
        0.45,
        ge=0.0,
        description="personal_space_time counts the time a person's clearance (body to body) "
        "is below this [m]: the inner edge of Hall 1966's personal distance (close phase "
        "0.45-0.75 m); closer is Hall's intimate distance, which strangers avoid",
    )
    proceed_max_wait: float = Field(
        3.0,
        ge=0.0,
        description="proceed_on_gesture: the robot may stand still (|v| < stop_speed) at most "
        "this long [s] while a person waves it through: the advisor's 1 s query interval plus "
        "time to see and answer (our choice; no published threshold)",
    )
    group_max_gap: float = Field(
        2.1,
        ge=0.0,
        description="two members of a group closer than this [m] (body to body) share one "
        "space the robot must not cross (Kendon 1990's F-formation o-space); 2.1 m is the far "
        "end of Hall 1966's social distance, close phase (1.2-2.1 m), the widest a standing "
        "conversation spreads",
    )
    walking_speed: float = Field(
        0.1,
        ge=0.0,
        description="a person walks the robot's way when their velocity along the robot's "
        "heading exceeds this [m/s] (overtaking checks; standing people stay below it)",
    )


DEFAULT = MetricsConfig()
