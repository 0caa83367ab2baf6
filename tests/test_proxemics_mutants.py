"""The proxemics critic's helpers, by hand: the grid detection, the row interpolation and the
segment distance (make mutants MODULE=planner/critics/proxemics.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from test_proxemics import proxemics_cost
from vlm_social_nav.planner import CRITICS, DWAConfig, DWAPlanner, PlanContext
from vlm_social_nav.planner.critics.proxemics import (
    _grid_levels,
    _interpolate_rows,
    _segment_distance,
)
from vlm_social_nav.planner.rollout import Trajectories
from vlm_social_nav.planner.window import dynamic_window
from vlm_social_nav.types import RobotState, TrackedPerson


def grid(vs, ws) -> np.ndarray:
    return np.array([(v, w) for v in vs for w in ws], dtype=float)


def test_grid_levels_of_a_v_major_grid() -> None:
    levels, n_w = _grid_levels(grid([0.0, 0.25, 0.5], [-1.0, 0.0, 1.0]))
    assert levels.tolist() == [0.0, 0.25, 0.5] and n_w == 3
    levels, n_w = _grid_levels(grid([0.5], [-1.0, 0.0, 1.0]))  # one level
    assert levels.tolist() == [0.5] and n_w == 3
    levels, n_w = _grid_levels(grid([0.0, 0.5], [0.25]))  # one w per level
    assert levels.tolist() == [0.0, 0.5] and n_w == 1


def test_not_a_grid_is_none() -> None:
    assert _grid_levels(grid([0.5, 0.0], [-1.0, 1.0])) is None  # v decreasing
    assert _grid_levels(grid([0.0, 0.5, 0.0], [-1.0, 1.0])) is None  # a level twice
    assert _grid_levels(grid([0.0, 0.5, 0.5], [-1.0, 1.0])) is None  # not strictly increasing
    # the w column differs between levels
    assert _grid_levels(np.array([[0.0, -1.0], [0.0, 1.0], [0.5, -1.0], [0.5, 0.5]])) is None
    # v varies inside a row: rows of 2 by the first change, but the 2nd row is (0.5, 0.75)
    assert _grid_levels(np.array([[0.0, 0.0], [0.0, 1.0], [0.5, 0.0], [0.75, 1.0]])) is None
    # 5 candidates, rows of 2: not a whole grid
    assert _grid_levels(np.array([[0.0, 0], [0.0, 1], [0.5, 0], [0.5, 1], [1.0, 0]])) is None


def test_interpolate_rows_linear_between_known_levels() -> None:
    values = np.array([[0.0, 10.0], [1.0, 20.0], [3.0, 40.0]])  # known at v = 0, 1, 2
    at = np.array([0.0, 1.0, 2.0])
    out = _interpolate_rows(values, at, np.array([0.0, 0.5, 1.0, 1.5, 2.0]))
    # exact at 0, 1, 2; halfway: (0 + 1) / 2, (10 + 20) / 2; (1 + 3) / 2, (20 + 40) / 2
    np.testing.assert_allclose(out, [0, 10, 0.5, 15, 1, 20, 2, 30, 3, 40])


def test_segment_distance_by_hand() -> None:
    a = np.array([[1.0, 1.0]])
    b = np.array([[3.0, 1.0]])  # a segment along y = 1 from x = 1 to 3
    x = np.array([[2.0], [0.0], [5.0], [2.0]])
    y = np.array([[2.0], [1.0], [1.0], [1.0]])
    # above its middle: 1; before a: 1; past b: 2; on it: 0
    np.testing.assert_allclose(_segment_distance(x, y, a, b), [[1.0], [1.0], [2.0], [0.0]])
    short = np.array([[1.0, 1.0]])  # a and b the same point: the distance to it
    np.testing.assert_allclose(
        _segment_distance(np.array([[4.0]]), np.array([[5.0]]), a, short), [[5.0]]
    )


def test_segment_distance_to_a_short_segment() -> None:
    """A segment shorter than 1 m is not rounded up: from (1.5, 2) to the segment (1, 1) -
    (1.5, 1), 0.5 m long, the nearest point is its end b, 1 m straight below."""
    a, b = np.array([[1.0, 1.0]]), np.array([[1.5, 1.0]])
    np.testing.assert_allclose(
        _segment_distance(np.array([[1.5]]), np.array([[2.0]]), a, b), [[1.0]], rtol=1e-12
    )


R = DWAConfig().limits.radius  # 0.177 m
BODY = 0.25  # the person's radius [m]
PAIR = [TrackedPerson(1, 3.0, 0.8, 0.0, 0.0, BODY), TrackedPerson(2, 3.0, -0.8, 0.0, 0.0, BODY)]


def test_group_space_beside_the_segment() -> None:
    """Where the group space outweighs the members' own: (3.5, 0), 0.5 m off the middle of
    the pair's segment (3, 0.8) - (3, -0.8): disc gap g = 0.5 - 0.177 = 0.323 m, past the
    margin 0.2, cost exp(-g^2 / (2 * 0.5^2)) = exp(-0.2087) = 0.8117; each member's personal
    space there: gap hypot(0.5, 0.8) - 0.177 - 0.25 = 0.5164 m, exp(-0.5 (0.5164 / 0.5)^2)
    = 0.587, smaller."""
    g = 0.5 - R
    personal = math.exp(-0.5 * ((math.hypot(0.5, 0.8) - R - BODY) / 0.5) ** 2)
    expected = math.exp(-(g * g) / (2.0 * 0.5**2))
    assert expected > personal
    # 1e-9: rounding only
    np.testing.assert_allclose(proxemics_cost([(3.5, 0.0)], PAIR), [expected], rtol=1e-9)


def test_the_groups_are_found_with_the_critics_group_config() -> None:
    """With groups.max_gap 0.5 m the pair (bodies 1.6 - 0.5 = 1.1 m apart) is no group, so
    between them is not vetoed: only their personal space, gap 0.8 - 0.427 = 0.373 m,
    exp(-0.5 (0.373 / 0.5)^2)."""
    cost = proxemics_cost([(3.0, 0.0)], PAIR, groups={"max_gap": 0.5})
    expected = math.exp(-0.5 * ((0.8 - R - BODY) / 0.5) ** 2)
    np.testing.assert_allclose(cost, [expected], rtol=1e-9)


def test_personal_space_of_a_person_off_the_x_axis() -> None:
    """A standing person at (0, 1), the robot 0.5 m between bodies to its right, (0.927, 1):
    exp(-0.5 (0.5 / 0.5)^2) = exp(-0.5)."""
    stander = TrackedPerson(1, 0.0, 1.0, 0.0, 0.0, BODY)
    cost = proxemics_cost([(R + BODY + 0.5, 1.0)], [stander])
    np.testing.assert_allclose(cost, [math.exp(-0.5)], rtol=1e-9)


def test_personal_space_of_a_diagonal_walker_across_its_way() -> None:
    """Walking at (0.45, 0.6) (0.75 m/s, direction u = (0.6, 0.8)): sigma_front =
    max(2 * 0.75, 0.5) = 1.5 m, side 2/3 * 1.5 = 1 m. The robot d = 0.927 m along n =
    (-0.8, 0.6) (across its way, 0.5 m between bodies): along 0, side d, scaled to the gap
    0.5 m: exp(-0.5 (0.5 / 1)^2) = exp(-0.125)."""
    walker = TrackedPerson(1, 0.0, 0.0, 0.45, 0.6, BODY)
    d = R + BODY + 0.5
    cost = proxemics_cost([(-0.8 * d, 0.6 * d)], [walker])
    np.testing.assert_allclose(cost, [math.exp(-0.125)], rtol=1e-9)


def test_a_person_at_exactly_the_standing_speed_walks() -> None:
    """Speed 0.2 m/s (groups.standing_speed; standing is below it): sigma_front max(0.4,
    0.5) = 0.5 m, rear 0.25 m. 0.5 m between bodies behind: exp(-0.5 (0.5 / 0.25)^2) =
    exp(-2), not the standing circle's exp(-0.5)."""
    walker = TrackedPerson(1, 0.0, 0.0, 0.2, 0.0, BODY)
    cost = proxemics_cost([(-(R + BODY + 0.5), 0.0)], [walker])
    np.testing.assert_allclose(cost, [math.exp(-2.0)], rtol=1e-9)


def test_personal_space_between_the_v_rows_is_linear_in_v() -> None:
    """On the planner's 21 x 41 grid only v_rows 5 rows are evaluated (0, 5, 10, 15, 20);
    row 1 is 1/5 of the way from row 0 to row 5 (evenly spaced v): 0.8 row 0 + 0.2 row 5 of
    the rows evaluated exactly (v_rows 21). 1e-9: the spacing's rounding only."""
    people = [
        TrackedPerson(1, 1.2, 0.4, -0.8, 0.1, BODY),
        TrackedPerson(2, 0.8, -0.9, 0.0, 0.0, BODY),
        TrackedPerson(3, 2.5, 0.0, 0.0, 1.0, BODY),
    ]
    state = RobotState(0.0, 0.0, 0.2, v=0.4, w=0.1)
    critics = dict(DWAConfig().critics)
    fast = DWAPlanner(DWAConfig(critics=critics)).plan(state, (5.0, 0.0), None, people=people)
    critics["proxemics"] = {"v_rows": 21}
    exact = DWAPlanner(DWAConfig(critics=critics)).plan(state, (5.0, 0.0), None, people=people)
    a = fast.costs["proxemics"].reshape(21, 41)
    b = exact.costs["proxemics"].reshape(21, 41)
    np.testing.assert_allclose(a[1], 0.8 * b[0] + 0.2 * b[5], rtol=1e-9, atol=1e-12)
    assert not np.allclose(b[1], 0.8 * b[0] + 0.2 * b[5], rtol=1e-9, atol=1e-12)


def one_pose_cost(pose: tuple[float, float], person: TrackedPerson, v: float) -> float:
    """The critic's cost of one candidate at speed v whose only sample (dt 1 s) is `pose`,
    from the start (0, 0): the critic's reach bound for a person at distance D from the
    start is D - v - 0.25 - 0.177 (the farthest the candidate can go, the bodies)."""
    config = DWAConfig(prediction="static")
    trajectories = Trajectories(
        candidates=np.array([[v, 0.0]]),
        x=np.array([[pose[0]]]),
        y=np.array([[pose[1]]]),
        theta=np.zeros((1, 1)),
        dt=1.0,
    )
    state = RobotState(0.0, 0.0, 0.0)
    context = PlanContext(
        state,
        np.array([10.0, 0.0]),
        np.zeros((0, 2)),
        None,
        config,
        dynamic_window(state, config.limits, config.dt),
        trajectories,
        people=(person,),
    )
    critic = CRITICS.get("proxemics")(config.critics["proxemics"])
    critic.prepare(context)
    return float(critic.score(trajectories)[0])


def test_the_reach_bound_keeps_every_person_above_the_cutoff() -> None:
    """The reach is sqrt(2 ln(1 / 0.01)) = 3.035 front sigmas. A standing person (sigma 0.5
    m, reach 1.517 m) at (3, 0), the candidate 1.573 m along +x at 1.573 m/s: bound and true
    gap 3 - 1.573 - 0.427 = 1.0 m, within reach: exp(-0.5 (1 / 0.5)^2) = exp(-2). A runner
    (1.2 m/s along +y: front 2.4 m, side 1.6 m, reach 7.28 m) 2 m between bodies to the
    candidate's left side: exp(-0.5 (2 / 1.6)^2)."""
    stander = TrackedPerson(1, 3.0, 0.0, 0.0, 0.0, BODY)
    v = 3.0 - R - BODY - 1.0
    assert one_pose_cost((v, 0.0), stander, v) == pytest.approx(math.exp(-2.0), rel=1e-9)
    runner = TrackedPerson(1, 3.0, 0.0, 0.0, 1.2, BODY)
    v = 3.0 - R - BODY - 2.0  # the pose to the runner's left (-x of it), across its way
    cost = one_pose_cost((v, 0.0), runner, v)
    assert cost == pytest.approx(math.exp(-0.5 * (2.0 / 1.6) ** 2), rel=1e-9)


def test_a_person_beyond_the_reach_costs_nothing() -> None:
    """A standing person's reach is 3.035 * 0.5 = 1.517 m: at a gap of 1.6 m (bound and true
    alike) it is skipped, cost 0 (not its exp(-0.5 (1.6 / 0.5)^2) = 0.006, below the cutoff
    0.01)."""
    stander = TrackedPerson(1, 3.0, 0.0, 0.0, 0.0, BODY)
    v = 3.0 - R - BODY - 1.6
    assert one_pose_cost((v, 0.0), stander, v) == 0.0


def test_a_person_exactly_at_the_reach_counts() -> None:
    """The bound is inclusive: a standing person whose reach bound equals its reach, r =
    sqrt(2 ln(1 / 0.01)) * 0.5 = 1.517 m, costs exp(-0.5 (r / 0.5)^2) = the cutoff 0.01. The
    person at (4, 0), the candidate at (1, 0) at 1 m/s (dt 1 s, one step); its body radius
    b (about 4 - 1 - 0.177 - r = 1.306 m) is searched, a few ulps about, for the one at which
    the bound's float arithmetic, (4 - 1 - b) - 0.177, is r exactly. rel 1e-6: the cost at
    a gap of r within a few ulps."""
    r = float(np.sqrt(2.0 * np.log(1.0 / 0.01)) * 0.5)  # numpy's, as the critic's, to the ulp
    b = 3.0 - R - r
    for _ in range(64):
        bound = (4.0 - 1.0 - b) - R
        if bound == r:
            break
        b = math.nextafter(b, math.inf if bound > r else -math.inf)
    assert (4.0 - 1.0 - b) - R == r
    stander = TrackedPerson(1, 4.0, 0.0, 0.0, 0.0, b)
    assert one_pose_cost((1.0, 0.0), stander, 1.0) == pytest.approx(0.01, rel=1e-6)


def test_two_walkers_each_with_their_own_sigmas() -> None:
    """Two walkers along +x, at 0.25 and 1.0 m/s (front sigmas max(2 v, 0.5) = 0.5 and 2 m,
    rear half, side 2/3), 5 m apart; a pose 0.5 m between bodies in front of each: exp(-0.5
    (0.5 / 0.5)^2) and exp(-0.5 (0.5 / 2)^2); one behind the slow one: rear sigma 0.25 m."""
    slow = TrackedPerson(1, 0.0, 0.0, 0.25, 0.0, BODY)
    fast = TrackedPerson(2, 0.0, 5.0, 1.0, 0.0, BODY)
    d = R + BODY + 0.5
    cost = proxemics_cost([(d, 0.0), (d, 5.0), (-d, 0.0)], [slow, fast])
    expected = [math.exp(-0.5), math.exp(-0.5 * 0.25**2), math.exp(-0.5 * 2.0**2)]
    np.testing.assert_allclose(cost, expected, rtol=1e-9)
