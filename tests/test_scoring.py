"""Eq. 3 (preferred action) and eq. 4 (social cost)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from vlm_social_nav.social.scoring import ScoringConfig, preferred_action, social_cost
from vlm_social_nav.types import DIRECTIONS, SPEEDS, Behavior, RobotLimits


def test_preferred_action_follows_the_tables():
    config = ScoringConfig()
    v_h, w_h = preferred_action(Behavior("right", "slow down"), 0.4, RobotLimits(), config)
    assert v_h == pytest.approx(0.4 + config.speed_delta["slow down"])
    assert w_h == config.direction_delta["right"]
    assert w_h < 0  # right turns are negative
    v_h, w_h = preferred_action(Behavior("left", "speed up"), 0.3, RobotLimits(), config)
    assert v_h == pytest.approx(0.3 + config.speed_delta["speed up"])
    assert w_h > 0
    v_h, w_h = preferred_action(Behavior("straight", "constant"), 0.28, RobotLimits(), config)
    assert (v_h, w_h) == (pytest.approx(0.28), 0.0)


def test_stop_means_zero_speed_whatever_the_velocity():
    for v_t in (0.0, 0.3, 0.7):
        assert preferred_action(Behavior("straight", "stop"), v_t)[0] == 0.0


def test_preferred_action_is_clamped_to_the_limits():
    limits = RobotLimits(max_speed=0.5, max_yaw_rate=0.2)
    config = ScoringConfig(
        speed_delta={"slow down": -1.0, "speed up": 1.0, "constant": 0.0},
        direction_delta={"left": 3.0, "straight": 0.0, "right": -3.0},
    )
    assert preferred_action(Behavior("left", "speed up"), 0.45, limits, config) == (0.5, 0.2)
    assert preferred_action(Behavior("right", "slow down"), 0.1, limits, config) == (0.0, -0.2)


def test_config_rejects_incomplete_tables():
    with pytest.raises(ValueError, match="speed_delta"):
        ScoringConfig(speed_delta={"slow down": -0.1})
    with pytest.raises(ValueError, match="direction_delta"):
        ScoringConfig(direction_delta={"left": 0.1, "right": -0.1, "up": 0.0})


@given(
    st.sampled_from(DIRECTIONS),
    st.sampled_from(SPEEDS),
    st.floats(-2.0, 2.0, allow_nan=False),
)
def test_preferred_action_always_within_limits(direction, speed, v_t):
    limits = RobotLimits()
    v_h, w_h = preferred_action(Behavior(direction, speed), v_t, limits)
    assert limits.min_speed <= v_h <= limits.max_speed
    assert abs(w_h) <= limits.max_yaw_rate


def test_social_cost_is_eq4_vectorised():
    v = np.array([[0.0, 0.2], [0.4, 0.6]])
    w = np.array([[-0.5, 0.0], [0.5, 1.0]])
    cost = social_cost(v, w, v_h=0.2, w_h=0.1, w_l=2.0, w_a=0.5)
    assert cost.shape == (2, 2)
    expected = 2.0 * np.abs(v - 0.2) + 0.5 * np.abs(w - 0.1)
    np.testing.assert_allclose(cost, expected)
    assert social_cost(0.2, 0.1, 0.2, 0.1, 2.0, 0.5) == 0.0
    # The preferred action is the unique minimiser over a grid.
    vv, ww = np.meshgrid(np.linspace(0, 0.7, 8), np.linspace(-1, 1, 11))
    c = social_cost(vv, ww, 0.3, -0.2, 1.0, 1.0)
    i = np.unravel_index(np.argmin(c), c.shape)
    assert (vv[i], ww[i]) == (pytest.approx(0.3), pytest.approx(-0.2))
