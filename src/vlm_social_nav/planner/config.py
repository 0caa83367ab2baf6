"""DWAConfig: the planner's settings, with units, in one place; each critic's own settings in
its config class, beside it in critics/, reached by name through `DWAConfig.critics`.

C = alpha*C_goal + beta*C_obst + gamma*C_social (paper eq. 1) plus the helper critics
(heading, speed), each critic's cost normalised to about [0, 1] so the weights compare.
`alpha`, `beta` and `gamma` are accepted as aliases of the weights of the critics that compute
those terms (`ALIASES`); DWAConfig stores only the critics' own `weight` fields.

    DWAConfig()                                    # the paper's planner, all defaults
    DWAConfig(gamma=0.5)                           # == critics.social.weight = 0.5
    DWAConfig(critics={"path": {}, "obstacle": {"weight": 2.0}})   # only these two critics
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    SerializeAsAny,
    ValidationError,
    field_validator,
    model_validator,
)
from pydantic_core import InitErrorDetails, PydanticCustomError

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.planner.critics.base import CRITICS, CriticConfig
from vlm_social_nav.planner.prediction import PREDICTION_MODELS
from vlm_social_nav.planner.speed_limit import SocialSpeedLimitConfig
from vlm_social_nav.types import RobotLimits

DEFAULT_CRITICS: tuple[str, ...] = (
    "path",
    "heading",
    "speed",
    "obstacle",
    "social",
    "proxemics",
)

# the paper's eq. 1 weights -> the critics whose `weight` each one sets (those listed)
ALIASES: dict[str, tuple[str, ...]] = {
    "alpha": ("path", "goal"),  # C_goal: along the free-space path, or the straight line
    "beta": ("obstacle",),
    "gamma": ("social",),
}

# fields of the DWAConfig before the critics owned their settings -> where they are now
MOVED: dict[str, str] = {
    "heading_weight": "critics.heading.weight",
    "speed_weight": "critics.speed.weight",
    "extra_weights": "critics.<name>.weight",
    "heading_fade": "critics.heading.fade",
    "obstacle_lookahead": "critics.obstacle.lookahead",
    "lookahead_samples": "critics.obstacle.lookahead_samples",
    "braking_check": "critics.obstacle.braking_check",
    "w_l": "critics.social.w_l",
    "w_a": "critics.social.w_a",
}


def critic_configs(value: Any) -> dict[str, CriticConfig]:
    """Each critic's settings, validated by its own config class, in the order given.

    `value`: a mapping name -> settings (a mapping of the critic's fields, its config object,
    or None for all defaults), or a list of names (each at its defaults). Errors name the
    critic and the field: an unknown critic lists the registered ones, an unknown field the
    critic's fields.
    """
    entries = _critic_entries(value)
    configs: dict[str, CriticConfig] = {}
    errors: list[InitErrorDetails] = []
    for name, settings in entries.items():
        if name not in CRITICS:
            message = f"unknown critic; registered: {', '.join(CRITICS.names())}"
            errors.append(_error("unknown_critic", message, (name,), settings))
            continue
        config_type = CRITICS.get(name).config_type
        try:
            configs[name] = config_type.model_validate({} if settings is None else settings)
        except ValidationError as exc:
            errors += [_critic_field_error(item, name, config_type) for item in exc.errors()]
    if errors:
        raise ValidationError.from_exception_data("DWAConfig.critics", errors)
    return configs


def _critic_entries(value: Any) -> dict[str, Any]:
    if isinstance(value, Mapping):
        return dict(value)
    if isinstance(value, str) or not isinstance(value, list | tuple):
        raise ValueError(
            "must be a mapping of critic name -> settings (or a list of names), "
            f"got {type(value).__name__}"
        )
    if len(set(value)) != len(value):
        raise ValueError(f"{list(value)!r} names a critic twice")
    return {name: None for name in value}


def _critic_field_error(item: Any, name: str, config_type: type[CriticConfig]) -> InitErrorDetails:
    loc = (name, *item["loc"])
    if item["type"] == "extra_forbidden":
        message = (
            f"unknown field of the {name} critic; allowed: {', '.join(config_type.model_fields)}"
        )
        return _error("unknown_critic_field", message, loc, item["input"])
    return _error(item["type"], item["msg"], loc, item["input"])


def _error(kind: str, message: str, loc: tuple[Any, ...], value: Any) -> InitErrorDetails:
    # braces would be read as the template's placeholders
    text = message.replace("{", "(").replace("}", ")")
    return InitErrorDetails(type=PydanticCustomError(kind, text), loc=loc, input=value)


def _default_critics() -> dict[str, CriticConfig]:
    return critic_configs(DEFAULT_CRITICS)


class DWAConfig(FiniteModel):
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

    critics: dict[str, SerializeAsAny[CriticConfig]] = Field(
        default_factory=_default_critics,
        description="the critics that score, name -> that critic's settings, in scoring order; "
        "the complete list (a critic not named does not score), each critic's unnamed "
        "fields at its defaults; a list of names is short for each at its defaults "
        "(see planner.critics)",
    )

    safety_margin: float = Field(
        0.03, ge=0, description="clearance below which a pose counts as colliding [m]"
    )
    obstacle_influence: float = Field(
        0.5,
        gt=0,
        description="clearance beyond which the obstacle cost is zero; with radius and "
        "safety_margin it caps the shared distance field, which the safe stop reads too [m]",
    )
    grid_resolution: float = Field(
        0.05, gt=0, le=0.5, description="cell size of the local distance grid [m]"
    )
    free_space_probe: float = Field(
        1.0, ge=0, description="look-ahead of the safe stop's turn toward free space [m]"
    )
    path_cell: float = Field(
        0.1,
        gt=0,
        le=1.0,
        description="cell size of the navigation grid (the free-space path the path critic "
        "measures and the heading and obstacle critics follow) [m]",
    )
    path_refresh: int = Field(
        10,
        ge=1,
        description="the navigation grid is rebuilt every this many plans (and when the goal "
        "moves by more than a cell or the robot leaves the grid) [plans]",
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

    prediction: str = Field(
        "constant_velocity",
        description="the model that predicts the tracked people over the horizon, by name "
        "(planner.prediction.PREDICTION_MODELS: constant_velocity, static)",
    )
    prediction_horizon: float = Field(
        2.5,
        gt=0,
        allow_inf_nan=False,
        description="people are predicted this far ahead and held there for the rest of the "
        "rollout [s] (default: the planner's whole 2.5 s horizon; shorter trusts the straight "
        "line less, see docs/planner.md for what 1.5 and 2.0 s measured)",
    )
    people_margin: float = Field(
        0.05,
        ge=0,
        allow_inf_nan=False,
        description="clearance from a tracked person's predicted body (beyond robot radius, "
        "person radius, safety_margin and the track's position_std) below which a pose "
        "collides: a person may turn or speed up within the 0.1 s between samples [m]",
    )
    person_points_margin: float = Field(
        0.15,
        ge=0,
        allow_inf_nan=False,
        description="scan points within a tracked person's radius plus this of its current "
        "position are the person's, left out of the static obstacles (a track lags its "
        "person by about one period: 0.12 m at 1.2 m/s) [m]",
    )
    social_speed_limit: SocialSpeedLimitConfig | None = Field(
        None,
        description="near tracked people the top linear speed drops with the clearance to the "
        "nearest (planner.speed_limit: v_min_social within d_near, max_speed beyond d_far, "
        "linear between; never more braking than max_accel); default None: off, the plain "
        "DWA (the vlm_social_nav policy turns it on, docs/planner.md)",
    )
    firm_stop_weight: float = Field(
        0.25,
        ge=0,
        le=1,
        description="a stop advice with at least this weight is a constraint (firm stop): "
        "only braking and holding are admissible; the advisor halves the weight every 2.5 s, "
        "so a stop holds for two half-lives after the last answer that said it [-]",
    )

    @field_validator("prediction")
    @classmethod
    def _known_prediction(cls, value: str) -> str:
        if value not in PREDICTION_MODELS:
            raise ValueError(f"unknown prediction model; allowed: {', '.join(PREDICTION_MODELS)}")
        return value

    @model_validator(mode="before")
    @classmethod
    def _aliases_to_critic_weights(cls, data: Any) -> Any:
        """alpha, beta, gamma -> the listed critics' weights; a moved field -> where it went."""
        if not isinstance(data, dict):
            return data
        moved = [
            _error("moved_field", f"moved to {MOVED[name]}", (name,), data[name])
            for name in data
            if name in MOVED
        ]
        if moved:
            raise ValidationError.from_exception_data("DWAConfig", moved)
        weights = {alias: data[alias] for alias in ALIASES if alias in data}
        if not weights:
            return data
        data = {name: value for name, value in data.items() if name not in ALIASES}
        try:
            critics = _critic_entries(data.get("critics", DEFAULT_CRITICS))
        except ValueError:
            return data  # the critics field's own validator says what is wrong
        errors = []
        for alias, weight in weights.items():
            problem = _alias_problem(alias, weight, critics)
            if problem:
                errors.append(_error("weight_alias", problem, (alias,), weight))
                continue
            for name in (name for name in ALIASES[alias] if name in critics):
                settings = critics[name]
                if settings is None or isinstance(settings, Mapping | BaseModel):
                    critics[name] = {**_as_fields(settings), "weight": float(weight)}
        if errors:
            raise ValidationError.from_exception_data("DWAConfig", errors)
        data["critics"] = critics
        return data

    @field_validator("critics", mode="before")
    @classmethod
    def _critics_by_name(cls, value: Any) -> dict[str, CriticConfig]:
        return critic_configs(value)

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

    @field_validator("dt", "horizon")
    @classmethod
    def _finite(cls, value: float) -> float:
        if not math.isfinite(value):
            raise ValueError(f"must be finite, got {value!r}")
        return value

    @model_validator(mode="after")
    def _horizon_covers_a_step(self) -> DWAConfig:
        if self.horizon < self.dt:
            raise ValueError(f"horizon={self.horizon} s must be >= dt={self.dt} s")
        return self

    @property
    def steps(self) -> int:
        """Rollout length in control periods."""
        return max(1, round(self.horizon / self.dt))


def _alias_problem(alias: str, weight: Any, critics: dict[str, Any]) -> str | None:
    """Why `alias=weight` cannot set the weights of its critics in `critics` (None: it can)."""
    if isinstance(weight, bool) or not isinstance(weight, int | float):
        return f"must be a number, got {weight!r}"
    if not (math.isfinite(weight) and weight >= 0):
        return f"must be finite and >= 0, got {weight!r}"
    targets = [name for name in ALIASES[alias] if name in critics]
    if not targets:
        owners = " or ".join(ALIASES[alias])
        listed = ", ".join(critics) or "none"
        return f"sets the weight of the {owners} critic, which critics does not list ({listed})"
    for name in targets:
        if "weight" in _given_fields(critics[name]):
            return f"and critics.{name}.weight both set that weight: give one"
    return None


def _given_fields(settings: Any) -> set[str]:
    if isinstance(settings, BaseModel):
        return set(settings.model_fields_set)
    return set(settings) if isinstance(settings, Mapping) else set()


def _as_fields(settings: Mapping[str, Any] | BaseModel | None) -> dict[str, Any]:
    if isinstance(settings, BaseModel):
        return settings.model_dump(exclude_unset=True)
    return dict(settings) if settings is not None else {}
