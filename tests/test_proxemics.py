"""critics.proxemics: personal space (Kirby 2010's asymmetric Gaussian) and group space, with
the expected costs worked out by hand from the formulas in the module docstring."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vlm_social_nav.planner import CRITICS, DWAConfig, DWAPlanner, PlanContext
from vlm_social_nav.planner.rollout import Trajectories
from vlm_social_nav.planner.window import dynamic_window
from vlm_social_nav.types import RobotState, TrackedPerson

R = DWAConfig().limits.radius  # 0.177 m
BODY = 0.25  # the person's radius [m]


def proxemics_cost(
    poses: list[tuple[float, float]], people: list[TrackedPerson], **settings: object
) -> np.ndarray:
    """The critic's cost of one-sample "trajectories" at `poses`, people held where they are
    (the static model, so the hand numbers need no motion); the candidates' speed is set
    high (100 m/s) only so that every person is within the critic's reach bound."""
    config = DWAConfig(prediction="static", critics={"proxemics": settings})
    xy = np.array(poses, dtype=float)
    trajectories = Trajectories(
        candidates=np.column_stack([np.full(len(xy), 100.0), np.zeros(len(xy))]),
        x=xy[:, 0:1],
        y=xy[:, 1:2],
        theta=np.zeros((len(xy), 1)),
        dt=config.dt,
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
        people=tuple(people),
    )
    critic = CRITICS.get("proxemics")(config.critics["proxemics"])
    critic.prepare(context)
    return critic.score(trajectories)


def test_personal_space_is_longer_in_front_than_behind() -> None:
    walker = TrackedPerson(1, 0.0, 0.0, vx=0.5, vy=0.0, radius=BODY)
    at = R + BODY + 0.5  # 0.5 m between the bodies
    diagonal = at / math.sqrt(2.0)
    cost = proxemics_cost(
        [(at, 0.0), (-at, 0.0), (0.0, at), (diagonal, diagonal), (0.3, 0.0)], [walker]
    )
    # speed 0.5 m/s: sigma_front = max(2 * 0.5, 0.5) = 1.0 m, rear 0.5 m, side 2/3 m
    # front:  exp(-0.5 (0.5 / 1.0)^2)  = exp(-0.125)   = 0.882497
    # behind: exp(-0.5 (0.5 / 0.5)^2)  = exp(-0.5)     = 0.606531
    # side:   exp(-0.5 (0.5 / 0.667)^2) = exp(-0.28125) = 0.754840
    # 45 deg: along = side = 0.5 / sqrt 2: exp(-0.5 (0.125 / 1 + 0.125 / 0.4444)) = 0.816176
    # overlapping bodies: 1
    np.testing.assert_allclose(cost, [0.882497, 0.606531, 0.754840, 0.816176, 1.0], atol=1e-6)


def test_the_front_grows_with_speed_and_a_standing_person_is_round() -> None:
    runner = TrackedPerson(1, 0.0, 0.0, vx=0.0, vy=1.2, radius=BODY)  # walking +y
    ahead, behind = R + BODY + 1.0, -(R + BODY + 1.0)
    # sigma_front = 2.4 m, rear 1.2 m: exp(-0.5 / 2.4^2) = 0.916855, exp(-0.5 / 1.2^2) = 0.706648
    cost = proxemics_cost([(0.0, ahead), (0.0, behind)], [runner])
    np.testing.assert_allclose(cost, [0.916855, 0.706648], atol=1e-6)
    stander = TrackedPerson(2, 0.0, 0.0, vx=0.1, vy=0.0, radius=BODY)  # below 0.2 m/s: stands
    at = R + BODY + 0.5
    cost = proxemics_cost([(at, 0.0), (-at, 0.0), (0.0, at)], [stander])
    np.testing.assert_allclose(cost, [math.exp(-0.5)] * 3, atol=1e-9)  # sigma 0.5 m all round


def test_the_parameters_are_the_configs() -> None:
    walker = TrackedPerson(1, 0.0, 0.0, vx=0.5, vy=0.0, radius=BODY)
    at = R + BODY + 0.5
    cost = proxemics_cost([(-at, 0.0)], [walker], rear_ratio=1.0)  # rear = front = 1.0 m
    assert cost[0] == pytest.approx(math.exp(-0.125))


def test_the_nearest_person_decides_and_no_people_cost_nothing() -> None:
    near = TrackedPerson(1, 0.0, 0.0, 0.0, 0.0, radius=BODY)
    far = TrackedPerson(2, 0.0, 4.0, 0.0, 0.0, radius=BODY)
    at = R + BODY + 0.5
    np.testing.assert_allclose(proxemics_cost([(at, 0.0)], [far, near]), [math.exp(-0.5)])
    np.testing.assert_array_equal(proxemics_cost([(at, 0.0)], []), [0.0])


def test_between_the_members_of_a_standing_pair_is_inadmissible() -> None:
    pair = [TrackedPerson(1, 3.0, 0.8, 0.0, 0.0, BODY), TrackedPerson(2, 3.0, -0.8, 0.0, 0.0, BODY)]
    cost = proxemics_cost([(3.0, 0.0), (3.0, 2.0), (3.0, -1.5)], pair)
    assert cost[0] == math.inf  # on the segment between them
    # outside, above: personal space of member 1 (gap 1.2 - 0.427 = 0.773 m):
    # exp(-0.5 (0.773 / 0.5)^2) = 0.302686; the group space there is smaller (distance to the
    # segment 1.2 - 0.177 = 1.023 m: exp(-0.5 (1.023 / 0.5)^2) = 0.123343)
    assert cost[1] == pytest.approx(0.302686, abs=1e-6)
    # below, 0.7 m from member 2's centre: gap 0.273 m, exp(-0.5 (0.273 / 0.5)^2) = 0.861519
    assert cost[2] == pytest.approx(0.861519, abs=1e-6)


def test_crossing_is_priced_when_every_candidate_crosses() -> None:
    pair = [TrackedPerson(1, 3.0, 0.8, 0.0, 0.0, BODY), TrackedPerson(2, 3.0, -0.8, 0.0, 0.0, BODY)]
    # on the segment: depth = margin + radius = 0.377 m, the most: 1 + 1 = 2;
    # 0.1 m off it: depth 0.2 - (0.1 - 0.177) = 0.277 m: 1 + 0.277 / 0.377 = 1.734748
    cost = proxemics_cost([(3.0, 0.0), (3.1, 0.0)], pair)
    np.testing.assert_allclose(cost, [2.0, 1.0 + 0.277 / 0.377], atol=1e-6)


def test_personal_space_on_v_rows_is_close_to_every_row() -> None:
    """5 evaluated v rows, linear between, against all 21 rows evaluated (v_rows=21): the
    poses are linear in v and only 0.15 m apart across the window at the horizon's end."""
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
    a, b = fast.costs["proxemics"], exact.costs["proxemics"]
    assert np.max(np.abs(a - b)) < 0.01
    rows = np.isin(np.arange(21), [0, 5, 10, 15, 20]).repeat(41)  # the evaluated rows: exact
    np.testing.assert_array_equal(a[rows], b[rows])
