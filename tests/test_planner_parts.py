"""Unit tests of the planner's parts: window, rollout, distance field, critics registry."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest

from vlm_social_nav.planner import (
    CRITICS,
    Critic,
    CriticConfig,
    DWAConfig,
    DWAPlanner,
    dynamic_window,
    register_critic,
    sample_window,
)
from vlm_social_nav.planner.critics.heading import HeadingConfig, HeadingCritic
from vlm_social_nav.planner.distance import (
    LOCAL_TREE_POINTS,
    ObstacleField,
    nearest_distance_brute,
    nearest_distance_kdtree,
)
from vlm_social_nav.planner.rollout import Trajectories, rollout, rollout_grid
from vlm_social_nav.planner.window import window_samples
from vlm_social_nav.types import RobotLimits, RobotState

LIMITS = RobotLimits()


def test_dynamic_window_is_the_accelerations_over_one_period() -> None:
    window = dynamic_window(RobotState(0, 0, 0, v=0.3, w=0.1), LIMITS, 0.1)
    assert window.v_min == pytest.approx(0.3 - 0.03)
    assert window.v_max == pytest.approx(0.3 + 0.03)
    assert window.w_min == pytest.approx(0.1 - 0.35)
    assert window.w_max == pytest.approx(0.1 + 0.35)


def test_dynamic_window_is_clipped_to_the_limits() -> None:
    window = dynamic_window(RobotState(0, 0, 0, v=0.0, w=1.9), LIMITS, 0.1)
    assert window.v_min == 0.0 and window.v_max == pytest.approx(0.03)
    assert window.w_max == LIMITS.max_yaw_rate
    spike = dynamic_window(RobotState(0, 0, 0, v=5.0, w=-9.0), LIMITS, 0.1)
    assert spike.v_min == spike.v_max == LIMITS.max_speed
    assert spike.w_min == spike.w_max == -LIMITS.max_yaw_rate


def test_samples_cover_the_window_and_include_stop_and_straight() -> None:
    window = dynamic_window(RobotState(0, 0, 0, v=0.01, w=0.02), LIMITS, 0.1)
    v, w = window_samples(window, 21, 41)
    assert v[0] == window.v_min and v[-1] == window.v_max
    assert w[0] == window.w_min and w[-1] == window.w_max
    assert 0.0 in v and 0.0 in w
    grid = sample_window(window, 21, 41)
    assert grid.shape == (21 * 41, 2)
    assert np.all(grid[:41, 0] == v[0])  # v-major


def test_rollout_grid_equals_the_per_candidate_rollout() -> None:
    state = RobotState(1.0, -2.0, 0.7, 0.4, 0.2)
    v = np.linspace(0.1, 0.5, 5)
    w = np.linspace(-1.0, 1.0, 7)
    grid = rollout_grid(state, v, w, 0.1, 25)
    plain = rollout(state, grid.candidates, 0.1, 25)
    np.testing.assert_allclose(grid.poses, plain.poses, atol=1e-12)


def test_rollout_follows_the_unicycle_model() -> None:
    state = RobotState(0.0, 0.0, 0.0)
    straight = rollout(state, np.array([[0.5, 0.0]]), 0.1, 20)
    np.testing.assert_allclose(straight.poses[0, -1], [1.0, 0.0, 0.0], atol=1e-12)
    # constant w: a circle of radius v / w back near the start after one turn
    turn = rollout(state, np.array([[0.5, 1.0]]), math.pi / 100, 200)
    assert turn.theta[0, -1] == pytest.approx(2 * math.pi)
    assert np.hypot(turn.x[0, -1], turn.y[0, -1]) < 0.02
    assert np.max(turn.y[0]) == pytest.approx(1.0, abs=0.02)  # diameter 2 v / w


def test_distance_methods_agree() -> None:
    rng = np.random.default_rng(3)
    points = rng.uniform(-3, 3, size=(360, 2))
    queries = rng.uniform(-2, 2, size=(2000, 2))
    brute = nearest_distance_brute(points, queries)
    np.testing.assert_allclose(nearest_distance_kdtree(points, queries), brute)
    cap = 0.8
    field = ObstacleField.covering(points, queries[:, 0], queries[:, 1], cap, 0.05)
    approx = field.distance(queries)
    assert np.all(np.abs(approx - np.minimum(brute, cap)) <= field.error + 1e-12)
    np.testing.assert_allclose(field.exact_xy(queries[:, 0], queries[:, 1]), np.minimum(brute, cap))
    # outside its box the field answers exactly, from the tree
    far = np.array([[10.0, 10.0], [-2.9, 2.9]])
    np.testing.assert_allclose(
        field.distance(far), np.minimum(nearest_distance_brute(points, far), cap)
    )


def test_one_exact_point_is_the_trees_answer_bit_for_bit() -> None:
    """exact_point searches a small cloud by brute force: the same float as the tree's
    (and the cap, and no points), for clouds of any scale; a big cloud goes to exact_xy."""
    rng = np.random.default_rng(11)
    for scale in (0.01, 1.0, 300.0):
        points = rng.uniform(-3, 3, size=(360, 2)) * scale
        field = ObstacleField(points, (-1, -1), (1, 1), 0.8 * scale, 0.05 * scale)
        for x, y in rng.uniform(-4, 4, size=(200, 2)) * scale:
            assert field.exact_point(x, y) == float(field.exact_xy(np.array([x]), np.array([y]))[0])
    big = rng.uniform(-3, 3, size=(LOCAL_TREE_POINTS + 1, 2))
    field = ObstacleField(big, (-1, -1), (1, 1), 0.8, 0.05)
    truth = min(float(nearest_distance_brute(big, np.array([[0.2, 0.3]]))[0]), 0.8)
    assert field.exact_point(0.2, 0.3) == pytest.approx(truth, abs=1e-12)
    assert ObstacleField(np.zeros((0, 2)), (0, 0), (1, 1), 0.7, 0.05).exact_point(0, 0) == 0.7


def test_grid_covers_exactly_the_box_the_grid_answers() -> None:
    """grid_covers is True where distance_xy reads the grid, False where it asks the tree:
    points on and just beyond the box's edges (lo (0, 0), hi (1, 2))."""
    points = np.array([[0.5, 0.5], [3.0, 3.0]])
    field = ObstacleField(points, (0.0, 0.0), (1.0, 2.0), 0.5, 0.05)
    e = 1e-6
    inside = [(e, e), (1.0 - e, 2.0 - e), (0.5, 1.0), (1.0 - e, e), (e, 2.0 - e)]
    outside = [(-e, 0.5), (1.0 + e, 0.5), (0.5, -e), (0.5, 2.0 + e), (9.0, 9.0)]
    assert all(field.grid_covers(x, y) for x, y in inside)
    assert not any(field.grid_covers(x, y) for x, y in outside)


def test_distance_field_without_points_returns_the_cap() -> None:
    field = ObstacleField(np.zeros((0, 2)), (0, 0), (1, 1), 0.7, 0.05)
    assert np.all(field.distance(np.array([[0.5, 0.5], [9.0, 9.0]])) == 0.7)
    lonely = ObstacleField(np.array([[50.0, 50.0]]), (0, 0), (1, 1), 0.7, 0.05)
    assert np.all(lonely.distance(np.array([[0.5, 0.5]])) == 0.7)


@pytest.fixture
def scratch_critics(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """Critics registered in a test are gone after it (the registry's entries restored)."""
    CRITICS.names()  # load the package's critics first
    monkeypatch.setattr(CRITICS, "_entries", dict(CRITICS._entries))
    yield


def test_every_default_critic_is_registered_with_its_config_class() -> None:
    assert set(DWAConfig().critics) <= set(CRITICS)
    names = ["goal", "heading", "obstacle", "path", "proxemics", "social", "speed"]
    assert CRITICS.names() == names
    for name in CRITICS:
        critic = CRITICS.get(name)
        assert critic.name == name and issubclass(critic.config_type, CriticConfig)
        assert isinstance(DWAConfig(critics=[name]).critics[name], critic.config_type)


def test_adding_a_critic_is_one_registered_class(scratch_critics: None) -> None:
    """A new critic plugs in by name, with its own config class and weight."""

    class PreferLeftConfig(CriticConfig):
        weight: float = 5.0

    @register_critic("test_prefer_left")
    class PreferLeft(Critic):
        config_type = PreferLeftConfig

        def score(self, trajectories: Trajectories) -> np.ndarray:
            return -trajectories.w  # cheaper the more it turns left

    state = RobotState(0.0, 0.0, 0.0, v=0.3)
    base = DWAPlanner().plan(state, (3.0, 0.0))
    config = DWAConfig(critics={**DWAConfig().critics, "test_prefer_left": {}})
    assert list(config.critics)[-1] == "test_prefer_left"
    plan = DWAPlanner(config).plan(state, (3.0, 0.0))
    assert plan.weights["test_prefer_left"] == 5.0
    assert "test_prefer_left" in plan.costs
    assert plan.command.w > base.command.w
    assert plan.command.w == pytest.approx(plan.window.w_max)


def test_registering_a_critic_name_twice_is_an_error(scratch_critics: None) -> None:
    class OtherHeading(Critic):
        def score(self, trajectories: Trajectories) -> np.ndarray:
            return np.zeros(len(trajectories))

    with pytest.raises(ValueError, match=r"critic 'heading' is registered twice"):
        register_critic("heading")(OtherHeading)
    assert CRITICS.get("heading") is HeadingCritic and OtherHeading.name == ""
    register_critic("heading")(HeadingCritic)  # the same class again (a reload) is no second one


def test_a_critic_needs_a_config_class(scratch_critics: None) -> None:
    class Untyped(Critic):
        config_type = dict  # type: ignore[assignment]

    with pytest.raises(TypeError, match="CriticConfig"):
        register_critic("test_untyped")(Untyped)
    assert "test_untyped" not in CRITICS


def test_a_critic_returning_nan_vetoes_instead_of_poisoning_the_choice(
    scratch_critics: None,
) -> None:
    @register_critic("test_nan_on_right")
    class NanOnRight(Critic):
        def score(self, trajectories: Trajectories) -> np.ndarray:
            return np.where(trajectories.w < 0, np.nan, 0.0)

    config = DWAConfig(critics=("goal", "obstacle", "test_nan_on_right"))
    plan = DWAPlanner(config).plan(RobotState(0, 0, 0, 0.3), (3.0, -3.0))
    assert not np.any(plan.admissible[plan.candidates[:, 1] < 0])
    assert plan.command.w >= 0.0


def test_critic_weights_come_from_the_config() -> None:
    config = DWAConfig(
        alpha=2.0,
        beta=3.0,
        gamma=4.0,
        critics={
            "path": {},
            "heading": HeadingConfig(weight=0.5),
            "speed": {"weight": 0.6},
            "obstacle": None,
            "social": {},
        },
    )
    plan = DWAPlanner(config).plan(RobotState(0, 0, 0), (1.0, 0.0))
    assert plan.weights == {
        "path": 2.0,  # the goal term of eq. 1 (free-space path distance)
        "heading": 0.5,
        "speed": 0.6,
        "obstacle": 3.0,
        "social": 4.0,
    }
