"""Big obstacle clouds (planner.clouds): the cut to what a plan can see, and the exact tree of
the points near the queries, change no collision decision, no cost and no command.

References: numpy masks and formulas written out here, scipy's cKDTree over the whole cloud
for exact distances, and the same planner with the reduction switched off (the whole cloud,
one tree of every point). The thresholds used to switch the reduction on for big clouds are
set to 0 here, so small clouds (cheap brute force) take the reduced path.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from vlm_social_nav.planner import DWAConfig, DWAPlanner, clouds, distance, dwa
from vlm_social_nav.planner.clouds import crop_radius, crop_square, grid_cells
from vlm_social_nav.planner.distance import ObstacleField
from vlm_social_nav.planner.window import dynamic_window, window_samples
from vlm_social_nav.types import RobotState, TrackedPerson


@pytest.fixture
def reduced(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every cloud, however small, cut and queried through the near points' tree."""
    monkeypatch.setattr(clouds, "CROP_MIN_POINTS", 0)
    monkeypatch.setattr(distance, "LOCAL_TREE_POINTS", 0)


def _whole_cloud_plan(monkeypatch: pytest.MonkeyPatch, *args, **kwargs) -> dwa.Plan:
    """The plan with the reduction switched off: the whole cloud, one tree of all points."""
    with monkeypatch.context() as patch:
        patch.setattr(dwa, "obstacles_near", lambda points, *_: points)
        patch.setattr(distance, "LOCAL_TREE_POINTS", 10**12)
        return DWAPlanner(DWAConfig()).plan(*args, **kwargs)


def _scene(seed: int) -> tuple[RobotState, np.ndarray, np.ndarray]:
    """A robot in a clearing of random size among random clutter, a wall, duplicates and
    points on a 0.05 m lattice (cell boundaries of a grid whose origin is on it)."""
    rng = np.random.default_rng(seed)
    x, y = rng.uniform(-1.0, 1.0, 2)
    state = RobotState(
        float(x),
        float(y),
        float(rng.uniform(-math.pi, math.pi)),
        v=float(rng.uniform(0.0, 0.7)),
        w=float(rng.uniform(-1.0, 1.0)),
    )
    # dense to sparse (the far points matter where the near ones are few)
    clutter = rng.uniform(-4.5, 4.5, (int(rng.choice([40, 200, 1500])), 2))
    clearing = rng.uniform(0.25, 1.0)
    clutter = clutter[np.hypot(clutter[:, 0] - x, clutter[:, 1] - y) > clearing]
    lattice = np.round(rng.uniform(-4.0, 4.0, (int(rng.choice([5, 100])), 2)) / 0.05) * 0.05
    wall = np.stack([np.linspace(-4, 4, 400), np.full(400, y + rng.uniform(0.3, 3.5))], axis=1)
    points = np.concatenate([clutter, lattice, wall, clutter[:30]])  # 30 duplicates
    rng.shuffle(points)
    goal = rng.uniform(-6.0, 6.0, 2)
    return state, goal, points


def _colliding_brute(plan: dwa.Plan, state: RobotState, points: np.ndarray) -> np.ndarray:
    """(K,) the documented collision rule (critics.obstacle) with exact distances (cKDTree of
    the whole cloud): a sample closer than max(radius + step / 2, min(radius + safety_margin
    + step / 2, the robot's distance now)) to a point."""
    cfg = DWAConfig()
    tree = cKDTree(points)
    here = float(tree.query([state.x, state.y])[0])
    samples = plan.trajectories[:, :, :2]
    d, _ = tree.query(samples.reshape(-1, 2))
    d = d.reshape(samples.shape[:2])
    step = np.abs(plan.candidates[:, 0]) * cfg.dt
    base = cfg.limits.radius + cfg.safety_margin
    threshold = np.maximum(cfg.limits.radius + 0.5 * step, np.minimum(base + 0.5 * step, here))
    return np.any(d < threshold[:, None], axis=1)


@pytest.mark.parametrize("seed", range(40))
def test_reduced_plan_matches_brute_force_and_whole_cloud(
    seed: int, reduced: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    state, goal, points = _scene(seed)
    plan = DWAPlanner(DWAConfig()).plan(state, goal, points)
    # the admissible set: exactly the brute-force collision rule (no people, no advice: the
    # obstacle critic alone vetoes; with the defaults the braking rule never binds)
    np.testing.assert_array_equal(plan.admissible, ~_colliding_brute(plan, state, points))
    whole = _whole_cloud_plan(monkeypatch, state, goal, points)
    assert plan.command == whole.command
    assert plan.safe_stop == whole.safe_stop
    np.testing.assert_array_equal(plan.admissible, whole.admissible)
    for name, cost in whole.costs.items():
        np.testing.assert_array_equal(plan.costs[name], cost, err_msg=name)


def test_scenes_test_both_sides_of_the_collision_rule(reduced: None) -> None:
    """The scenes above are not trivial: some candidates collide, some do not."""
    colliding, free = 0, 0
    for seed in range(40):
        state, goal, points = _scene(seed)
        plan = DWAPlanner(DWAConfig()).plan(state, goal, points)
        colliding += int(np.sum(~plan.admissible))
        free += int(np.sum(plan.admissible))
    assert colliding > 1000 and free > 1000


@pytest.mark.parametrize("seed", range(6))
def test_reduced_plan_with_people_matches_whole_cloud(
    seed: int, reduced: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    """People's own points leave the static obstacles before the cut: the same set for the
    distance field, the safe stop and the navigation grid."""
    state, goal, points = _scene(100 + seed)
    rng = np.random.default_rng(seed)
    people = []
    for pid in range(3):
        px, py = state.x + rng.uniform(-2, 2), state.y + rng.uniform(-2, 2)
        people.append(TrackedPerson(pid, float(px), float(py), *rng.uniform(-1, 1, 2)))
        body = np.stack([px + 0.25 * np.cos(np.arange(12)), py + 0.25 * np.sin(np.arange(12))])
        points = np.concatenate([points, body.T])
    # a pair standing together: its walls join the navigation grid's obstacles
    people += [
        TrackedPerson(3, state.x + 1.5, state.y, 0.0, 0.0),
        TrackedPerson(4, state.x + 1.5, state.y + 0.9, 0.0, 0.0),
    ]
    plan = DWAPlanner(DWAConfig()).plan(state, goal, points, people=people)
    whole = _whole_cloud_plan(monkeypatch, state, goal, points, people=people)
    assert plan.command == whole.command
    np.testing.assert_array_equal(plan.admissible, whole.admissible)
    for name, cost in whole.costs.items():
        np.testing.assert_array_equal(plan.costs[name], cost, err_msg=name)


def test_a_cloud_out_of_reach_plans_as_the_whole_cloud(
    reduced: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Every point beyond the cut: nothing near, yet the same costs (distances capped, not
    "no obstacles") and the same navigation grid as with the whole cloud."""
    state = RobotState(0.0, 0.0, 0.0, v=0.3)
    v_values, _ = window_samples(dynamic_window(state, DWAConfig().limits, 0.1), 21, 41)
    half = crop_radius(DWAConfig(), v_values)
    rng = np.random.default_rng(3)
    points = np.concatenate(
        [
            np.stack([np.full(500, half + 0.01), rng.uniform(-8, 8, 500)], axis=1),
            np.stack([rng.uniform(-8, 8, 500), np.full(500, -half - 0.3)], axis=1),
        ]
    )
    assert len(crop_square(points, (0.0, 0.0), half)) == 0
    goal = (12.0, 1.0)
    plan = DWAPlanner(DWAConfig()).plan(state, goal, points)
    whole = _whole_cloud_plan(monkeypatch, state, goal, points)
    assert plan.command == whole.command
    for name, cost in whole.costs.items():
        np.testing.assert_array_equal(plan.costs[name], cost, err_msg=name)
    # and not what an empty cloud gives: the far points still count
    empty = DWAPlanner(DWAConfig()).plan(state, goal, np.zeros((0, 2)))
    assert not np.array_equal(plan.costs["obstacle"], empty.costs["obstacle"])


def test_a_cloud_with_nan_rows_is_treated_as_the_whole_cloud_is(
    reduced: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    state, goal, points = _scene(7)
    points = points.copy()
    points[[5, len(points) // 2]] = [np.nan, 1.0]
    points[-3] = [np.inf, -np.inf]
    outcomes = []
    for plan_with in (
        lambda: DWAPlanner(DWAConfig()).plan(state, goal, points),
        lambda: _whole_cloud_plan(monkeypatch, state, goal, points),
    ):
        try:
            outcomes.append(plan_with().command)
        except ValueError as exc:
            outcomes.append(str(exc))
    assert outcomes[0] == outcomes[1]


def test_crop_square_matches_a_numpy_mask() -> None:
    rng = np.random.default_rng(0)
    centre, half = (1.5, -2.0), 2.25
    points = rng.uniform(-5, 5, (50_000, 2))
    # exactly on the square's sides and corners, and just outside
    edge = np.array([[1.5 + 2.25, -2.0], [1.5 - 2.25, 0.0], [0.0, -2.0 + 2.25], [3.75, -4.25]])
    outside = np.array([[np.nextafter(3.75, 9), -2.0], [1.5, np.nextafter(-4.25, -9)]])
    bad = np.array([[np.nan, 0.0], [0.0, np.inf], [-np.inf, -2.0]])
    points = np.concatenate([points, edge, outside, bad, points[:10]])
    with np.errstate(invalid="ignore"):
        mask = (np.abs(points[:, 0] - 1.5) <= 2.25) & (np.abs(points[:, 1] + 2.0) <= 2.25)
    kept = crop_square(points, centre, half)
    np.testing.assert_array_equal(kept, points[mask])
    assert {tuple(p) for p in edge} <= {tuple(p) for p in kept}
    assert np.isfinite(kept).all()
    # a non-contiguous input (every other row) gives the same rows
    np.testing.assert_array_equal(crop_square(points[::2], centre, half), points[::2][mask[::2]])


@pytest.mark.parametrize("count", [40_000, 3_000])  # the chunked form, the small-cloud form
def test_grid_cells_match_floor_including_cell_boundaries(count: int) -> None:
    rng = np.random.default_rng(1)
    origin, cell, shape = np.array([-1.0, 0.5]), 0.25, (12, 9)
    random = rng.uniform(-2, 4, (count, 2))
    # on cell boundaries and on the grid's first and last edges
    lattice = origin + cell * rng.integers(-1, 14, (500, 2))
    points = np.concatenate([random, lattice, [[np.nan, 1.0], [0.0, np.inf]]])
    with np.errstate(invalid="ignore"):
        ij = np.floor((points - origin) / cell)
        inside = (ij[:, 0] >= 0) & (ij[:, 0] < 12) & (ij[:, 1] >= 0) & (ij[:, 1] < 9)
    ij = ij[inside].astype(int)
    index, flat = grid_cells(points, origin, cell, shape)
    np.testing.assert_array_equal(index, np.flatnonzero(inside))
    np.testing.assert_array_equal(flat, ij[:, 0] * 9 + ij[:, 1])
    assert np.any(lattice[:, 0] == origin[0] + 12 * cell)  # the far edge, outside
    empty_index, empty_flat = grid_cells(np.zeros((0, 2)), origin, cell, shape)
    assert len(empty_index) == 0 and len(empty_flat) == 0


def test_exact_queries_of_a_big_cloud_match_a_tree_of_every_point(reduced: None) -> None:
    """The tree of the points near the queries answers as the tree of all points does, for
    queries anywhere in the box, near its edge and outside the grid."""
    rng = np.random.default_rng(2)
    # dense rings and a few loose points: the queries' nearest distances spread over [0, cap]
    angle = rng.uniform(0, 2 * math.pi, 6000)
    ring = rng.choice([0.4, 1.3, 2.6], 6000)[:, None] * np.stack([np.cos(angle), np.sin(angle)], 1)
    points = np.concatenate([ring, rng.uniform(-3, 3, (30, 2))])
    points = np.concatenate([points, points[:500]])  # duplicates
    cap, h = 0.707, 0.05
    field = ObstacleField(points, (-1.0, -1.0), (1.0, 1.5), cap, h)
    queries = np.concatenate(
        [
            rng.uniform(-1.0, 1.0, (300, 2)),
            rng.uniform(-2.5, 2.5, (300, 2)),  # many outside the box and the grid
            np.array([[-1.0, -1.0], [1.0, 1.5], [-1.0 - cap - h, 0.0]]),
        ]
    )
    tree = cKDTree(points)
    spread = tree.query(queries)[0]
    assert np.sum((spread > 0.5 * cap) & (spread < cap)) > 50
    batches = [queries[:300], queries[300:], queries[-3:], queries]
    batches += [queries[k : k + 1] for k in range(0, len(queries), 3)]  # one query alone
    for q in batches:
        exact = np.minimum(tree.query(q)[0], cap)
        np.testing.assert_array_equal(field.exact_xy(q[:, 0], q[:, 1]), exact)


@pytest.mark.parametrize("seed", range(12))
def test_safe_stop_probe_sees_the_points_of_the_whole_cloud(
    seed: int, reduced: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    """At full speed before a wall nothing is admissible: the safe stop's probe, which starts
    at the end of the slowest rollout, reaches farthest from the robot; loose points out
    there steer its choice as they do with the whole cloud."""
    rng = np.random.default_rng(seed)
    state = RobotState(0.0, 0.0, float(rng.uniform(-0.3, 0.3)), v=0.7, w=float(rng.uniform(-1, 1)))
    wall = np.stack([np.full(200, 0.27), np.linspace(-3, 3, 200)], axis=1)  # blocks step 1
    far = np.stack([rng.uniform(2.4, 3.3, 40), rng.uniform(-2.0, 2.0, 40)], axis=1)
    points = np.concatenate([wall, far])
    goal = (6.0, float(rng.uniform(-3, 3)))
    plan = DWAPlanner(DWAConfig()).plan(state, goal, points)
    assert plan.safe_stop
    whole = _whole_cloud_plan(monkeypatch, state, goal, points)
    assert plan.command == whole.command
