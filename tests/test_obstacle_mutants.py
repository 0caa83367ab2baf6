"""The obstacle critic (planner/critics/obstacle.py) by hand: the cases that tell its mutants
apart (make mutants MODULE=planner/critics/obstacle.py).

The helpers get small hand-made arrays. The critic itself gets a dyadic world where the distance
grid is exact: every coordinate (robot, rollout samples, continuation samples, obstacle points)
is a multiple of the cell h = 0.125 m and so is the grid's cap, radius 0.25 + influence 0.5 +
safety margin 0.125 = 0.875 m = 7 h. A query and a point then sit on cell corners, the grid's
value h * sqrt(di^2 + dj^2) is their true distance (to rounding, 1e-15 m), and the costs can be
worked out by hand from the geometry.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vlm_social_nav.planner import kernels
from vlm_social_nav.planner.config import DWAConfig
from vlm_social_nav.planner.critics.base import PlanContext
from vlm_social_nav.planner.critics.obstacle import (
    ObstacleConfig,
    ObstacleCritic,
    _body,
    _colliding,
    _distance,
    _distance_here,
    _free_length,
    _hardest_straight_braking,
    _ramp,
    _structure,
    people_ahead,
    people_clearance_samples,
    people_in_reach,
    people_least_clearance,
    people_relief,
    rollout_clearance,
)
from vlm_social_nav.planner.distance import ObstacleField, nearest_distance_brute
from vlm_social_nav.planner.rollout import Trajectories
from vlm_social_nav.planner.window import DynamicWindow
from vlm_social_nav.types import RobotLimits, RobotState, TrackedPerson

H = 0.125  # grid cell [m]
RADIUS = 0.25  # robot radius [m]
SAFETY = 0.125  # safety margin [m]
INFLUENCE = 0.5  # obstacle_influence [m]
BASE = RADIUS + SAFETY  # 0.375 m: the collision distance without the sampling margin
TIGHT = 1e-12  # float rounding of sums of a few dyadic metres [m]


def config(**obstacle: object) -> DWAConfig:
    """The dyadic planner: 4 steps of 0.25 s, max speed 1 m/s, max accel 1 m/s^2, people margin
    0.0625 m; the obstacle critic's own settings from `obstacle` (look-ahead 1 m, 2 samples on
    each continuation, straight to the goal, unless given)."""
    settings: dict[str, object] = {"lookahead": 1.0, "lookahead_samples": 2, "follow_path": False}
    settings.update(obstacle)
    return DWAConfig(
        limits=RobotLimits(radius=RADIUS, max_speed=1.0, max_accel=1.0),
        dt=0.25,
        horizon=1.0,
        safety_margin=SAFETY,
        obstacle_influence=INFLUENCE,
        grid_resolution=H,
        people_margin=0.0625,
        critics={"obstacle": settings},
    )


def straight(
    v: list[float], theta: float = 0.0, start: tuple[float, float] = (0.0, 0.0), steps: int = 4
) -> Trajectories:
    """Candidates driving straight at speeds `v` along `theta` (0 or a multiple of pi / 2 keeps
    them dyadic) from `start`, `steps` samples of dt = 0.25 s."""
    dt = 0.25
    v_ = np.asarray(v, dtype=float)[:, None]
    k = np.arange(1, steps + 1, dtype=float)[None, :]
    c, s = round(math.cos(theta)), round(math.sin(theta))
    x = start[0] + c * v_ * dt * k
    y = start[1] + s * v_ * dt * k
    candidates = np.stack([np.asarray(v, dtype=float), np.zeros(len(v))], axis=1)
    return Trajectories(
        candidates=candidates, x=x, y=y, theta=np.full(x.shape, float(theta)), dt=dt
    )


def make_context(
    trajectories: Trajectories,
    obstacles: np.ndarray | list[list[float]],
    goal: tuple[float, float] = (10.0, 0.0),
    people: tuple[TrackedPerson, ...] = (),
    state: RobotState | None = None,
    cfg: DWAConfig | None = None,
) -> PlanContext:
    """A plan's context outside a planner: the robot at `state` (the origin), the dyadic
    planner unless `cfg`."""
    points = np.asarray(obstacles, dtype=float).reshape(-1, 2)
    return PlanContext(
        state=state if state is not None else RobotState(0.0, 0.0, 0.0),
        goal=np.asarray(goal, dtype=float),
        obstacles=points,
        advice=None,
        config=cfg if cfg is not None else config(),
        window=DynamicWindow(0.0, 1.0, -1.0, 1.0),
        trajectories=trajectories,
        people=people,
    )


def score(ctx: PlanContext) -> np.ndarray:
    """The obstacle critic's costs for the context's candidates, with the config's settings."""
    critic = ObstacleCritic(ctx.config.critics["obstacle"])
    critic.prepare(ctx)
    return critic.score(ctx.trajectories)


# -- the small helpers -------------------------------------------------------------------------


def test_lookahead_length_is_the_setting_or_the_horizons_reach() -> None:
    """`lookahead` when set, else max_speed * steps * dt."""
    cfg = DWAConfig(limits=RobotLimits(max_speed=0.5), dt=0.2, horizon=1.0)  # 5 steps
    assert ObstacleConfig(lookahead=0.3).lookahead_length(cfg) == 0.3
    assert ObstacleConfig().lookahead_length(cfg) == pytest.approx(0.5 * 5 * 0.2, abs=TIGHT)


def test_ramp_is_one_minus_clearance_over_influence_clipped() -> None:
    """clip(1 - c / influence, 0, 1): 1 at and inside contact, 0 beyond the influence."""
    clearance = np.array([-0.25, 0.0, 0.125, 0.375, 0.5, 0.75])
    # 1 - c / 0.5: 1.5 -> 1, 1, 0.75, 0.25, 0, -0.5 -> 0
    np.testing.assert_array_equal(_ramp(clearance, 0.5), [1.0, 1.0, 0.75, 0.25, 0.0, 0.0])


def test_continuation_cost_ramp_when_free_share_lost_when_blocked() -> None:
    """A free continuation costs its ramp; a blocked one 2 - min(free / lookahead, 1) with
    free = horizon_length + step * (index of the first sample with clearance < 0)."""
    clearance = np.array(
        [
            [0.5, 0.25, 0.375],  # free: ramp(0.25 / 0.5) = 0.5
            [0.25, 0.0, 0.125],  # touching (0) is not blocked: ramp(0) = 1
            [0.25, 0.125, -0.125],  # blocked at 2: free = 0.5 + 0.25 * 2 = 1 -> 2 - 1 / 1.25
            [-0.25, -0.5, 0.25],  # blocked at 0: free = 0 + 0 -> 2 - 0 = 2
            [0.25, -0.125, 0.5],  # blocked at 1: free = 1.5 + 0.25 = 1.75 >= 1.25 -> 2 - 1
        ]
    )
    horizon = np.array([0.5, 0.5, 0.5, 0.0, 1.5])
    step = np.array([0.25, 0.25, 0.25, 0.25, 0.25])
    cost = kernels.continuation_costs(clearance, horizon, step, 0.5, 1.25)
    np.testing.assert_allclose(cost, [0.5, 1.0, 2.0 - 0.8, 2.0, 1.0], rtol=0, atol=TIGHT)
    # none blocked: the ramps only
    free = kernels.continuation_costs(clearance[:2], horizon[:2], step[:2], 0.5, 1.25)
    np.testing.assert_allclose(free, [0.5, 1.0], rtol=0, atol=TIGHT)


def test_free_length_up_to_the_first_hit_or_the_whole_path_plus_the_end_clearance() -> None:
    """3 rollout samples of `step`, 2 continuation samples of `step_c` (the docstring's sample
    positions), grid error 0.0625."""
    clearance = np.array(
        [
            [0.5, -0.1, 0.3, 0.3, 0.3],  # hit at rollout sample 1: before = 1 * 0.25
            [0.5, 0.5, 0.5, -0.1, 0.3],  # hit at continuation sample 3: 3 * 0.25 + 0 * 0.5
            [0.5, 0.5, 0.5, 0.5, -0.1],  # hit at 4: 3 * 0.25 + 1 * 0.5
            [0.5, 0.5, 0.5, 0.5, 0.3125],  # none: 3 * 0.25 + 2 * 0.5 + (0.3125 - 0.0625)
            [0.5, 0.5, 0.5, 0.5, 0.03125],  # none, end closer than the error: + 0
            [0.5, 0.0, 0.5, 0.5, 0.0],  # clearance 0 is no hit: the whole path + 0
        ]
    )
    step = np.full(6, 0.25)
    step_c = np.full(6, 0.5)
    free = _free_length(clearance, step, step_c, 3, 0.0625)
    expected = [0.25, 0.75, 1.25, 0.75 + 1.0 + 0.25, 1.75, 1.75]
    np.testing.assert_allclose(free, expected, rtol=0, atol=TIGHT)
    # per-row steps: row 0 with step 0.5 -> 0.5; row 3 with step_c 0.25 -> 0.75 + 0.5 + 0.25
    step[0], step_c[3] = 0.5, 0.25
    free = _free_length(clearance, step, step_c, 3, 0.0625)
    np.testing.assert_allclose(free[[0, 3]], [0.5, 1.5], rtol=0, atol=TIGHT)


def test_distance_is_the_euclidean_norm_in_place() -> None:
    """sqrt(dx^2 + dy^2), written into dx (the docstring's contract)."""
    dx, dy = np.array([3.0, -5.0, 0.0]), np.array([-4.0, 12.0, 0.0])
    out = _distance(dx, dy)
    np.testing.assert_array_equal(out, [5.0, 13.0, 0.0])
    assert out is dx


def test_hardest_straight_braking_is_the_slowest_then_the_straightest() -> None:
    """Among the candidates of speed nearest 0, the one of turn nearest 0."""
    candidates = np.array([[0.5, 0.0], [0.0, 0.5], [0.0, -0.25], [0.0, 0.75], [0.25, 0.0]])
    x = np.zeros((5, 2))
    trajectories = Trajectories(candidates=candidates, x=x, y=x, theta=x, dt=0.25)
    assert _hardest_straight_braking(trajectories) == 2
    # a reversing candidate as the slowest: only it counts (v = -0.125 exactly)
    candidates = np.array([[0.25, 0.0], [-0.125, 0.5], [0.125, 0.0]])
    x = np.zeros((3, 2))
    trajectories = Trajectories(candidates=candidates, x=x, y=x, theta=x, dt=0.25)
    assert _hardest_straight_braking(trajectories) == 1


def one_point_field(cap: float = 0.875) -> ObstacleField:
    """One obstacle point at the origin, a grid of h = 0.125 over [-1, 1]^2 (error h sqrt 2)."""
    return ObstacleField(np.array([[0.0, 0.0]]), (-1.0, -1.0), (1.0, 1.0), cap, H)


def test_colliding_decides_the_grid_band_exactly_and_only_there() -> None:
    """A grid clearance below -error is a sure collision (its row asks no exact query); one in
    [-error, error] is replaced by the exact clearance (distance to the point at the origin
    less the row's threshold), which decides; one above error is left alone."""
    field = one_point_field()
    e = field.error  # 0.125 sqrt 2 = 0.177 m
    clearance = np.array(
        [
            [0.75, 0.0625, -0.25],  # sure (-0.25 < -e): colliding, the 0.0625 not refined
            [0.75, 0.0625, 0.5],  # refined: |(0.5, 0)| - 0.375 = 0.125 -> free
            [0.75, -0.0625, 0.5],  # refined: |(0.25, 0)| - 0.375 = -0.125 -> colliding
            [e, -e, 0.75],  # both band edges refined: 0.5 - 0.375 = 0.125 each -> free
            [0.75, 0.0625, 0.75],  # refined: |(0.375, 0)| - 0.375 = 0 exactly -> free
            [0.75, 0.0625, 0.75],  # threshold 0.25: |(0, 0.375)| - 0.25 = 0.125 -> free
        ]
    )
    x = np.array(
        [[1, 0.5, 0], [1, 0.5, 1], [1, 0.25, 1], [0.5, 0, 1], [1, 0.375, 1], [1, 0, 1]], dtype=float
    )
    y = np.array(
        [[0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0.5, 0], [0, 0, 0], [0, 0.375, 0]], dtype=float
    )
    threshold = np.array([0.375, 0.375, 0.375, 0.375, 0.375, 0.25])
    expected = clearance.copy()
    expected[1, 1], expected[2, 1], expected[3, 0], expected[3, 1] = 0.125, -0.125, 0.125, 0.125
    expected[4, 1], expected[5, 1] = 0.0, 0.125
    colliding, least = _colliding(clearance, x, y, threshold, field)
    np.testing.assert_array_equal(colliding, [True, False, True, False, False, False])
    np.testing.assert_allclose(clearance, expected, rtol=0, atol=TIGHT)
    # each row's least clearance after the refinement: row 0 its sure -0.25; rows 1-5 the
    # least of the refined row (0.125, -0.125, 0.125, 0, 0.125)
    np.testing.assert_allclose(least, [-0.25, 0.125, -0.125, 0.125, 0.0, 0.125], rtol=0, atol=TIGHT)
    # the band samples of rows 1 to 5, none of row 0: row 3's -e first (round 1, free at
    # 0.125), then its e (round 2, the row still admissible); the others have one each
    assert field.exact_queries == 6


def test_colliding_without_band_samples_asks_nothing() -> None:
    """All samples clear of the band: the grid decides alone, nothing changes."""
    field = one_point_field()
    clearance = np.array([[0.5, -0.5], [0.5, 0.75]])
    before = clearance.copy()
    colliding, least = _colliding(clearance, np.ones((2, 2)), np.ones((2, 2)), np.zeros(2), field)
    np.testing.assert_array_equal(colliding, [True, False])
    np.testing.assert_array_equal(least, [-0.5, 0.5])  # the rows' minima, unrefined
    np.testing.assert_array_equal(clearance, before)
    assert field.exact_queries == 0


def test_distance_here_trusts_the_grid_only_surely_outside() -> None:
    """The robot at (0.5, 0.25) from the point at the origin: exact distance sqrt(0.3125) =
    0.559 m; the grid's cells give the same (dyadic). Beyond `outside` + error: the grid's
    answer, no exact query; at or below: the tree's."""
    cfg = config()
    field = one_point_field(cap=2.0)
    ctx = make_context(straight([0.0]), [[0.0, 0.0]], state=RobotState(0.5, 0.25, 0.0), cfg=cfg)
    d = math.sqrt(0.5**2 + 0.25**2)
    assert _distance_here(ctx, field, 0.25) == pytest.approx(d, abs=TIGHT)
    assert field.exact_queries == 0
    grid = float(field.distance_xy(np.array([0.5]), np.array([0.25]))[0])
    outside = grid - field.error
    assert outside + field.error == grid  # the edge itself: still the grid's answer
    assert _distance_here(ctx, field, outside) == grid
    assert field.exact_queries == 0
    assert _distance_here(ctx, field, outside + 1e-9) == pytest.approx(d, abs=TIGHT)
    assert field.exact_queries == 1


def test_distance_here_returns_the_exact_distance_where_the_grid_is_off() -> None:
    """A point off the cell corners, (0.05, 0.02): the grid snaps it to (0, 0), the tree does
    not; the robot at (0.5, 0.25): grid 0.559 m, exact 0.505 m, below outside 0.5 + error:
    the exact distance."""
    field = ObstacleField(np.array([[0.05, 0.02]]), (-1.0, -1.0), (1.0, 1.0), 2.0, H)
    ctx = make_context(straight([0.0]), [[0.05, 0.02]], state=RobotState(0.5, 0.25, 0.0))
    exact = math.hypot(0.45, 0.23)
    assert _distance_here(ctx, field, 0.5) == pytest.approx(exact, abs=TIGHT)
    assert field.exact_queries == 1


# -- people --------------------------------------------------------------------------------------

PEOPLE_MARGIN = 0.0625
OFFSET = (1.5, -2.5)  # the people scenes sit here: nothing may assume the robot at the origin
PEOPLE = (
    # ahead and left, walking toward the robot's side at 0.5 m/s, uncertain by 0.0625 m
    TrackedPerson(1, 1.5, 0.5, -0.5, 0.0, radius=0.25, position_std=0.0625),
    # right, walking up at 0.5 m/s (0.3, 0.4): speed 0.5
    TrackedPerson(2, 0.5, -1.0, 0.3, 0.4, radius=0.3125),
    # far and still
    TrackedPerson(3, 5.0, 5.0, 0.0, 0.0),
)


def shifted(people: tuple[TrackedPerson, ...]) -> tuple[TrackedPerson, ...]:
    """The people moved by OFFSET."""
    return tuple(
        TrackedPerson(
            p.id,
            p.x + OFFSET[0],
            p.y + OFFSET[1],
            p.vx,
            p.vy,
            radius=p.radius,
            position_std=p.position_std,
        )
        for p in people
    )


def body(person: TrackedPerson) -> float:
    """radius + safety + people margin + person radius + position std [m]."""
    return RADIUS + SAFETY + PEOPLE_MARGIN + person.radius + person.position_std


def centre(person: TrackedPerson, t: float) -> tuple[float, float]:
    """Constant velocity, predicted up to prediction_horizon (2.5 s, beyond this horizon)."""
    return person.x + person.vx * t, person.y + person.vy * t


def people_context() -> PlanContext:
    """Candidates 0.5, 0.25 and 0 m/s straight along +x from OFFSET (4 steps of 0.25 s), the
    people moved by OFFSET."""
    return make_context(
        straight([0.5, 0.25, 0.0], start=OFFSET),
        np.zeros((0, 2)),
        people=shifted(PEOPLE),
        state=RobotState(*OFFSET, 0.0),
    )


def brute_samples(ctx: PlanContext, rows: list[int], near: list[int]) -> np.ndarray:
    """(k, T) the module docstring's clearance from the people `near` at every sample, pose at
    step j against the centre predicted at (j + 1) dt, by a double loop."""
    tr = ctx.trajectories
    out = np.full((len(rows), tr.steps), np.inf)
    for a, k in enumerate(rows):
        for j in range(tr.steps):
            for p in near:
                person = ctx.people[p]
                cx, cy = centre(person, (j + 1) * tr.dt)
                d = math.hypot(tr.x[k, j] - cx, tr.y[k, j] - cy)
                d -= body(person) + 0.5 * (abs(tr.v[k]) + person.speed) * tr.dt
                out[a, j] = min(out[a, j], d)
    return out


def test_body_is_the_footprint_the_margins_the_person_and_its_uncertainty() -> None:
    ctx = people_context()
    # 0.25 + 0.125 + 0.0625 + 0.25 + 0.0625 = 0.75; 0.25 + 0.125 + 0.0625 + 0.3125 + 0 = 0.75
    assert _body(ctx, 0) == pytest.approx(0.75, abs=TIGHT)
    assert _body(ctx, 1) == pytest.approx(0.75, abs=TIGHT)
    # 0.25 + 0.125 + 0.0625 + 0.25 = 0.6875
    assert _body(ctx, 2) == pytest.approx(0.6875, abs=TIGHT)


def test_people_least_clearance_against_a_brute_force_loop() -> None:
    """The least over steps and over the people `near` of each candidate; float32 relative
    coordinates of a few metres: exact to about 1e-6 m (the docstring)."""
    ctx = people_context()
    for near in ([0, 1], [1], [0, 1, 2]):
        least = people_least_clearance(ctx, ctx.trajectories, np.array(near))
        expected = brute_samples(ctx, [0, 1, 2], near).min(axis=1)
        np.testing.assert_allclose(least, expected, rtol=0, atol=1e-6)
    # nobody near: inf
    none = people_least_clearance(ctx, ctx.trajectories, np.zeros(0, dtype=int))
    np.testing.assert_array_equal(none, np.full(3, np.inf))


def test_people_least_clearance_by_hand() -> None:
    """Candidate 2 stands at the start; person 2, from (0.5, -1) relative to it at (0.3, 0.4)
    m/s, is nearest at the last step, (0.8, -0.6), 1 m away: 1 - 0.75 - 0.5 * (0 + 0.5) * 0.25
    = 0.1875."""
    ctx = people_context()
    least = people_least_clearance(ctx, ctx.trajectories, np.array([1]))
    assert least[2] == pytest.approx(0.1875, abs=1e-6)


def test_people_clearance_samples_against_a_brute_force_loop() -> None:
    """Every sample of the rows given (a subset, with their own speeds), float64."""
    ctx = people_context()
    rows = [2, 0]
    for near in ([0, 1], [0]):
        samples = people_clearance_samples(
            ctx, ctx.trajectories.subset(np.array(rows)), np.array(near)
        )
        np.testing.assert_allclose(samples, brute_samples(ctx, rows, near), rtol=0, atol=1e-12)
    # nobody near: inf everywhere
    empty = people_clearance_samples(ctx, ctx.trajectories, np.zeros(0, dtype=int))
    np.testing.assert_array_equal(empty, np.full((3, 4), np.inf))


def continuations_through(
    points: list[list[tuple[float, float]]], grid: np.ndarray | None = None, cap: float = 100.0
) -> dict[str, object]:
    """`kernels.continuation_clearances`' arguments for rows whose two samples on the heading
    continuation, and on the goal continuation alike, are the given points (row: [p1, p2],
    p2 - p1 the step): end p1 - (p2 - p1), step |p2 - p1|, direction (p2 - p1) / step. No
    distance grid unless `grid` (then over [0, 1] x [0, 1], cells of 0.25 m, 4 x 4)."""
    a = np.array(points, dtype=float)  # (k, 2, 2)
    step = np.hypot(*(a[:, 1] - a[:, 0]).T)
    direction = (a[:, 1] - a[:, 0]) / step[:, None]
    end = a[:, 0] - (a[:, 1] - a[:, 0])
    return {
        "x_end": end[:, 0],
        "y_end": end[:, 1],
        "directions": np.concatenate([direction, direction], axis=1),
        "step_c": step,
        "rows": np.arange(len(a)),
        "samples": 2,
        "grid": np.zeros(0) if grid is None else grid.ravel(),
        "origin_x": 0.0,
        "origin_y": 0.0,
        "inverse_cell": 4.0,
        "columns": 4,
        "cap": cap,
        "base": BASE,
    }


def clearances_through(arguments: dict[str, object], **more: object) -> tuple[np.ndarray, ...]:
    """`kernels.continuation_clearances` on `continuations_through`'s arguments and `more`
    (people, walls, walls_box; none unless given)."""
    settings = {"people": np.zeros((0, 3)), "walls": np.zeros(0), "walls_box": np.zeros(5)}
    settings.update(more)
    return kernels.continuation_clearances(**arguments, **settings)


def test_continuations_against_the_people_held_at_the_horizon() -> None:
    """Samples against each person `near` at its centre predicted at T dt = 1 s, less the body
    (no sampling margin): person 1 at (1.5 - 0.5, 0.5) = (1, 0.5), person 2 at (0.8, -0.6)
    (relative to OFFSET); no distance grid, so cap - base elsewhere."""
    ctx = people_context()
    ox, oy = OFFSET
    rows = [
        [(1.0 + ox, 0.0 + oy), (1.0 + ox, 0.5 + oy)],
        [(0.8 + ox, 0.0 + oy), (2.0 + ox, 0.5 + oy)],
    ]
    arguments = continuations_through(rows)
    heading, goal, walls = clearances_through(arguments, people=people_ahead(ctx, np.array([0, 1])))
    # (1, 0): 0.5 to person 1, hypot(0.2, 0.6) to person 2; (1, 0.5): 0 to person 1;
    # (0.8, 0): hypot(0.2, 0.5) to 1, 0.6 to 2; (2, 0.5): 1 to 1, hypot(1.2, 1.1) to 2
    expected = (
        np.array(
            [
                [min(0.5, math.hypot(0.2, 0.6)), 0.0],
                [min(math.hypot(0.2, 0.5), 0.6), min(1.0, math.hypot(1.2, 1.1))],
            ]
        )
        - 0.75
    )
    np.testing.assert_allclose(heading, expected, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(goal, heading)  # the same points both ways
    np.testing.assert_array_equal(walls, [np.inf, np.inf])  # no walls given
    only_2 = clearances_through(arguments, people=people_ahead(ctx, np.array([1])))[0]
    assert only_2[0, 1] == pytest.approx(math.hypot(0.2, 1.1) - 0.75, abs=1e-9)
    nobody = clearances_through(arguments, people=people_ahead(ctx, np.zeros(0, dtype=int)))[0]
    np.testing.assert_array_equal(nobody, np.full((2, 2), 100.0 - BASE))
    # a person farther than the grid's cap changes nothing: the least of the two
    far = np.array([[500.0, 500.0, 0.75]])
    np.testing.assert_array_equal(clearances_through(arguments, people=far)[0], nobody)


def test_people_ahead_is_the_centre_at_the_horizons_end_and_the_body() -> None:
    ctx = people_context()
    out = people_ahead(ctx, np.array([1, 0]))
    centres = ctx.people_centres()
    np.testing.assert_array_equal(out[:, :2], [centres[1, -1], centres[0, -1]])
    np.testing.assert_array_equal(out[:, 2], [_body(ctx, 1), _body(ctx, 0)])
    assert people_ahead(ctx, np.zeros(0, dtype=int)).shape == (0, 3)


def test_continuations_read_the_distance_grid_in_its_cells() -> None:
    """Cell (int(x / 0.25), int(y / 0.25)) of the 4 x 4 grid, less base; row 1's samples in
    cells (0, 3) and (3, 0)."""
    grid = np.arange(16, dtype=float).reshape(4, 4) / 8.0  # cell (i, j) holds (4 i + j) / 8
    rows = [[(0.1, 0.1), (0.6, 0.35)], [(0.2, 0.8), (0.9, 0.1)]]
    heading, goal, _ = clearances_through(continuations_through(rows, grid))
    expected = np.array([[0.0, 9.0], [3.0, 12.0]]) / 8.0 - BASE  # (0,0), (2,1); (0,3), (3,0)
    np.testing.assert_allclose(heading, expected, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(goal, heading)


def test_continuations_walls_are_the_least_structure_clearance_along_the_goal_one() -> None:
    """The goal continuation's least wall clearance (cells of 0.5 m from (-1, -1), 3 x 2),
    less base; a sample outside the walls' box counts as free (inf)."""
    walls = np.array([[2.0, 1.5], [1.0, 3.0], [0.75, 2.5]])  # (nx, ny) = (3, 2)
    box = np.array([-1.0, -1.0, 0.5, 3.0, 2.0])
    inside = [[(-0.9, -0.9), (-0.2, -0.4)], [(0.1, -0.9), (0.2, -0.2)]]
    walled = {"walls": walls.ravel(), "walls_box": box}
    _, _, least = clearances_through(continuations_through(inside), **walled)
    # row 0: cells (0, 0) 2.0 and (1, 1) 3.0; row 1: (2, 0) 0.75 and (2, 1) 2.5
    np.testing.assert_allclose(least, [2.0 - BASE, 0.75 - BASE], rtol=0, atol=1e-12)
    outside = [[(-0.9, -0.9), (0.6, -0.9)], [(-1.2, 0.3), (0.6, 0.3)]]  # x = 0.6: cell 3 of 3
    _, _, least = clearances_through(continuations_through(outside), **walled)
    np.testing.assert_allclose(least, [2.0 - BASE, np.inf], rtol=0, atol=1e-12)


def test_structure_is_the_navigation_grids_clearance_and_box() -> None:
    walls, box = _structure(None)
    assert walls.shape == (0,) and box.shape == (5,)


def rollout_field(seed: int) -> tuple[ObstacleField, np.ndarray, np.ndarray, np.ndarray]:
    """Random points and rollout samples around them, a grid of 0.1 m over the samples."""
    rng = np.random.default_rng(seed)
    points = rng.uniform(-2.0, 2.0, size=(40, 2))
    x = rng.uniform(-2.5, 2.5, size=(60, 8))
    y = rng.uniform(-2.5, 2.5, size=(60, 8))
    threshold = rng.uniform(0.05, 0.4, size=60)
    field = ObstacleField.covering(points, x, y, cap=0.9, resolution=0.1)
    return field, x, y, threshold


def kernel_clearance(
    field: ObstacleField, x: np.ndarray, y: np.ndarray, threshold: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    out = np.empty(x.shape)
    colliding, least, exact = kernels.rollout_clearance(
        x, y, field.grid, field.origin[0], field.origin[1], 1.0 / field.resolution,
        field.shape[1], threshold, field.error, field.points, field.cap, out,
    )  # fmt: skip
    return out, colliding, least, exact


@pytest.mark.parametrize("seed", range(6))
def test_rollout_clearance_decides_collisions_exactly_against_brute_force(seed: int) -> None:
    """A row collides exactly when some sample's exact clearance (brute force over every
    point, capped) is below 0; an admissible row's clearances are the exact ones wherever the
    grid's are within its error of 0, the grid's elsewhere, and its least is their least."""
    field, x, y, threshold = rollout_field(seed)
    grid = field.distance_xy(x, y) - threshold[:, None]
    exact = nearest_distance_brute(field.points, np.stack([x.ravel(), y.ravel()], axis=1))
    exact = np.minimum(exact, field.cap).reshape(x.shape) - threshold[:, None]
    clearance, colliding, least, _ = kernel_clearance(field, x, y, threshold)
    np.testing.assert_array_equal(colliding, (exact < 0.0).any(axis=1))
    assert 0 < colliding.sum() < len(colliding)  # the case holds both kinds
    free = ~colliding
    expected = np.where(grid <= field.error, exact, grid)[free]
    np.testing.assert_array_equal(clearance[free], expected)
    np.testing.assert_array_equal(least[free], expected.min(axis=1))


@pytest.mark.parametrize("seed", range(6))
def test_rollout_clearance_agrees_with_the_tree_refinement(seed: int) -> None:
    """The compiled loop and the grid + tree path (`_colliding`, for big clouds) veto the same
    candidates and give the admissible ones the same clearances, bit for bit."""
    field, x, y, threshold = rollout_field(seed)
    clearance, colliding, least, _ = kernel_clearance(field, x, y, threshold)
    reference = field.distance_xy(x, y, in_box=True) - threshold[:, None]
    tree_colliding, tree_least = _colliding(reference, x, y, threshold, field)
    np.testing.assert_array_equal(colliding, tree_colliding)
    np.testing.assert_array_equal(clearance[~colliding], reference[~colliding])
    np.testing.assert_array_equal(least[~colliding], tree_least[~colliding])


def test_rollout_clearance_by_hand_tries_the_least_sample_first() -> None:
    """One point at the origin (grid h = 0.125, error 0.177 m), threshold 0.375: row 0 is
    surely free (grid least: the cap 0.875 - 0.375 = 0.5 > error: no exact distance, its
    grid values stay), row 1
    surely colliding (a sample at the point: -0.375 < -error), row 2 undecided with its least
    sample (0.25, 0) at exact -0.125: colliding after that one exact distance, its other band
    sample (0.5, 0) left alone; row 3 free with two band samples, (0.5, 0) and (0, 0.5), both
    exact: 0.5 - 0.375 = 0.125."""
    field = one_point_field()
    x = np.array([[1.0, 1.25], [0.0, 1.0], [0.5, 0.25], [0.5, 0.0]])
    y = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.5]])
    threshold = np.full(4, 0.375)
    clearance, colliding, least, exact = kernel_clearance(field, x, y, threshold)
    np.testing.assert_array_equal(colliding, [False, True, True, False])
    assert exact == 1 + 2  # row 2's least sample, row 3's two
    np.testing.assert_allclose(clearance[3], [0.125, 0.125], rtol=0, atol=TIGHT)
    assert least[3] == pytest.approx(0.125, abs=TIGHT)
    assert clearance[2, 1] == pytest.approx(-0.125, abs=TIGHT)  # the exact one
    np.testing.assert_array_equal(clearance[0], field.distance_xy(x[0], y[0]) - 0.375)
    assert least[0] == pytest.approx(0.875 - 0.375, abs=TIGHT)


def test_people_relief_is_the_depth_inside_the_margin_capped_at_it() -> None:
    """margin = safety 0.125 + people margin 0.0625 = 0.1875; gap = centre distance - person
    radius - robot radius, of the nearest of `near`."""
    people = (
        TrackedPerson(1, 0.625, 0.0, 0.0, 0.0, radius=0.25),  # gap 0.625 - 0.5 = 0.125
        TrackedPerson(2, 0.0, -0.75, 0.0, 0.0, radius=0.25),  # gap 0.25: outside the margin
        TrackedPerson(3, 0.0, 0.375, 0.0, 0.0, radius=0.25),  # gap -0.125: overlapping
        TrackedPerson(4, 0.6, 0.8, 0.0, 0.0, radius=0.25),  # gap 1 - 0.5 = 0.5
    )
    ctx = make_context(straight([0.0]), np.zeros((0, 2)), people=people)
    assert people_relief(ctx, np.array([0, 1])) == pytest.approx(0.1875 - 0.125, abs=TIGHT)
    assert people_relief(ctx, np.array([1])) == 0.0  # max(0.1875 - 0.25, 0)
    assert people_relief(ctx, np.array([1, 2])) == pytest.approx(0.1875, abs=TIGHT)  # capped
    assert people_relief(ctx, np.array([3])) == 0.0
    # the robot moved to (0.1, 0.8): person 4 at 0.5 m, gap 0: relief = the whole margin
    moved = make_context(straight([0.0]), np.zeros((0, 2)), people=people,
                         state=RobotState(0.1, 0.8, 0.0))  # fmt: skip
    assert people_relief(moved, np.array([3])) == pytest.approx(0.1875, abs=TIGHT)


def test_people_in_reach_keeps_those_within_influence_plus_margins() -> None:
    """Candidates -0.5 and 0.25 m/s: reach max |v| T dt = 0.5 m. A still person of radius
    0.25 at distance d: least gap d - 0.5 - 0.25 - 0.25 = d - 1; kept while it is <= influence
    0.5 + safety 0.125 + people margin 0.0625 + std + (max |v| 0.5 + speed) dt / 2."""
    people = (
        TrackedPerson(1, 1.75, 0.0, 0.0, 0.0),  # 0.75 <= 0.6875 + 0.0625: kept (the edge)
        TrackedPerson(2, 1.875, 0.0, 0.0, 0.0),  # 0.875 > 0.75: left out
        # std 0.0625: 0.8125 <= 0.75 + 0.0625: kept (the edge)
        TrackedPerson(3, 0.0, -1.8125, 0.0, 0.0, position_std=0.0625),
        # walking away at 0.5 m/s, nearest at dt: 1.6875 + 0.125 - 1 = 0.8125 <= 0.6875 +
        # (0.5 + 0.5) * 0.125 = 0.8125: kept (the edge)
        TrackedPerson(4, -1.6875, 0.0, -0.5, 0.0),
        TrackedPerson(5, 0.0, 1.75, 0.0, 0.5),  # 0.875 > 0.8125: left out
        # radius 0.5: least gap 2.0625 - 1.25 = 0.8125 > 0.75: left out (the speed is 0, not
        # the radius)
        TrackedPerson(6, 0.0, 2.0625, 0.0, 0.0, radius=0.5),
    )
    ctx = make_context(straight([-0.5, 0.25]), np.zeros((0, 2)), people=people)
    np.testing.assert_array_equal(people_in_reach(ctx), [0, 2, 3])


# -- the critic in a dyadic world ----------------------------------------------------------------
#
# A scene is drawn in the robot's own frame (a ahead, b to its left, from its start) and placed
# in the world at START, heading +x or turned to +y: the costs are the same either way, and
# between them every x and y term of the code is exercised.

START = (0.25, 0.5)


def world(a: float, b: float, turned: bool) -> tuple[float, float]:
    """The scene point (a, b) in the world."""
    if turned:
        return START[0] - b, START[1] + a
    return START[0] + a, START[1] + b


def scene(
    v: list[float],
    points: list[tuple[float, float]],
    goal: tuple[float, float],
    turned: bool,
    people: tuple[TrackedPerson, ...] = (),
    cfg: DWAConfig | None = None,
    backward: list[float] | None = None,
) -> PlanContext:
    """Candidates at speeds `v` straight ahead from START, then those of `backward` turned
    round (facing -a, driving that way); points, goal and people in the scene frame (people's
    velocities too)."""
    theta = math.pi / 2 if turned else 0.0
    trajectories = straight(v, theta=theta, start=START)
    if backward:  # facing and driving backward (-a)
        back = straight(backward, theta=theta + math.pi, start=START)
        trajectories = Trajectories(
            candidates=np.concatenate([trajectories.candidates, back.candidates]),
            x=np.concatenate([trajectories.x, back.x]),
            y=np.concatenate([trajectories.y, back.y]),
            theta=np.concatenate([trajectories.theta, back.theta]),
            dt=back.dt,
        )
    placed = []
    for p in people:
        x, y = world(p.x, p.y, turned)
        vx, vy = (-p.vy, p.vx) if turned else (p.vx, p.vy)
        placed.append(
            TrackedPerson(p.id, x, y, vx, vy, radius=p.radius, position_std=p.position_std)
        )
    return make_context(
        trajectories,
        [world(a, b, turned) for a, b in points] or np.zeros((0, 2)),
        goal=world(*goal, turned),
        people=tuple(placed),
        state=RobotState(*START, theta),
        cfg=cfg,
    )


TURNED = pytest.mark.parametrize("turned", [False, True], ids=["along x", "along y"])


@TURNED
def test_nothing_to_hit_costs_nothing(turned: bool) -> None:
    """No points and no people: zeros, without a veto even for a fast candidate."""
    ctx = scene([0.0, 0.5, 1.0], [], (10.0, 0.0), turned)
    np.testing.assert_array_equal(score(ctx), [0.0, 0.0, 0.0])


@TURNED
def test_the_continuation_stops_at_the_goal(turned: bool) -> None:
    """Candidate 0.5 m/s ends at a = 0.5 (step 0.125, threshold 0.375 + 0.0625 = 0.4375); the
    goal at a = 0.75 cuts the continuation from 1 - 0.5 = 0.5 to 0.25: samples at 0.625 and
    0.75. The point at a = 1.25: rollout ramp 1 - (0.75 - 0.4375) / 0.5 = 0.375; continuations
    (both toward +a) 1 - (0.5 - 0.375) / 0.5 = 0.75. Without the cut they would reach 1.0 and
    hit (0.25 < 0.375): 2 - (0.5 + 0.25) / 1 = 1.25."""
    ctx = scene([0.5], [(1.25, 0.0)], (0.75, 0.0), turned)
    np.testing.assert_allclose(score(ctx), [0.75], rtol=0, atol=TIGHT)


@pytest.mark.parametrize(
    ("point", "expected"),
    [
        # 4 samples of 0.125 from a = 0.5: 0.625 ... 1.0; the point at 1.25 is hit only by
        # the last (0.25 < 0.375; at 0.875 exactly 0.375, no hit): 2 - (0.5 + 3 * 0.125) / 1
        (1.25, 2.0 - 0.875),
        # the point at 1.5: free, nearest sample 1.0: 1 - (0.5 - 0.375) / 0.5 = 0.75 (the
        # rollout: 1.0 away, the field's cap 0.875 - 0.4375 -> 1 - 0.875 = 0.125)
        (1.5, 0.75),
    ],
)
@TURNED
def test_the_continuation_samples_end_at_the_look_ahead(
    point: float, expected: float, turned: bool
) -> None:
    """lookahead_samples 4 on the 0.5 m continuation of a 0.5 m/s candidate."""
    ctx = scene([0.5], [(point, 0.0)], (10.0, 0.0), turned, cfg=config(lookahead_samples=4))
    np.testing.assert_allclose(score(ctx), [expected], rtol=0, atol=TIGHT)


@TURNED
def test_a_blocked_heading_leaves_the_price_to_the_way_to_the_goal(turned: bool) -> None:
    """Candidate 0.5 m/s ends at (0.5, 0); the goal straight to its left at (0.5, 10). Heading
    continuation (0.75, 0), (1.0, 0) runs into the point (1.25, 0) at its second sample:
    2 - (0.5 + 0.25) / 1 = 1.25. Goal continuation (0.5, 0.25), (0.5, 0.5): the point (0.5, 1)
    0.5 away, 1 - (0.5 - 0.375) / 0.5 = 0.75. Rollout: 1 - (0.75 - 0.4375) / 0.5 = 0.375.
    C = max(0.375, min(1.25, 0.75)) = 0.75."""
    ctx = scene([0.5], [(1.25, 0.0), (0.5, 1.0)], (0.5, 10.0), turned)
    np.testing.assert_allclose(score(ctx), [0.75], rtol=0, atol=TIGHT)


@TURNED
def test_the_way_to_the_goal_runs_along_the_bearing(turned: bool) -> None:
    """The goal at 45 degrees from the end (0.5, 0) of the 0.5 m/s candidate; look-ahead 1.5:
    continuations of 1 m, samples 0.5 and 1.0 along it: (0.854, 0.354), (1.207, 0.707). Heading
    continuation (1.0, 0) hits the point (1.25, 0) at once: 2 - 0.5 / 1.5. Goal continuation:
    nearest (1.25, 0) from (0.854, 0.354), hypot(0.396, 0.354) = 0.531: 1 - (0.531 - 0.375) /
    0.5 = 0.688, above the rollout's 0.375; the point (1.914, 0.707), 0.707 from the second
    sample, does not count. Off the cell corners here: a grid of h = 1/32 m, within h sqrt(2) =
    0.044 m of the true distances, so within 0.088 of the cost."""
    r = 0.5 * math.sqrt(0.5)
    cfg = config(lookahead=1.5).model_copy(update={"grid_resolution": 1.0 / 32.0})
    points = [(1.25, 0.0), (0.5 + 4.0 * r, 2.0 * r)]
    ctx = scene([0.5], points, (10.5, 10.0), turned, cfg=cfg)
    d = math.hypot(1.25 - (0.5 + r), r)
    expected = 1.0 - (d - BASE) / INFLUENCE
    np.testing.assert_allclose(score(ctx), [expected], rtol=0, atol=2.0 * math.sqrt(2) / 32.0)


@pytest.mark.parametrize(("behind", "queries"), [(0.625, 1), (0.75, 0)])
def test_the_tree_answers_the_distance_here_only_near_the_margin(
    behind: float, queries: int
) -> None:
    """A standing candidate (its samples at the start, so the field's box holds the robot)
    and a 1 m/s one (step 0.25) driving away from a point `behind` the robot. Their thresholds
    max(0.25, min(0.375, behind)) = 0.375 and max(0.375, min(0.5, behind)) = 0.5 leave every
    sample clear of the grid's band (clearances behind - 0.375 >= 0.25 and >= 0.875 - 0.5,
    both above the error 0.177). Only the robot's own distance can go to the tree: when its
    grid value is below 0.375 + 0.25 / 2 + 0.177 = 0.677 m (0.625: one query; 0.75: none)."""
    ctx = scene([0.0, 1.0], [(-behind, 0.0)], (10.0, 0.0), False)
    score(ctx)
    field = ctx.obstacle_field(np.zeros(1), np.zeros(1))  # the plan's field (built once)
    assert field.exact_queries == queries


# -- people in the critic: their clearance, their veto, the relief ------------------------------
#
# People only (no points): the distance field is empty and every obstacle distance is its cap,
# 0.875 m, so the 0.5 m/s candidate's rollout clearance is 0.875 - 0.4375 and its ramp 0.125,
# the continuations' 0.875 - 0.375 = 0.5 and their ramp 0. A person of radius 0.25 has the body
# 0.25 + 0.125 + 0.0625 + 0.25 = 0.6875 m; float32 people distances: within 1e-6 m.

STILL = 0.0


@pytest.mark.parametrize(
    ("person", "expected"),
    [
        # beside the rollout: nearest sample (0.25, 0), 1 m away, less the body and the
        # sampling margin (0.5 + 0) * 0.25 / 2: 1 - 0.75 = 0.25 -> ramp 0.5; the continuation
        # samples (0.75, 0), (1, 0) are 1.118 m away: 1.118 - 0.6875 -> ramp 0.139 < 0.5
        ((0.25, 1.0), 0.5),
        # ahead, beside the continuation: (1, 0) is sqrt(0.5) from it -> ramp
        # 1 - (0.7071 - 0.6875) / 0.5 = 0.961; the rollout's (0.5, 0) sqrt(1.25) away:
        # 1.118 - 0.75 -> ramp 0.264
        ((1.5, 0.5), 1.0 - (math.sqrt(0.5) - 0.6875) / INFLUENCE),
    ],
)
@TURNED
def test_a_person_is_priced_along_the_rollout_and_the_continuations(
    person: tuple[float, float], expected: float, turned: bool
) -> None:
    """The 0.5 m/s candidate and one still person; goal far ahead."""
    people = (TrackedPerson(1, *person, STILL, STILL),)
    ctx = scene([0.5], [], (10.0, 0.0), turned, people=people)
    np.testing.assert_allclose(score(ctx), [expected], rtol=0, atol=1e-6)


@TURNED
def test_people_do_not_lift_the_obstacle_veto(turned: bool) -> None:
    """The 0.5 m/s candidate's last sample (0.5, 0) is 0.25 from the point (0.75, 0), under its
    threshold 0.4375: inadmissible, whatever the harmless person at (0, -1) does (clearance
    hypot(0.125, 1) - 0.75 = 0.258 > 0). The standing candidate: threshold 0.375, clearance
    0.375 from the point and 1 - 0.6875 = 0.3125 from the person -> ramp 0.375; its
    continuation (0.5, 0), (1, 0) hits the point at once: 2 - 0 / 1 = 2."""
    people = (TrackedPerson(1, 0.0, -1.0, STILL, STILL),)
    ctx = scene([0.5, 0.0], [(0.75, 0.0)], (10.0, 0.0), turned, people=people)
    cost = score(ctx)
    assert cost[0] == math.inf
    assert cost[1] == pytest.approx(2.0, abs=TIGHT)


@TURNED
def test_inside_a_persons_margin_a_candidate_may_not_go_deeper_than_now(turned: bool) -> None:
    """A person at (0, 0.625) walking away at 0.5 m/s: gap now 0.625 - 0.5 = 0.125, inside
    the margin 0.1875 by 0.0625. Standing: nearest at dt, 0.75 away, 0.75 - 0.6875 - (0 + 0.5)
    * 0.125 = 0; the floor is min(-0.0625, 0) = -0.0625. The 0.5 m/s candidate's nearest is
    its first sample, hypot(0.125, 0.75) = 0.760 from the person: 0.760 - 0.6875 - (0.5 + 0.5)
    * 0.125 = -0.052, above the floor: admissible (both ramps at 1: clearance <= 0)."""
    people = (TrackedPerson(1, 0.0, 0.625, 0.0, 0.5),)
    ctx = scene([0.0, 0.5], [], (10.0, 0.0), turned, people=people)
    np.testing.assert_allclose(score(ctx), [1.0, 1.0], rtol=0, atol=TIGHT)


# -- the braking check -------------------------------------------------------------------------
#
# max_accel 0.25 m/s^2: a 0.5 m/s candidate needs 0.5 * 0.25 + 0.5^2 / (2 * 0.25) = 0.625 m to
# stop, more than its rollout's 4 * 0.125 = 0.5 m, so the check looks along the continuation.


def weak_brakes(**obstacle: object) -> DWAConfig:
    cfg = config(**obstacle)
    return cfg.model_copy(
        update={"limits": RobotLimits(radius=RADIUS, max_speed=1.0, max_accel=0.25)}
    )


@TURNED
def test_a_stop_that_just_fits_before_the_first_hit_is_admissible(turned: bool) -> None:
    """Look-ahead 0.75: continuation 0.25 m, samples 0.625 and 0.75. The point (1, 0) is 0.375
    from the first (clearance 0, no hit) and 0.25 from the second (hit): free = 0.5 + 0.125 =
    0.625, the stop exactly: admissible. Rollout: 0.5 - 0.4375 -> ramp 0.875; continuation
    price 2 - 0.625 / 0.75."""
    ctx = scene([0.5], [(1.0, 0.0)], (10.0, 0.0), turned, cfg=weak_brakes(lookahead=0.75))
    np.testing.assert_allclose(score(ctx), [2.0 - 0.625 / 0.75], rtol=0, atol=TIGHT)


@TURNED
def test_braking_counts_the_people_along_the_rollout(turned: bool) -> None:
    """A person at (1.25, 0) walks at 1 m/s straight at the robot. Standing (the hardest
    braking): nearest 0.25 m at the end, 0.25 - 0.6875 - (0 + 1) * 0.125 = -0.5625, the
    people veto's floor. Turned round at 0.5 m/s (X): 1.25 - 0.125 k from it at step k, at
    least 0.75 - 0.6875 - 1.5 * 0.125 = -0.125 > floor: the people veto admits it; but its
    stop, 0.625 m, is longer than the rollout, and its samples are (1.25 - 0.125 k) - 0.875
    from the person: 0 at k = 3, -0.125 at k = 4: free 3 * 0.125 = 0.375 < 0.625: vetoed.
    At 0.375 m/s (Y) the stop, 0.09375 + 0.140625 / 0.5 = 0.375 m, is the rollout's length:
    left to the rollout's veto, admissible.
    Costs: standing, ramp 1 and a continuation that hits the person (held at (0.25, 0)) at
    once, 2; Y ramp 1 (clearance < 0)."""
    people = (TrackedPerson(1, 1.25, 0.0, -1.0, 0.0),)
    cfg = weak_brakes()
    ctx = scene([0.0], [], (10.0, 0.0), turned, people=people, cfg=cfg, backward=[0.5, 0.375])
    np.testing.assert_allclose(score(ctx), [2.0, math.inf, 1.0], rtol=0, atol=TIGHT)
    # without the braking check X is admissible: ramp 1
    cfg = weak_brakes(braking_check=False)
    ctx = scene([0.0], [], (10.0, 0.0), turned, people=people, cfg=cfg, backward=[0.5, 0.375])
    np.testing.assert_allclose(score(ctx), [2.0, 1.0, 1.0], rtol=0, atol=TIGHT)


# -- the free-space path (follow_path) ----------------------------------------------------------
#
# A navigation grid of 0.125 m cells; its structure clearance is a cell coarse (the value of the
# query's cell, within one cell of the true distance). Walls are rows of points 0.125 apart.


def path_config(follow_path: bool = True) -> DWAConfig:
    """Look-ahead 2 m, the navigation grid's cell 0.125 m."""
    cfg = config(lookahead=2.0, follow_path=follow_path)
    return cfg.model_copy(update={"path_cell": 0.125})


@TURNED
def test_a_wall_beside_the_way_to_the_goal_is_priced_for_the_candidate_that_goes_there(
    turned: bool,
) -> None:
    """The goal at (0.5, 10), straight left of the end (0.5, 0) of the 0.5 m/s candidate A;
    a wall along b from (-0.125, 1.5) to (-0.125, 4). A's continuations: 1.5 m, samples 0.75
    apart; toward the goal (0.5, 0.75), (0.5, 1.5): the last 0.625 from the wall, a cell
    coarse: 0.5 to 0.625 -> passage ramp 1 - (0.625 - 0.375) / 0.5 = 0.5 to 0.75; along the
    heading (1.25, 0), (2, 0) far from everything: ramp 0, the cheaper. A's rollout: the
    field's cap 0.875 - 0.4375 -> 0.125. C_A = max(0.125, max(min(0, ...), passage)).
    B (1 m/s) ends at (1, 0): its way to the goal runs near (0.95, 1), 1.19 m from the wall:
    no passage; its rollout ramp 1 - (0.875 - 0.5) / 0.5 = 0.25. Without follow_path: no
    passage, A = 0.125."""
    wall = [(-0.125, 1.5 + 0.125 * k) for k in range(21)]
    ctx = scene([0.5, 1.0], wall, (0.5, 10.0), turned, cfg=path_config())
    cost = score(ctx)
    assert 0.5 - TIGHT <= cost[0] <= 0.75 + TIGHT
    assert cost[1] == pytest.approx(0.25, abs=TIGHT)
    ctx = scene([0.5, 1.0], wall, (0.5, 10.0), turned, cfg=path_config(follow_path=False))
    np.testing.assert_allclose(score(ctx), [0.125, 0.25], rtol=0, atol=TIGHT)


@TURNED
def test_the_way_to_the_goal_bends_around_a_wall(turned: bool) -> None:
    """The goal at (4, 0) behind a wall across the way at a = 1.5 (b from -0.5 to 4; a lone
    point at (1.5, -2.5), which the grid leaves out as too small, keeps the grid's box wide
    enough to pass below). Straight (follow_path False) both continuations of the 0.5 m/s
    candidate run into the wall at their first sample (1.25, 0), 0.25 < 0.375 away:
    2 - 0.5 / 2 = 1.75. Along the path the way to the goal bends below the wall's end: a
    ramp, at most 1."""
    wall = [(1.5, -0.5 + 0.125 * k) for k in range(37)] + [(1.5, -2.5)]
    ctx = scene([0.5], wall, (4.0, 0.0), turned, cfg=path_config(follow_path=False))
    np.testing.assert_allclose(score(ctx), [1.75], rtol=0, atol=TIGHT)
    ctx = scene([0.5], wall, (4.0, 0.0), turned, cfg=path_config())
    assert score(ctx)[0] <= 1.0 + TIGHT


def test_colliding_asks_a_row_no_more_once_its_likeliest_sample_collides() -> None:
    """Round 1 asks each open row's sample of least grid clearance first: here (0.25, 0) of
    grid clearance -0.0625, exact |(0.25, 0)| - 0.375 = -0.125 < 0, so the row collides and its
    other band sample (0.5, 0), grid 0.0625, is never asked (one query); the row's least
    clearance is the exact -0.125. A row whose likeliest sample is free is asked on (test
    above, row 3)."""
    field = one_point_field()
    clearance = np.array([[0.75, 0.0625, -0.0625]])
    x, y = np.array([[1.0, 0.5, 0.25]]), np.zeros((1, 3))
    colliding, least = _colliding(clearance, x, y, np.array([0.375]), field)
    np.testing.assert_array_equal(colliding, [True])
    np.testing.assert_allclose(least, [-0.125], rtol=0, atol=TIGHT)
    assert clearance[0, 1] == 0.0625  # left at its grid value: the row is vetoed anyway
    assert field.exact_queries == 1


def test_colliding_asks_each_open_row_its_likeliest_sample_once_in_round_one() -> None:
    """Round 1 asks one sample per open row, the first of its least grid clearance: rows 0
    and 1 their -0.0625 at (0.25, 0), row 2 the first of its two tied -0.0625, at (-0.25, 0).
    Each is exact |(+-0.25, 0)| - 0.375 = -0.125 < 0, so every row collides in round 1 and
    round 2 asks nothing: 3 queries. The other band samples keep their grid values."""
    field = one_point_field()
    clearance = np.array(
        [[0.75, 0.0625, -0.0625], [0.75, 0.0625, -0.0625], [0.75, -0.0625, -0.0625]]
    )
    x = np.array([[1.0, 0.5, 0.25], [1.0, 0.5, 0.25], [1.0, -0.25, 0.25]])
    colliding, least = _colliding(clearance, x, np.zeros((3, 3)), np.full(3, 0.375), field)
    np.testing.assert_array_equal(colliding, [True, True, True])
    np.testing.assert_allclose(least, [-0.125, -0.125, -0.125], rtol=0, atol=TIGHT)
    # never asked: rows 0 and 1's 0.0625, row 2's second tie
    assert (clearance[0, 1], clearance[1, 1], clearance[2, 2]) == (0.0625, 0.0625, -0.0625)
    assert field.exact_queries == 3


@pytest.mark.parametrize(("obstacle_x", "expected"), [(1.5, 0.75), (1.25, 1.5)])
def test_one_sample_continuations(obstacle_x: float, expected: float) -> None:
    """lookahead_samples=1 (the least allowed): at 0.5 m/s the rollout ends at x = 0.5
    (step 0.125 m), the continuation is 1 - 0.5 = 0.5 m, its one sample at x = 1.0 (heading
    and goal lines alike, the goal at (10, 0)). Obstacle at 1.5: the sample's clearance is
    0.5 - 0.375 = 0.125, ramp 1 - 0.125 / 0.5 = 0.75; the rollout's least, at x = 0.5, is
    1.0 - (0.375 + 0.0625) = 0.5625 > 0.5: ramp 0. Obstacle at 1.25: the sample is hit
    (0.25 < 0.375), free = 0.5 + 0.5 * 0 = 0.5, cost 2 - 0.5 / 1 = 1.5 (the rollout's ramp
    1 - 0.3125 / 0.5 = 0.375 is less). Stop 0.125 + 0.25 / 2 = 0.25 < 0.5: no braking check.
    All points lie on one grid row at multiples of h, where the grid distance is exact."""
    ctx = make_context(straight([0.5]), [[obstacle_x, 0.0]], cfg=config(lookahead_samples=1))
    np.testing.assert_allclose(score(ctx), [expected], rtol=0, atol=TIGHT)


CAP = RADIUS + INFLUENCE + SAFETY  # 0.875 m, the field's cap (clouds.distance_cap)
# far from everything only the rollout's sampling margin prices: its clearance is at most
# CAP - (BASE + step / 2) = 0.875 - 0.4375 = 0.4375 at 0.5 m/s, ramp 1 - 0.4375 / 0.5
FAR_ROLLOUT = 0.125


@pytest.mark.parametrize(
    ("goal", "expected"),
    [
        # both continuations along +x: the sample at 4 prices, 0.75 > FAR_ROLLOUT
        ((10.0, 0.0), 0.75),
        # the goal continuation runs to -x, all capped: clearance 0.875 - 0.375 = 0.5, ramp
        # 0; the cheaper continuation counts, so only the rollout's FAR_ROLLOUT is left
        ((-10.0, 0.0), FAR_ROLLOUT),
    ],
)
def test_a_long_continuation_sees_an_obstacle_at_its_last_sample(
    goal: tuple[float, float], expected: float
) -> None:
    """The field's box reaches every continuation's last sample, however far past the cap
    from the one before: look-ahead 4 m, 2 samples, at 0.5 m/s from (0.5, 0) along +x,
    step_c = 3.5 / 2 = 1.75: samples at 2.25 and 4.0. The obstacle (4, 0.5) is 0.5 from
    the last one: clearance 0.5 - 0.375 = 0.125, ramp 1 - 0.125 / 0.5 = 0.75; the one at
    2.25 is |(1.75, 0.5)| > cap away. Stop 0.25 < 0.5: no braking check. The distances are
    the cap or on one grid column at a multiple of h: exact."""
    cfg = config(lookahead=4.0, lookahead_samples=2)
    ctx = make_context(straight([0.5]), [[4.0, 0.5]], goal=goal, cfg=cfg)
    np.testing.assert_allclose(score(ctx), [expected], rtol=0, atol=TIGHT)


@pytest.mark.parametrize(
    ("theta", "goal", "obstacle"),
    [
        (math.pi, (10.0, 0.0), (2.5, 0.5)),  # heading -x, the goal along +x
        (-math.pi / 2, (0.0, 10.0), (0.5, 2.5)),  # heading -y, the goal along +y
        (math.pi / 2, (0.0, -10.0), (0.5, -2.5)),  # heading +y, the goal along -y
    ],
)
def test_a_heading_continuation_away_from_the_obstacle_is_free(
    theta: float, goal: tuple[float, float], obstacle: tuple[float, float]
) -> None:
    """The field's box covers the heading continuation's own extent, not the goal one's:
    at 0.5 m/s the rollout ends 0.5 m out, look-ahead 4 m, 3 samples, step_c 3.5 / 3 each.
    The heading continuation runs away from the obstacle (farther than the cap all along:
    clearance 0.875 - 0.375 = 0.5, ramp 0); the goal continuation passes within about
    0.71 m of it (priced, ~0.34), but the cheaper one counts: min = 0. Left: the rollout's
    FAR_ROLLOUT (the obstacle is >= 2.5 m from it, capped). Stop 0.25 < 0.5: no braking."""
    cfg = config(lookahead=4.0, lookahead_samples=3)
    ctx = make_context(straight([0.5], theta=theta), [list(obstacle)], goal=goal, cfg=cfg)
    np.testing.assert_allclose(score(ctx), [FAR_ROLLOUT], rtol=0, atol=TIGHT)


def test_sample_box_bounds_every_rollout_and_continuation_sample() -> None:
    """Against every sample placed by hand: the rollouts and, from each end, `samples` steps
    of step_c along both directions (the box is exactly their extremes)."""
    rng = np.random.default_rng(3)
    x = rng.uniform(-1.0, 1.0, size=(7, 5))
    y = rng.uniform(-1.0, 1.0, size=(7, 5))
    angles = rng.uniform(-math.pi, math.pi, size=(7, 2))
    directions = np.stack(
        [np.cos(angles[:, 0]), np.sin(angles[:, 0]), np.cos(angles[:, 1]), np.sin(angles[:, 1])],
        axis=1,
    )
    step_c = rng.uniform(0.0, 0.5, size=7)
    xs, ys = [x.ravel()], [y.ravel()]
    for c in range(2):
        for s in range(1, 4):
            xs.append(x[:, -1] + step_c * s * directions[:, 2 * c])
            ys.append(y[:, -1] + step_c * s * directions[:, 2 * c + 1])
    every_x, every_y = np.concatenate(xs), np.concatenate(ys)
    box = kernels.sample_box(x, y, directions, step_c, 3)
    np.testing.assert_allclose(
        box, [every_x.min(), every_x.max(), every_y.min(), every_y.max()], rtol=0, atol=1e-15
    )
    # one continuation sample: the ends alone
    assert kernels.sample_box(x, y, directions, np.zeros(7), 1)[1] == x.max()


def test_rollout_clearance_at_the_bands_edges_and_at_exactly_zero() -> None:
    """One point at the origin (h = 0.125, error e = 0.177 m). Row 0: a grid clearance of
    exactly +e (grid 0.25, threshold 0.25 - e, exact by Sterbenz): the band's edge, refined
    (one exact distance, the same value); row 1: exactly -e (grid 0 in the point's own cell,
    threshold e): still undecided, refined, and colliding (0.141 - e); row 2: a sample at
    exact clearance 0 after a free first one: not a collision; row 3: its least sample
    colliding exactly: one exact distance, the other band sample left alone."""
    field = one_point_field()
    e = field.error
    x = np.array([[0.25, 1.0], [0.1, 1.0], [0.5, 0.375], [0.25, 0.5]])
    y = np.array([[0.0, 0.0], [0.1, 0.0], [0.0, 0.0], [0.0, 0.0]])
    grid = field.distance_xy(x[:2, 0], y[:2, 0])
    assert grid[0] == 0.25 and grid[1] == 0.0
    threshold = np.array([0.25 - e, e, 0.375, 0.375])
    assert grid[0] - threshold[0] == e and grid[1] - threshold[1] == -e
    clearance, colliding, least, exact = kernel_clearance(field, x, y, threshold)
    np.testing.assert_array_equal(colliding, [False, True, False, True])
    assert clearance[0, 0] == 0.25 - threshold[0] and least[0] == clearance[0, 0]
    assert clearance[1, 0] == pytest.approx(math.hypot(0.1, 0.1) - e, abs=TIGHT)
    assert clearance[2, 1] == 0.0 and least[2] == 0.0
    assert exact == 1 + 1 + 2 + 1


def test_rollout_clearance_of_one_step() -> None:
    """T = 1: the only sample is the least one."""
    field = one_point_field()
    _, colliding, least, exact = kernel_clearance(
        field, np.array([[0.25], [0.5]]), np.zeros((2, 1)), np.full(2, 0.375)
    )
    np.testing.assert_array_equal(colliding, [True, False])
    assert exact == 2 and least[1] == pytest.approx(0.125, abs=TIGHT)


def test_rollout_clearance_tries_the_first_of_tied_samples_first() -> None:
    """Two samples in the same cell, so the same grid clearance (0.25 - 0.3): (0.25, 0) exact
    -0.05, (0.3, 0.05) exact +0.004. The first of the tie is tried first, collides, and the
    row stops after that one exact distance (the other first would take two)."""
    field = one_point_field()
    x = np.array([[0.25, 0.3]])
    y = np.array([[0.0, 0.05]])
    grid = field.distance_xy(x[0], y[0])
    assert grid[0] == grid[1] == 0.25  # tied
    _, colliding, _, exact = kernel_clearance(field, x, y, np.array([0.3]))
    assert colliding[0] and exact == 1


def test_rollout_clearance_refines_every_band_sample_of_a_free_row() -> None:
    """Threshold 0.25 - e. Row 0: its least sample (0.125, 0) (grid and exact e - 0.125),
    then (0.25, 0) at exactly +e, the band's edge: refined too (two exact distances).
    Row 1, threshold 0.375: its least sample (0.37, 0.12) (grid 0.25 - 0.375, exact +0.014)
    is free, then (0.375, 0) at exact clearance exactly 0: refined, still free."""
    field = one_point_field()
    e = field.error
    x = np.array([[0.125, 0.25]])
    y = np.zeros((1, 2))
    _, colliding, _, exact = kernel_clearance(field, x, y, np.array([0.25 - e]))
    assert not colliding[0] and exact == 2
    x = np.array([[0.37, 0.375]])
    y = np.array([[0.12, 0.0]])
    clearance, colliding, least, exact = kernel_clearance(field, x, y, np.array([0.375]))
    assert not colliding[0] and exact == 2
    assert clearance[0, 1] == 0.0 and least[0] == 0.0


def test_continuations_heading_and_goal_are_told_apart() -> None:
    """Different directions for the two continuations: the heading one along +x, the goal one
    along +y, from (0.125, 0.125), steps of 0.25 m in a 4 x 4 grid of 0.25 m cells holding
    (4 i + j) / 8; walls (a 4 x 4 grid of 0.25 m from the origin holding i + 10 j) only along
    the goal continuation."""
    grid = np.arange(16, dtype=float).reshape(4, 4) / 8.0
    arguments = continuations_through([[(0.375, 0.125), (0.625, 0.125)]], grid)
    arguments["directions"] = np.array([[1.0, 0.0, 0.0, 1.0]])
    walls = np.array([[i + 10.0 * j for j in range(4)] for i in range(4)])
    box = np.array([0.0, 0.0, 0.25, 4.0, 4.0])
    heading, goal, least = clearances_through(arguments, walls=walls.ravel(), walls_box=box)
    # heading samples (0.375, 0.125), (0.625, 0.125): cells (1, 0), (2, 0) -> 4 / 8, 8 / 8
    np.testing.assert_allclose(heading[0], np.array([4.0, 8.0]) / 8.0 - BASE, atol=1e-12)
    # goal samples (0.125, 0.375), (0.125, 0.625): cells (0, 1), (0, 2) -> 1 / 8, 2 / 8
    np.testing.assert_allclose(goal[0], np.array([1.0, 2.0]) / 8.0 - BASE, atol=1e-12)
    # walls along the goal one only: cells (0, 1) 10 and (0, 2) 20 -> 10; along the heading
    # one they would be (1, 0) 1 and (2, 0) 2
    assert least[0] == pytest.approx(10.0 - BASE, abs=1e-12)


def test_continuations_walls_box_edges_and_one_cell_grids() -> None:
    """A sample at exactly the walls' box's low edge is in its first cell, one at exactly its
    high edge is outside; a one-cell distance grid and a one-cell walls grid are read."""
    walls = np.array([[2.0, 1.5], [1.0, 3.0], [0.75, 2.5]])  # (nx, ny) = (3, 2), cells of 0.5
    box = np.array([-1.0, -1.0, 0.5, 3.0, 2.0])
    edges = [[(-1.0, -1.0), (0.5, -1.0)], [(0.25, -1.0), (0.5, 0.0)]]  # (0.5, y): fx = 3
    walled = {"walls": walls.ravel(), "walls_box": box}
    _, _, least = clearances_through(continuations_through(edges), **walled)
    # row 0: (-1, -1) in cell (0, 0) = 2.0, (0.5, -1) outside; row 1: (0.25, -1) cell (2, 0)
    # = 0.75, (0.5, 0) outside (fx = 3 = nx)
    np.testing.assert_allclose(least, [2.0 - BASE, 0.75 - BASE], rtol=0, atol=1e-12)
    low_y = [[(-0.9, -1.0), (-0.9, -0.5)]]  # fy = 0 exactly, then fy = 1
    _, _, least = clearances_through(continuations_through(low_y), **walled)
    assert least[0] == pytest.approx(1.5 - BASE, abs=1e-12)  # cells (0, 0) 2.0, (0, 1) 1.5
    high_y = [[(-0.9, -0.5), (-0.9, 0.0)]]  # fy = 1, then fy = 2 = ny: outside
    _, _, least = clearances_through(continuations_through(high_y), **walled)
    assert least[0] == pytest.approx(1.5 - BASE, abs=1e-12)
    # one cell each
    one = continuations_through([[(0.1, 0.1), (0.2, 0.1)]], np.array([[0.625]]))
    one["columns"] = 1
    heading, _, least = clearances_through(
        one, walls=np.array([0.875]), walls_box=np.array([0.0, 0.0, 1.0, 1.0, 1.0])
    )
    np.testing.assert_allclose(heading[0], [0.625 - BASE] * 2, atol=1e-12)
    assert least[0] == pytest.approx(0.875 - BASE, abs=1e-12)


def test_sample_box_with_one_continuation_sample_reaches_it() -> None:
    """samples = 1: the box holds the one continuation sample a step beyond each end."""
    x, y = np.zeros((1, 2)), np.zeros((1, 2))
    directions = np.array([[1.0, 0.0, 0.0, -1.0]])
    box = kernels.sample_box(x, y, directions, np.array([0.5]), 1)
    np.testing.assert_array_equal(box, [0.0, 0.5, -0.5, 0.0])


def test_colliding_round_two_exact_zero_is_not_a_collision() -> None:
    """Round 1 refines the row's least band sample (0.5, 0): 0.5 - 0.375 = 0.125, free; round
    2 the other, (0.375, 0): exactly 0, touching, not colliding."""
    field = one_point_field()
    clearance = np.array([[0.0625, 0.125]])
    x, y = np.array([[0.5, 0.375]]), np.zeros((1, 2))
    colliding, least = _colliding(clearance, x, y, np.array([0.375]), field)
    assert not colliding[0]
    assert clearance[0, 1] == 0.0 and least[0] == 0.0
    assert field.exact_queries == 2


def test_people_least_clearance_is_the_float32_formula_bit_for_bit() -> None:
    """Against the numpy formula (the squares in float32 relative to the robot, one float64
    square root per candidate): equal, not only close."""
    ctx = people_context()
    near = np.array([0, 1, 2])
    x, y = ctx.relative_rollout()
    centres = ctx.people_centres()
    speed = np.abs(ctx.trajectories.v)
    expected = np.full(len(ctx.trajectories), np.inf)
    for p in near:
        cx = (centres[p, :, 0] - ctx.state.x).astype(np.float32)
        cy = (centres[p, :, 1] - ctx.state.y).astype(np.float32)
        squared = (x - cx) * (x - cx) + (y - cy) * (y - cy)
        distance = np.sqrt(squared.min(axis=1), dtype=np.float64)
        person_speed = float(np.hypot(*ctx.people_tracks()[p, 2:4]))
        distance -= _body(ctx, p) + 0.5 * (speed + person_speed) * ctx.config.dt
        expected = np.minimum(expected, distance)
    np.testing.assert_array_equal(people_least_clearance(ctx, ctx.trajectories, near), expected)


def test_people_ahead_has_one_row_of_three_per_person() -> None:
    ctx = people_context()
    assert people_ahead(ctx, np.array([0, 2])).shape == (2, 3)


def test_rollout_clearance_counts_its_exact_distances_on_the_field() -> None:
    """The compiled path adds its exact distances to `field.exact_queries` (benchmarks read
    it): the hand case's three, on top of what the field had counted."""
    field = one_point_field()
    field.exact_queries = 5
    x = np.array([[1.0, 1.25], [0.0, 1.0], [0.5, 0.25], [0.5, 0.0]])
    y = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.5]])
    candidates = np.zeros((4, 2))
    trajectories = Trajectories(candidates=candidates, x=x, y=y, theta=np.zeros((4, 2)), dt=0.25)
    _, colliding, _ = rollout_clearance(trajectories, np.full(4, 0.375), field)
    np.testing.assert_array_equal(colliding, [False, True, True, False])
    assert field.exact_queries == 5 + 3


def test_people_least_clearance_in_float32_off_the_dyadic_grid() -> None:
    """The same bit-for-bit check where float32 and float64 differ (positions, speeds and the
    robot's place off every dyadic grid): the people's centres are cast to float32 too."""
    people = (
        TrackedPerson(1, 1.37, 0.29, -0.31, 0.07, 0.23),
        TrackedPerson(2, 0.91, -0.43, 0.11, 0.37, 0.27),
    )
    state = RobotState(0.137, -0.211, 0.3)
    trajectories = straight([0.3, 0.7, 0.05], start=(0.137, -0.211))
    ctx = make_context(trajectories, [[5.0, 5.0]], people=people, state=state)
    near = np.array([0, 1])
    x, y = ctx.relative_rollout()
    centres = ctx.people_centres()
    speed = np.abs(trajectories.v)
    expected = np.full(len(trajectories), np.inf)
    for p in near:
        cx = (centres[p, :, 0] - state.x).astype(np.float32)
        cy = (centres[p, :, 1] - state.y).astype(np.float32)
        squared = (x - cx) * (x - cx) + (y - cy) * (y - cy)
        distance = np.sqrt(squared.min(axis=1), dtype=np.float64)
        person_speed = float(np.hypot(*ctx.people_tracks()[p, 2:4]))
        distance -= _body(ctx, p) + 0.5 * (speed + person_speed) * ctx.config.dt
        expected = np.minimum(expected, distance)
    np.testing.assert_array_equal(people_least_clearance(ctx, trajectories, near), expected)
    # the same in float64 differs: the test can tell the precisions apart
    wide = np.full(len(trajectories), np.inf)
    for p in near:
        dx = (trajectories.x - state.x) - (centres[p, :, 0] - state.x)
        dy = (trajectories.y - state.y) - (centres[p, :, 1] - state.y)
        distance = np.sqrt((dx * dx + dy * dy).min(axis=1))
        person_speed = float(np.hypot(*ctx.people_tracks()[p, 2:4]))
        distance -= _body(ctx, p) + 0.5 * (speed + person_speed) * ctx.config.dt
        wide = np.minimum(wide, distance)
    assert not np.array_equal(wide, expected)
