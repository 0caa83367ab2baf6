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


def test_nearest_distance_functions_with_no_point_and_with_one_point() -> None:
    queries = np.array([[0.0, 0.0], [3.0, 4.0], [-1.0, 2.0]])
    for nearest in (nearest_distance_brute, nearest_distance_kdtree):
        none = nearest(np.zeros((0, 2)), queries)
        assert none.shape == (3,) and np.all(np.isinf(none))
        np.testing.assert_allclose(
            nearest(np.array([[0.0, 2.0]]), queries), [2.0, 3.6055512754639896, 1.0]
        )


def test_a_field_of_one_point_answers_by_hand() -> None:
    """One point at (0.3, 0.4), cap 0.8: grid within its error, exact lookups exact, the cap
    beyond it; the counter counts each exact query once."""
    field = ObstacleField(np.array([[0.3, 0.4]]), (0.0, 0.0), (1.0, 1.0), 0.8, 0.05)
    assert field.grid is not None and field.error == 0.05 * math.sqrt(2.0)
    x, y = np.array([0.0, 0.3, 1.0]), np.array([0.0, 0.9, 1.0])
    truth = np.minimum(np.hypot(x - 0.3, y - 0.4), 0.8)  # 0.5, 0.5, 0.8 (0.92 capped)
    assert np.all(np.abs(field.distance_xy(x, y) - truth) <= field.error + 1e-12)
    assert field.exact_queries == 0
    # no tree yet: exact_point by brute force, one query each
    assert field.exact_point(0.0, 0.0) == pytest.approx(0.5) and field.exact_queries == 1
    assert field.exact_point(5.0, 5.0) == 0.8 and field.exact_queries == 2
    assert field._tree is None
    np.testing.assert_allclose(field.exact_xy(x, y), truth, atol=1e-12)
    assert field.exact_queries == 5 and field._tree is not None
    # now with the tree built: exact_point asks it
    assert field.exact_point(0.3, 0.9) == pytest.approx(0.5) and field.exact_queries == 6


def test_distance_xy_mixes_grid_and_exact_answers_in_one_call() -> None:
    """Queries inside and outside the box in one call: those inside get exactly what an
    in-box call gives, those outside the exact (capped) distance. A box whose origin differs
    in x and y (lo (0, 5))."""
    rng = np.random.default_rng(21)
    points = rng.uniform([-2.0, 3.0], [3.0, 8.0], size=(300, 2))
    field = ObstacleField(points, (0.0, 5.0), (1.0, 6.5), 0.6, 0.05)
    inside = rng.uniform([0.0, 5.0], [1.0, 6.5], size=(50, 2))
    outside = np.array([[-1.5, 5.5], [2.0, 6.0], [0.5, 3.5], [0.5, 8.0], [9.0, 9.0]])
    grid = field.distance_xy(inside[:, 0].copy(), inside[:, 1].copy(), in_box=True)
    mixed = field.distance_xy(
        np.r_[inside[:, 0], outside[:, 0]], np.r_[inside[:, 1], outside[:, 1]]
    )
    np.testing.assert_array_equal(mixed[:50], grid)
    exact = np.minimum(nearest_distance_brute(points, outside), 0.6)
    np.testing.assert_allclose(mixed[50:], exact, atol=1e-12)
    assert np.all(
        np.abs(grid - np.minimum(nearest_distance_brute(points, inside), 0.6))
        <= field.error + 1e-12
    )
    # every x inside, one y outside (and the other way round): that one still exact
    for xs, ys in (([0.5, 0.5], [5.5, 3.5]), ([0.5, 2.0], [5.5, 5.5])):
        got = field.distance_xy(np.array(xs), np.array(ys))
        want = np.minimum(nearest_distance_brute(points, np.column_stack([xs, ys])), 0.6)
        assert abs(got[0] - want[0]) <= field.error + 1e-12
        assert got[1] == pytest.approx(want[1], abs=1e-12)
    empty = ObstacleField(np.zeros((0, 2)), (0.0, 5.0), (1.0, 6.5), 0.6, 0.05)
    np.testing.assert_array_equal(empty.exact_xy(np.array([0.5, 9.0]), np.array([5.5, 9.0])), 0.6)
    assert field.grid_covers(0.5, 5.5) and not field.grid_covers(0.5, 3.5)
    assert not field.grid_covers(-1.5, 5.5) and not field.grid_covers(0.5, 8.0)


def test_the_near_points_of_a_big_cloud_hold_every_point_within_cap_and_little_more() -> None:
    """_points_near: every point within cap of a query (what the exact answer needs), and
    none farther than cap + 2 h sqrt(2) from every query (cell centres within cap + h sqrt(2)
    of a query's cell centre); near the grid's edge, the square around the queries widened
    by cap instead: nothing beyond it."""
    rng = np.random.default_rng(22)
    cap, h = 0.5, 0.05
    queries = rng.uniform(-0.8, 0.8, size=(20, 2))
    # and, around each query, a ring of points just inside cap: the hardest to keep
    angle = np.linspace(0.0, 2.0 * math.pi, 360, endpoint=False)
    rings = queries[:, None, :] + (cap - 1e-6) * np.stack([np.cos(angle), np.sin(angle)], 1)
    points = np.concatenate([rng.uniform(-4.0, 4.0, size=(8000, 2)), rings.reshape(-1, 2)])
    field = ObstacleField(points, (-1.0, -1.0), (1.0, 1.0), cap, h)
    near = field._points_near(queries[:, 0], queries[:, 1])
    gap = np.sqrt(((points[:, None, :] - queries[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
    needed = {tuple(p) for p in points[gap <= cap]}
    got = {tuple(p) for p in near}
    assert needed <= got
    assert np.all(np.sqrt(((near[:, None, :] - queries[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
                  <= cap + 2 * h * math.sqrt(2.0) + 1e-9)  # fmt: skip
    edge = np.array([[-1.0 - cap - 0.5 * h, 0.2], [0.3, 0.1]])  # its cap disc leaves the grid
    near = field._points_near(edge[:, 0], edge[:, 1])
    centre = (edge.min(axis=0) + edge.max(axis=0)) / 2
    half = 0.5 * (edge.max(axis=0) - edge.min(axis=0)).max() + cap
    within = np.all(np.abs(points - centre) <= half, axis=1)
    assert {tuple(p) for p in near} == {tuple(p) for p in points[within]}
    tall = np.array([[0.0, -1.0 - cap - 0.5 * h], [0.1, 0.9]])  # spread in y, below the grid
    near = field._points_near(tall[:, 0], tall[:, 1])
    centre = (tall.min(axis=0) + tall.max(axis=0)) / 2
    half = 0.5 * (tall.max(axis=0) - tall.min(axis=0)).max() + cap
    within = np.all(np.abs(points - centre) <= half, axis=1)
    assert {tuple(p) for p in near} == {tuple(p) for p in points[within]}


def test_the_box_is_closed_on_its_exact_edges() -> None:
    """Binary-exact numbers (cells of 0.25 m, cap 0.5, the box (1, 1)..(2, 2): cell units
    u = 3 and 7 on its edges): a query exactly on an edge is the grid's (grid_covers, and
    distance_xy answers it from the grid in a mixed call); a query exactly cap from the grid's
    side keeps the near points' cell search (no fallback to the square)."""
    points = np.array([[0.6, 1.3], [2.45, 1.7], [1.5, 2.35], [1.2, 0.55], [1.9, 1.1]])
    field = ObstacleField(points, (1.0, 1.0), (2.0, 2.0), 0.5, 0.25)
    assert (field.inner_lo, *field.inner_hi) == (3.0, 7.0, 7.0)
    edges = [(1.0, 1.5), (2.0, 1.5), (1.5, 1.0), (1.5, 2.0)]
    assert all(field.grid_covers(x, y) for x, y in edges)
    x = np.array([e[0] for e in edges] + [9.0])  # plus one outside: the mixed call
    y = np.array([e[1] for e in edges] + [9.0])
    grid = field.distance_xy(x[:4].copy(), y[:4].copy(), in_box=True)
    exact = np.minimum(nearest_distance_brute(points, np.column_stack([x, y])), 0.5)
    assert not np.allclose(grid, exact[:4])  # the two answers differ here
    np.testing.assert_array_equal(field.distance_xy(x, y)[:4], grid)
    # _points_near in cell units: the cap disc of a query at u = cap / h = 2 stays in the grid
    big = np.concatenate([points, np.random.default_rng(3).uniform(0.0, 3.0, (200, 2))])
    field = ObstacleField(big, (1.0, 1.0), (2.0, 2.0), 0.5, 0.25)
    at = (field.origin[0] + 0.5, 1.5)  # u exactly 2
    near = field._points_near(np.array([at[0]]), np.array([at[1]]))
    # the cell search by hand: the points of the grid cells whose centre lies within
    # cap + h sqrt(2) of the query's cell centre (the square around it would be another set)
    cell = np.floor((big - field.origin) / 0.25)
    query = np.floor((np.array(at) - field.origin) / 0.25)
    in_grid = np.all((cell >= 0) & (cell < np.array(field.shape)), axis=1)
    reach = np.hypot(*(cell - query).T) * 0.25 <= 0.5 + 0.25 * math.sqrt(2.0) + 1e-9
    assert {tuple(p) for p in near} == {tuple(p) for p in big[in_grid & reach]}
    square = np.all(np.abs(big - np.array(at)) <= 0.5 * (1 + 1e-9) + 1e-9, axis=1)
    assert square.sum() != len(near)
    # the same on the lower y edge (w = 2); on the upper edges (u = shape - 2, w likewise) the
    # cap disc reaches the grid's last cell edge: the square around the query instead
    nx, ny = field.shape
    for at, fallback in (
        ((1.5, field.origin[1] + 0.5), False),
        ((field.origin[0] + (nx - 2) * 0.25, 1.5), True),
        ((1.5, field.origin[1] + (ny - 2) * 0.25), True),
    ):
        near = field._points_near(np.array([at[0]]), np.array([at[1]]))
        if fallback:
            square = np.all(np.abs(big - np.array(at)) <= 0.5 * (1 + 1e-9) + 1e-9, axis=1)
            expected = big[square]
        else:
            query = np.floor((np.array(at) - field.origin) / 0.25)
            reach = np.hypot(*(cell - query).T) * 0.25 <= 0.5 + 0.25 * math.sqrt(2.0) + 1e-9
            expected = big[in_grid & reach]
        assert {tuple(p) for p in near} == {tuple(p) for p in expected}
