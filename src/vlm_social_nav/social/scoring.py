"""VLM-based scoring (paper, section III-C): behaviour -> preferred action -> social cost.

Pure functions on numbers and arrays; imports only `vlm_social_nav.types` (and pydantic for
the configuration).

The paper's mapping (eq. 3): the answer "Move DIRECTION with SPEED" becomes the preferred
action `v_h = v_t + delta_s(SPEED)`, `w_h = delta_d(DIRECTION)` (left > 0, right < 0), where
`v_t` is the robot's linear velocity when the question was asked. `stop` is not a delta: it
means `v_h = 0`. The paper gives no numbers for the tables; the defaults below are ours
(documented in docs/social.md) and sized for a TurtleBot 2 walking at 0.3-0.5 m/s.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import ConfigDict, Field, field_validator

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.types import DIRECTIONS, SPEEDS, Behavior, RobotLimits

# The speeds that are deltas on v_t; "stop" is absolute (v_h = 0).
DELTA_SPEEDS: tuple[str, ...] = tuple(s for s in SPEEDS if s != "stop")


class ScoringConfig(FiniteModel):
    """The delta tables of eq. 3 (paper, section III-C)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    speed_delta: dict[str, float] = Field(
        default_factory=lambda: {"slow down": -0.15, "speed up": 0.15, "constant": 0.0},
        description="delta_s [m/s] added to the current linear velocity v_t, per SPEED word "
        "('slow down', 'speed up', 'constant'); 'stop' always means v_h = 0",
    )
    direction_delta: dict[str, float] = Field(
        default_factory=lambda: {"left": 0.3, "straight": 0.0, "right": -0.3},
        description="delta_d [rad/s]: the preferred angular velocity w_h per DIRECTION word "
        "(left > 0 turns left, right < 0)",
    )

    velocity_at: Literal["query", "answer"] | None = Field(
        None,
        description="the linear velocity v_t that eq. 3 adds delta_s to: 'query' (when the "
        "question was asked: the speed in the prompt, the paper) or 'answer' (when the "
        "answer arrives: the robot has moved on); None: 'answer' with the advisor's "
        "reflexes, 'query' without (docs/social.md)",
    )
    heading: Literal["robot", "path"] | None = Field(
        None,
        description="what an answer's DIRECTION turns against: 'robot' (w_h = delta_d is the "
        "turn rate itself, the paper: 'straight' holds whatever heading the robot has when "
        "the answer arrives) or 'path' (w_h = delta_d plus the turn back onto the way to the "
        "goal: 'straight' means on along the way; the planner's social critic adds it, "
        "SocialConfig.path_gain); None: 'path' with the advisor's reflexes, 'robot' without",
    )

    @field_validator("speed_delta")
    @classmethod
    def _check_speed_keys(cls, table: dict[str, float]) -> dict[str, float]:
        if set(table) != set(DELTA_SPEEDS):
            raise ValueError(
                f"ScoringConfig.speed_delta has keys {sorted(table)}; it must have exactly "
                f"{list(DELTA_SPEEDS)} ('stop' is fixed: v_h = 0)"
            )
        return table

    @field_validator("direction_delta")
    @classmethod
    def _check_direction_keys(cls, table: dict[str, float]) -> dict[str, float]:
        if set(table) != set(DIRECTIONS):
            raise ValueError(
                f"ScoringConfig.direction_delta has keys {sorted(table)}; it must have exactly "
                f"{list(DIRECTIONS)}"
            )
        return table


def preferred_action(
    behavior: Behavior,
    v_t: float,
    limits: RobotLimits | None = None,
    config: ScoringConfig | None = None,
) -> tuple[float, float]:
    """Paper eq. 3: the preferred action (v_h, w_h) for a parsed answer, clamped to the limits.

    `v_t` is the linear velocity [m/s] the robot had when the VLM was asked (the one in the
    prompt's ego state).
    """
    limits = limits or RobotLimits()
    config = config or ScoringConfig()
    stop = behavior.speed == "stop"
    v_h = 0.0 if stop else float(v_t) + config.speed_delta[behavior.speed]
    w_h = config.direction_delta[behavior.direction]
    v_h = min(max(v_h, limits.min_speed), limits.max_speed)
    w_h = min(max(w_h, -limits.max_yaw_rate), limits.max_yaw_rate)
    return float(v_h), float(w_h)


def social_cost(
    v: np.ndarray, w: np.ndarray, v_h: float, w_h: float, w_l: float, w_a: float
) -> np.ndarray:
    """Paper eq. 4: C_social = w_l * |v - v_h| + w_a * |w - w_h|, for arrays of candidates.

    `v`, `w` are the candidate actions [m/s], [rad/s] (any broadcastable shapes), `(v_h, w_h)`
    the preferred action, `w_l`, `w_a` the non-negative weights.
    """
    return w_l * np.abs(np.asarray(v, dtype=float) - v_h) + w_a * np.abs(
        np.asarray(w, dtype=float) - w_h
    )
