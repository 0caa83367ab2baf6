"""The path critic and its navigation function: DWA out of the local minima of walls and dead ends.

The straight-line goal critic alone (the planner before the path critic) stops or circles in
front of a wall whose door is off to the side; the path critic prices progress along the
free-space path instead.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from planner_loop import simulate
from vlm_social_nav.planner import DWAConfig, DWAPlanner
from vlm_social_nav.planner.navigation import (
    NavigationCache,
    NavigationFunction,
    _large_structures,
    free_cell_graph,
)
from vlm_social_nav.types import RobotState

SPACING = 0.05
# the planner before the path critic: the straight-line goal, heading and obstacle critics
STRAIGHT_LINE = {
    "goal": {},
    "heading": {"follow_path": False},
    "speed": {},
    "obstacle": {"follow_path": False},
    "social": {},
}


def segment(x1: float, y1: float, x2: float, y2: float) -> np.ndarray:
    n = max(2, int(math.hypot(x2 - x1, y2 - y1) / SPACING) + 1)
    return np.column_stack([np.linspace(x1, x2, n), np.linspace(y1, y2, n)])


def doorway_points(gap: float = 0.95) -> np.ndarray:
    """Two rooms 5 m deep joined by a door of width `gap` at (5, 0) in the wall x = 5."""
    half = gap / 2
    return np.vstack(
        [
            segment(-1.0, 2.5, 10.0, 2.5),
            segment(-1.0, -2.5, 10.0, -2.5),
            segment(-1.0, -2.5, -1.0, 2.5),
            segment(10.0, -2.5, 10.0, 2.5),
            segment(5.0, half, 5.0, 2.5),
            segment(5.0, -2.5, 5.0, -half),
        ]
    )


def drive(critics: dict[str, Any], start: RobotState, goal, points, max_steps: int):
    planner = DWAPlanner(DWAConfig(critics=critics))
    return simulate(planner, start, goal, points, max_steps=max_steps, goal_tolerance=0.2)


# Off-axis starts in front of the dividing wall (the door is at (5, 0)) from which the planner
# with the straight-line goal critic stops or circles in front of the wall for 40 s.
OFF_AXIS = [
    RobotState(x=3.5, y=-1.2, theta=0.0),  # facing the wall, 1.2 m beside the door's axis
    RobotState(x=3.5, y=2.0, theta=0.0),  # facing the wall, 2 m beside it, on the other side
    RobotState(x=3.5, y=1.2, theta=1.5),  # heading along the wall, away from the door
    RobotState(x=2.5, y=-1.2, theta=-1.5),  # heading away from the door, toward the side wall
]


@pytest.mark.parametrize("start", OFF_AXIS)
def test_reaches_the_goal_through_a_door_from_off_axis(start: RobotState) -> None:
    result = drive(DWAConfig().critics, start, (8.0, 0.0), doorway_points(), max_steps=400)
    assert result.reached and not result.collided
    crossing = [s for s in result.states if 4.9 < s.x < 5.1]
    assert crossing and all(abs(s.y) < 0.3 for s in crossing)  # through the gap


@pytest.mark.parametrize("start", OFF_AXIS)
def test_the_straight_line_goal_critic_gets_stuck_there(start: RobotState) -> None:
    result = drive(STRAIGHT_LINE, start, (8.0, 0.0), doorway_points(), max_steps=400)
    assert not result.reached  # the local minimum the path critic removes


def test_navigation_function_is_the_straight_distance_in_open_space() -> None:
    points = segment(-3.0, -3.0, 9.0, -3.0)  # one far wall
    goal = np.array([6.0, 1.0])
    nav = NavigationFunction(points, goal, np.zeros(2), 0.1, 0.18, 3.0, 40000)
    x = np.array([0.0, 2.0, 4.5, 6.0, 1.0])
    y = np.array([0.0, -1.0, 0.5, 1.5, 1.0])
    straight = np.hypot(goal[0] - x, goal[1] - y)
    # exactly: the grid's own metric (octile) is taken out, only detours count
    np.testing.assert_allclose(nav.value(x, y), straight, atol=1e-9)
    bearing = nav.descent_bearing(x, y)
    np.testing.assert_allclose(bearing, np.arctan2(goal[1] - y, goal[0] - x), atol=1e-9)


def test_navigation_function_goes_through_the_door() -> None:
    goal = np.array([8.0, 0.0])
    nav = NavigationFunction(doorway_points(), goal, np.array([3.6, -1.6]), 0.1, 0.18, 3.0, 40000)
    x, y = np.array([3.6, 4.5, 6.0]), np.array([-1.6, 1.5, 1.5])
    straight = np.hypot(goal[0] - x, goal[1] - y)
    # behind the wall it costs more than the straight line, in the other room it does not
    assert np.all(nav.value(x, y)[:2] > straight[:2] + 0.01)
    assert nav.value(x, y)[2] == pytest.approx(straight[2], abs=1e-9)
    # from beside the door its descent bends toward the door (left of the straight bearing
    # below the axis, right of it above)
    bearing = nav.descent_bearing(x[:2], y[:2])
    assert bearing[0] > np.arctan2(goal[1] - y[0], goal[0] - x[0]) + 0.05
    assert bearing[1] < np.arctan2(goal[1] - y[1], goal[0] - x[1]) - 0.05


def test_structure_clearance_is_the_distance_to_the_nearest_kept_cell() -> None:
    """Against a brute-force reference: each point's cell, the distance from its centre to the
    nearest marked cell's centre; inf outside the box. Points all inside (the fast path) and
    mixed with points outside give the same values where they are inside."""
    goal = np.array([6.0, 1.5])
    nav = NavigationFunction(doorway_points(), goal, np.array([3.6, -1.6]), 0.1, 0.18, 3.0, 40000)
    marked = np.argwhere(nav.clearance == 0.0)  # the kept obstacle cells
    rng = np.random.default_rng(5)
    inside = rng.uniform(nav.lo + 1e-6, nav.hi - 1e-6, size=(200, 2))
    cells = np.floor((inside - nav.lo) / nav.cell).astype(int)
    brute = np.array([np.sqrt(((marked - c) ** 2).sum(axis=1)).min() * nav.cell for c in cells])
    got = nav.structure_clearance(inside[:, 0].reshape(20, 10), inside[:, 1].reshape(20, 10))
    np.testing.assert_allclose(got.ravel(), brute, atol=1e-12)
    outside = np.array([nav.lo - 0.05, nav.hi + 0.05, [nav.lo[0] - 1.0, 0.0], [0.0, nav.hi[1]]])
    x = np.r_[inside[:, 0], outside[:, 0]]
    y = np.r_[inside[:, 1], outside[:, 1]]
    mixed = nav.structure_clearance(x, y)
    np.testing.assert_allclose(mixed[:200], brute, atol=1e-12)
    assert np.all(np.isinf(mixed[200:]))


def bare_grid(nx: int = 4, ny: int = 3) -> NavigationFunction:
    """A NavigationFunction with only its box and a per-cell clearance (cell (i, j) holds
    i + 0.1 j), for lookups checked by hand: lo (1, -2), cells of 0.5 m."""
    nav = object.__new__(NavigationFunction)
    nav.lo, nav.cell, nav.shape = np.array([1.0, -2.0]), 0.5, (nx, ny)
    nav.clearance = np.arange(nx)[:, None] + 0.1 * np.arange(ny)[None, :]
    return nav


def test_structure_clearance_reads_each_cell_and_inf_outside_by_hand() -> None:
    """Cell (i, j) covers [1 + 0.5 i, 1 + 0.5 (i + 1)) x [-2 + 0.5 j, ...): its lower edges
    belong to it, the box's upper edges (x = 3, y = -0.5) are outside. With every point inside
    (the fast path) and with one outside among them (the clipped path) alike."""
    nav = bare_grid()
    x = np.array([1.0, 1.2, 1.5, 2.99, 2.5, 1.0, 2.74])
    y = np.array([-2.0, -1.6, -1.5, -0.51, -2.0, -0.5 - 1e-9, -1.0])
    expected = np.array([0.0, 0.0, 1.1, 3.2, 3.0, 0.2, 3.2])
    np.testing.assert_allclose(nav.structure_clearance(x, y), expected, atol=1e-12)
    far_x = np.array([3.0, 2.0, 1.0 - 1e-9, 2.0, 3.5])  # the upper x edge, inside y; ...
    far_y = np.array([-1.0, -0.5, -1.0, -2.0 - 1e-9, -3.0])  # the upper y edge, ...
    mixed = nav.structure_clearance(np.r_[x, far_x], np.r_[y, far_y])
    np.testing.assert_allclose(mixed[: len(x)], expected, atol=1e-12)
    assert np.all(np.isinf(mixed[len(x) :]))
    # a single point on the upper edge among inside points, each edge on its own
    for fx, fy in ((3.0, -1.0), (2.0, -0.5)):
        out = nav.structure_clearance(np.array([1.2, fx]), np.array([-1.6, fy]))
        assert out[0] == 0.0 and np.isinf(out[1])


def bilinear_detour(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A detour bilinear in the cell-centre coordinates (a, b), asymmetric in both."""
    return 1.0 + 0.3 * a + 0.2 * b + 0.05 * a * b


def test_value_is_the_bilinear_detour_plus_the_straight_distance_by_hand() -> None:
    """The grid holds a bilinear function at its cell centres (1.25 + 0.5 i, -1.75 + 0.5 j):
    interpolation gives it back exactly between them, clamped to the border centres outside
    the box; plus the straight distance to the goal. Any equal shapes."""
    nav = bare_grid()
    i, j = np.meshgrid(np.arange(4), np.arange(3), indexing="ij")
    nav.detour = bilinear_detour(i, j)
    nav.goal = np.array([10.0, 5.0])
    x = np.array([[1.25, 1.5, 2.6], [2.75, 0.0, 5.0]])
    y = np.array([[-1.75, -1.5, -1.1], [-0.75, -3.0, 1.0]])
    a = np.array([[0.0, 0.5, 2.7], [3.0, 0.0, 3.0]])  # by hand, clamped to [0, nx - 1]
    b = np.array([[0.0, 0.5, 1.3], [2.0, 0.0, 2.0]])
    expected = bilinear_detour(a, b) + np.hypot(x - 10.0, y - 5.0)
    np.testing.assert_allclose(nav.value(x, y), expected, atol=1e-5)


def test_descent_bearing_bends_the_straight_bearing_by_the_cells_gradient_by_hand() -> None:
    """bearing = atan2(-(ey / d + gy[i, j]), -(ex / d + gx[i, j])), (ex, ey) = p - goal,
    d = |p - goal|, (i, j) the point's cell, clipped to the border cells outside the box."""
    nav = bare_grid()
    nav.goal = np.array([2.2, -1.3])  # inside the box: points within a metre of it too
    nav.detour_gx = np.arange(12.0).reshape(4, 3) * 0.1 - 0.4
    nav.detour_gy = np.arange(12.0)[::-1].reshape(4, 3) * 0.05
    x = np.array([1.1, 2.9, 0.25, 4.0, 2.4, 1.8])
    y = np.array([-1.9, -0.6, -1.2, -3.5, -1.2, -0.7])
    cells = [(0, 0), (3, 2), (0, 1), (3, 0), (2, 1), (1, 2)]  # (0.25, .): fx = -1.5 -> 0
    for k, (ci, cj) in enumerate(cells):
        ex, ey = x[k] - 2.2, y[k] + 1.3
        d = math.hypot(ex, ey)
        want = math.atan2(-(ey / d + nav.detour_gy[ci, cj]), -(ex / d + nav.detour_gx[ci, cj]))
        assert nav.descent_bearing(x[k : k + 1], y[k : k + 1])[0] == pytest.approx(want, abs=1e-12)


def test_contains_is_the_closed_box() -> None:
    nav = bare_grid()
    nav.hi = nav.lo + np.array(nav.shape) * nav.cell  # (3, -0.5)
    inside = [(1.0, -2.0), (3.0, -0.5), (2.0, -1.0), (1.0, -0.5), (3.0, -2.0)]
    outside = [(1.0 - 1e-9, -1.0), (3.0 + 1e-9, -1.0), (2.0, -2.0 - 1e-9), (2.0, -0.5 + 1e-9)]
    assert all(nav.contains(np.array(p)) for p in inside)
    assert not any(nav.contains(np.array(p)) for p in outside)


def test_the_box_is_robot_and_goal_with_margin_cut_to_the_points_by_hand() -> None:
    """Cells of 0.25 m: the box of robot (0, 0) and goal (6, 1.5) with 3 m margin is cut to
    the points' extent x 1..4, y -1..2 (widened by robot, goal and two cells)."""
    points = np.array([[1.0, -1.0], [4.0, 2.0], [2.0, 0.5]])
    nav = NavigationFunction(points, np.array([6.0, 1.5]), np.zeros(2), 0.25, 0.18, 3.0, 40000)
    np.testing.assert_allclose(nav.lo, [-0.5, -1.5])
    assert nav.shape == (28, 16)
    np.testing.assert_allclose(nav.hi, [6.5, 2.5])
    np.testing.assert_allclose(nav.target, [6.0, 1.5])
    # a point beyond the goal in x (7.5, inside the margin) widens the box to 8.0
    wider = np.vstack([points, [7.5, 0.0]])
    nav = NavigationFunction(wider, np.array([6.0, 1.5]), np.zeros(2), 0.25, 0.18, 3.0, 40000)
    np.testing.assert_allclose(nav.hi, [8.0, 2.5])
    assert nav.shape == (34, 16)


@pytest.mark.parametrize(
    ("goal", "target"), [((20.0, 0.0), (1.25, 0.0)), ((-20.0, 0.3), (-1.25, 0.3))]
)
def test_a_box_over_max_cells_is_the_square_around_the_robot_by_hand(goal, target) -> None:
    """Over 100 cells: robot +- 0.5 * 0.25 * floor(sqrt(100)) = +-1.25 m, 10 x 10 cells, the
    far goal priced through its nearest box point."""
    nav = NavigationFunction(np.zeros((0, 2)), np.array(goal), np.zeros(2), 0.25, 0.18, 3.0, 100)
    np.testing.assert_allclose(nav.lo, [-1.25, -1.25])
    assert nav.shape == (10, 10)
    np.testing.assert_allclose(nav.target, target)


def test_a_box_of_exactly_max_cells_is_kept_and_a_tiny_one_is_two_cells() -> None:
    # x and y: -1 .. 1.5, 2.5 m = 10 cells each: 100 cells is not over max_cells = 100
    nav = NavigationFunction(
        np.zeros((0, 2)), np.array([0.5, 0.5]), np.zeros(2), 0.25, 0.18, 1.0, 100
    )
    np.testing.assert_allclose(nav.lo, [-1.0, -1.0])
    assert nav.shape == (10, 10)
    tiny = NavigationFunction(np.zeros((0, 2)), np.zeros(2), np.zeros(2), 0.25, 0.18, 0.1, 100)
    assert tiny.shape == (2, 2)  # 0.2 m is one cell; at least two each way


def test_without_min_extent_a_small_obstacle_counts() -> None:
    """The default min_extent is 0: a 0.3 m block of points between robot and goal in a
    3 m wide corridor makes a detour (with min_extent 1 m it is dropped, the walls stay: the
    straight line)."""
    block = np.array(
        [[x, y] for x in np.arange(1.9, 2.21, 0.05) for y in np.arange(-0.15, 0.16, 0.05)]
    )
    walls = np.array([[x, side] for x in np.arange(-0.5, 4.51, 0.05) for side in (-1.5, 1.5)])
    points = np.concatenate([block, walls])
    args = (points, np.array([4.0, 0.0]), np.zeros(2), 0.1, 0.18, 2.0, 40000)
    at = (np.array([0.5]), np.array([0.0]))
    assert NavigationFunction(*args).value(*at)[0] > 3.5 + 0.05
    assert NavigationFunction(*args, min_extent=1.0).value(*at)[0] == pytest.approx(3.5)
    # the planner's cache passes DWAConfig.path_min_extent (1 m by default): no detour
    cache = NavigationCache(DWAConfig())
    nav = cache.get(RobotState(0.0, 0.0, 0.0), np.array([4.0, 0.0]), lambda: points)
    assert nav is not None and nav.value(*at)[0] == pytest.approx(3.5)
    cache = NavigationCache(DWAConfig(path_min_extent=0.0))
    nav = cache.get(RobotState(0.0, 0.0, 0.0), np.array([4.0, 0.0]), lambda: points)
    assert nav is not None and nav.value(*at)[0] > 3.5 + 0.05


def test_cell_of_floors_into_the_box_and_clips_to_its_border_cells() -> None:
    nav = bare_grid()  # lo (1, -2), 0.5 m cells, 4 x 3
    points = np.array([[1.0, -2.0], [1.49, -1.51], [2.6, -0.6], [3.0, -0.5], [9.0, 9.0]])
    np.testing.assert_array_equal(nav._cell_of(points), [[0, 0], [0, 0], [3, 2], [3, 2], [3, 2]])
    np.testing.assert_array_equal(nav._cell_of(np.array([1.5, -1.5])), [[1, 1]])


def test_the_robot_inside_the_inflation_still_reaches_the_goal_and_is_priced_beyond() -> None:
    """A wall y = 0.3 (x 0..6) with 0.18 m inflation, 0.1 m cells: a robot 0.1 m from the
    wall stands in a blocked cell a cell or two from free space, which still counts as
    reachable (its footprint touches free cells); a blocked cell is priced as its nearest
    reachable cell plus the way there, so deeper in the inflation costs more, never less."""
    wall = segment(0.0, 0.3, 6.0, 0.3)
    far = segment(0.0, -3.0, 6.0, -3.0)  # the box's other side
    points = np.vstack([wall, far])
    robot = np.array([2.0, 0.2])
    nav = NavigationFunction(points, np.array([5.0, -1.0]), robot, 0.1, 0.18, 3.0, 40000)
    assert nav.reachable
    x = np.array([2.0, 2.0, 2.0])
    y = np.array([-0.5, 0.15, 0.25])  # free; in the inflation; deeper in it
    values = nav.value(x, y)
    straight = np.hypot(x - 5.0, y + 1.0)
    assert values[0] == pytest.approx(straight[0], abs=1e-9)  # nothing in the way there
    assert values[1] > straight[1] and values[2] > values[1]


def test_a_blocked_cell_costs_its_nearest_reachable_cell_plus_the_gap_by_hand() -> None:
    """At cell centres (no interpolation): the cell 0.1 m from the wall y = 0.3 is blocked
    (clearance 0.1 < 0.18), its nearest reachable cell is the one below it (gap one cell,
    which the straight octile path reaches), so its detour is octile(below) + 0.1 -
    octile(itself) = 0.1 - 0.1 (sqrt(2) - 1) here, where the goal is down and to the right."""
    points = np.vstack([segment(0.0, 0.3, 6.0, 0.3), segment(0.0, -3.0, 6.0, -3.0)])
    goal = np.array([5.0, -1.0])
    nav = NavigationFunction(points, goal, np.array([2.0, -0.5]), 0.1, 0.18, 3.0, 40000)
    h = nav.cell
    centre = nav.lo + (np.array([22, 34]) + 0.5) * h  # x about 2.05, y about 0.25
    assert nav.clearance[22, 34] == pytest.approx(0.1) and nav.clearance[22, 33] == pytest.approx(
        0.2
    )
    g = nav._cell_of(goal)[0]

    def octile(i: int, j: int) -> float:
        dx, dy = abs(i - g[0]), abs(j - g[1])
        return (max(dx, dy) + (math.sqrt(2.0) - 1.0) * min(dx, dy)) * h

    detour = octile(22, 33) + h - octile(22, 34)
    assert detour == pytest.approx(0.1 - 0.1 * (math.sqrt(2.0) - 1.0))
    value = nav.value(centre[:1], centre[1:])[0]
    assert value == pytest.approx(math.hypot(*(centre - goal)) + detour, abs=1e-9)


def test_the_cache_keeps_its_grid_for_a_goal_moved_by_at_most_a_cell() -> None:
    """Stale when the goal moves by more than path_cell: 0.125 m cells, exact in binary."""
    cache = NavigationCache(DWAConfig(path_cell=0.125))
    state, points = RobotState(2.0, 0.0, 0.0), doorway_points()
    cache.next_plan(True)
    first = cache.get(state, np.array([8.0, 0.0]), lambda: points)
    cache.next_plan(True)
    assert cache.get(state, np.array([8.0, 0.125]), lambda: points) is first  # one cell
    cache.next_plan(True)
    assert cache.get(state, np.array([8.0, 0.126]), lambda: points) is not first


def closed_room(robot: tuple[float, float]) -> NavigationFunction:
    """A closed 6 x 1.25 m room on 0.25 m cells with 0.5 m inflation, the goal inside. A
    lone point at (0, -1) fixes the grid's lower edge at y = -1.5, so the walls y = 0 and
    y = 1.25 fill rows 6 and 11: rows 8 and 9 are exactly 2 cells (0.5 m, the inflation)
    from a wall, and free (blocked is clearance < inflation, strictly)."""
    points = np.vstack(
        [
            segment(0.0, 0.0, 6.0, 0.0),
            segment(0.0, 1.25, 6.0, 1.25),
            segment(0.0, 0.0, 0.0, 1.25),
            segment(6.0, 0.0, 6.0, 1.25),
            [[0.0, -1.0]],
        ]
    )
    return NavigationFunction(
        points, np.array([5.0, 0.625]), np.array(robot), 0.25, 0.5, 3.0, 40000
    )


def test_cells_exactly_the_inflation_from_a_wall_are_free() -> None:
    nav = closed_room((2.0, 0.625))  # row 8, inside
    assert nav.lo[1] == -1.5 and nav.clearance[10, 8] == 0.5 and nav.clearance[10, 9] == 0.5
    assert nav.reachable


def test_the_robot_exactly_inflation_plus_a_cell_from_reachable_space_reaches_it() -> None:
    """Outside the room, in row 5 (next to the wall row 6): its nearest cell connected to
    the goal is row 8, 3 cells = 0.75 m = inflation + cell away: reachable (<=), and the
    footprint test is the robot's own cell (10, 5), not another."""
    nav = closed_room((2.0, -0.125))
    assert tuple(nav._cell_of(np.array([2.0, -0.125]))[0]) == (10, 5)
    assert nav.reachable


def test_a_robot_deep_in_an_obstacle_does_not_reach_the_goal() -> None:
    """The robot's own cell decides: inside a filled 0.9 m block (gap about 0.6 m > 0.28 m)
    nothing is reachable; just beside the block, in free space, the goal is."""
    frame = np.vstack(
        [segment(0.0, 0.0, 6.0, 0.0), segment(0.0, 4.0, 6.0, 4.0), segment(0.0, 0.0, 0.0, 4.0)]
    )
    block = np.array(
        [[x, y] for x in np.arange(1.6, 2.51, 0.05) for y in np.arange(1.6, 2.51, 0.05)]
    )
    points = np.vstack([frame, block, segment(6.0, 0.0, 6.0, 4.0)])
    goal = np.array([5.0, 2.0])
    inside = NavigationFunction(points, goal, np.array([2.05, 2.05]), 0.1, 0.18, 3.0, 40000)
    assert not inside.reachable
    beside = NavigationFunction(points, goal, np.array([1.0, 2.05]), 0.1, 0.18, 3.0, 40000)
    assert beside.reachable  # its cell (11, 22); the cell (22, 22) is deep in the block
    assert tuple(beside._cell_of(np.array([1.0, 2.05]))[0]) == (11, 22)


def test_a_goal_inside_the_inflation_is_still_a_target() -> None:
    """The goal 0.12 m from the door wall's lower half (x = 5, y -2.5..-0.475), its cell in
    the blocked inflation (the grid starts at the goal's x - 3 m: the cell [4.88, 4.98)):
    that cell is unblocked, so the room behind the wall reaches it through the door (a
    detour), instead of nothing being reachable (the straight line)."""
    goal = np.array([4.88, -1.5])  # in the first room, by the wall; the robot in the second
    nav = NavigationFunction(doorway_points(), goal, np.array([7.0, -1.5]), 0.1, 0.18, 3.0, 40000)
    assert nav.reachable
    at = (np.array([7.0]), np.array([-1.5]))
    assert nav.value(*at)[0] > 2.1 + 0.5  # round the wall through the door at y = 0


def test_large_structures_against_a_brute_force_clustering() -> None:
    """Marked cells (away from the border) join when their Chebyshev distance is at most 3
    (each dilated by one cell, then 8-connected); a cluster stays when the larger side of its
    cells' box, in cells times the cell size, is at least min_extent."""
    rng = np.random.default_rng(8)
    cell = 0.25
    for trial in range(30):
        marked = np.zeros((24, 20), dtype=bool)
        marked[2:-2, 2:-2] = rng.random((20, 16)) < 0.05 + 0.01 * (trial % 5)
        cells = [tuple(c) for c in np.argwhere(marked)]
        parent = list(range(len(cells)))

        def root(k: int, parent: list[int] = parent) -> int:
            while parent[k] != k:
                k = parent[k]
            return k

        for a in range(len(cells)):
            for b in range(a):
                if max(abs(cells[a][0] - cells[b][0]), abs(cells[a][1] - cells[b][1])) <= 3:
                    parent[root(a)] = root(b)
        for min_extent in (0.25, 0.5, 0.75, 1.0):
            expected = np.zeros_like(marked)
            for r in {root(k) for k in range(len(cells))}:
                members = np.array([cells[k] for k in range(len(cells)) if root(k) == r])
                span = (members.max(axis=0) - members.min(axis=0) + 1).max()
                if span * cell >= min_extent:
                    expected[members[:, 0], members[:, 1]] = True
            np.testing.assert_array_equal(_large_structures(marked, min_extent, cell), expected)
    assert np.array_equal(_large_structures(marked, 0.0, cell), marked)


@pytest.mark.parametrize("shape", [(7, 9), (2, 2), (2, 5), (6, 2), (1, 4)])
def test_free_cell_graph_has_every_8_neighbour_edge_between_free_cells_once(shape) -> None:
    """Against loops over every cell and its 8 neighbours: an edge where both are free, of
    length h (sides) or h * sqrt(2) (diagonals), each once (upper triangle), none else."""
    free = np.random.default_rng(sum(shape)).random(shape) < 0.7
    nx, ny = shape
    h = 0.25
    expected = np.zeros((nx * ny, nx * ny))
    for i in range(nx):
        for j in range(ny):
            for di in (-1, 0, 1):
                for dj in (-1, 0, 1):
                    a, b = (i, j), (i + di, j + dj)
                    if (di, dj) == (0, 0) or not (0 <= b[0] < nx and 0 <= b[1] < ny):
                        continue
                    if free[a] and free[b]:
                        expected[i * ny + j, b[0] * ny + b[1]] = h * np.hypot(di, dj)
    graph = free_cell_graph(free, h)
    dense = graph.toarray()
    assert np.all(np.tril(dense) == 0)  # each edge once
    np.testing.assert_array_equal(dense + dense.T, expected)
    assert graph.has_sorted_indices and graph.nnz == np.count_nonzero(expected) // 2


def test_a_closed_door_falls_back_to_the_straight_line() -> None:
    points = doorway_points(gap=0.2)  # narrower than the robot: no path
    state = RobotState(x=3.0, y=0.0, theta=0.0, v=0.3)
    planner = DWAPlanner(DWAConfig())
    plan = planner.plan(state, (8.0, 0.0), points)
    assert any(c.name == "path" for c in planner.critics)
    nav = planner.navigation.function
    assert nav is not None and not nav.reachable
    # C_goal by hand: each rollout's closest approach to the goal, minus the distance now,
    # over the farthest the robot can drive in the horizon (max speed x steps x dt)
    config = DWAConfig()
    reach = config.limits.max_speed * config.steps * config.dt
    closest = np.hypot(plan.rollout.x - 8.0, plan.rollout.y - 0.0).min(axis=1)
    expected = (closest - np.hypot(3.0 - 8.0, 0.0)) / reach
    np.testing.assert_allclose(plan.costs["path"], expected, rtol=1e-9, atol=1e-12)


def test_grid_is_rebuilt_every_refresh_period_on_goal_change_and_after_reset() -> None:
    points = doorway_points()
    planner = DWAPlanner(DWAConfig(path_refresh=4))
    state = RobotState(x=2.0, y=0.0, theta=0.0)
    grids = []  # the grid objects themselves (their ids could be reused once one is freed)
    for _ in range(9):
        planner.plan(state, (8.0, 0.0), points)
        grids.append(planner.navigation.function)
    assert len({id(g) for g in grids}) == 3  # plans 1-4, 5-8, 9
    assert grids[0] is grids[3] and grids[4] is grids[7]
    assert grids[3] is not grids[4] and grids[7] is not grids[8]
    planner.plan(state, (8.0, 1.0), points)
    assert planner.navigation.function is not grids[-1]  # a new goal: a new grid at once
    moved = planner.navigation.function
    planner.plan(state, (8.0, 1.0 + planner.config.path_cell / 2), points)
    assert planner.navigation.function is moved  # within a cell: the same grid
    planner.plan(state, (8.0, 1.0), np.zeros((0, 2)))
    assert planner.navigation.function is None  # no obstacle points: nothing to go around
    planner.plan(state, (8.0, 1.0), points)
    planner.reset()
    assert planner.navigation.function is None


def test_reset_makes_a_reused_planner_plan_like_a_fresh_one() -> None:
    points = doorway_points()
    used = DWAPlanner(DWAConfig())
    for _ in range(5):  # leave a grid built from elsewhere behind
        used.plan(RobotState(x=7.0, y=1.0, theta=3.0), (8.0, 0.0), points)
    used.reset()
    state = RobotState(x=3.6, y=-1.6, theta=0.0, v=0.2)
    a = used.plan(state, (8.0, 0.0), points)
    b = DWAPlanner(DWAConfig()).plan(state, (8.0, 0.0), points)
    assert a.command == b.command


def test_huge_coordinates_keep_the_grid_small() -> None:
    points = segment(1e6 - 1.0, 1e6 - 1.0, 1e6 + 1.0, 1e6 - 1.0)
    state = RobotState(x=1e6, y=1e6, theta=0.0, v=0.2)
    planner = DWAPlanner(DWAConfig(path_max_cells=2500))
    plan = planner.plan(state, (-1e6, -1e6), points)
    assert np.prod(planner.navigation.function.shape) <= 2601
    assert np.isfinite(plan.command.v) and np.isfinite(plan.command.w)
