"""Episode geometry by hand (eval/geometry.py, the judge's and the metrics' shared part): the
cases that tell its mutants apart (make mutants MODULE=eval/geometry.py). Radii 0.25 m."""

from __future__ import annotations

import math

import numpy as np

from vlm_social_nav.eval import geometry
from vlm_social_nav.eval.record import EpisodeRecord, PedestrianStep, StepRecord

R = 0.25


def rec(xs, ys=None, th=0.0, v=1.0, people=None, groups=(), walls=(), waving=()) -> EpisodeRecord:
    """Robot at (xs[k], ys[k]) heading th at speed v; people: id -> (x, y) (all steps)."""
    ys = ys or [0.0] * len(xs)
    peds = [
        PedestrianStep(pid, x, y, 0.0, 0.0, R, waving=pid in waving)
        for pid, (x, y) in (people or {}).items()
    ]
    steps = [
        StepRecord(0.5 * k, x, y, th, v, 0.0, v, 0.0, list(peds))
        for k, (x, y) in enumerate(zip(xs, ys, strict=True))
    ]
    return EpisodeRecord(
        scenario="hand_built",
        seed=0,
        policy="test",
        termination="timeout",
        dt=0.5,
        robot_radius=R,
        start=(0.0, 0.0),
        goal=(50.0, 0.0),
        goal_tolerance=0.5,
        timeout=60.0,
        expected="avoid_group",
        walls=list(walls),
        groups=[tuple(g) for g in groups],
        steps=steps,
    )


def test_wrap_angle_by_hand() -> None:
    np.testing.assert_allclose(
        geometry.wrap_angle(np.array([1.5 * np.pi, 0.5, -3.5])),
        [
            -0.5 * np.pi,
            0.5,
            -3.5 + 2 * np.pi,
        ],
    )


def test_segment_distance_edges() -> None:
    p = np.array([[2.0, 1.0], [-1.0, 0.0], [6.0, 0.0], [0.5, 3.0]])
    # along y = 0 from 0 to 4: above it 1; before it 1; past it 2
    np.testing.assert_allclose(geometry.segment_distance(p[:3], (0.0, 0.0, 4.0, 0.0)), [1, 1, 2])
    # a segment of length 1: the point above its middle is 3 away, not sqrt(0.25 + 9)
    np.testing.assert_allclose(geometry.segment_distance(p[3:], (0.0, 0.0, 1.0, 0.0)), [3.0])
    # a point-segment: the distance to the point
    np.testing.assert_allclose(geometry.segment_distance(p[3:], (0.5, -1.0, 0.5, -1.0)), [4.0])


def test_a_person_in_the_robot_frame_and_the_robots_velocity() -> None:
    # robot at (1, 1) heading 90 deg (+y); person at (1, 3): 2 m ahead; at (0, 1): 1 m left
    r = rec([1.0], [1.0], th=math.pi / 2, people={1: (1.0, 3.0), 2: (0.0, 1.0)})
    np.testing.assert_allclose(geometry.person_in_robot_frame(r, 0), [[2.0, 0.0]], atol=1e-12)
    np.testing.assert_allclose(geometry.person_in_robot_frame(r, 1), [[0.0, 1.0]], atol=1e-12)
    # heading 60 deg at 2 m/s: (1, sqrt(3))
    r = rec([0.0], th=math.pi / 3, v=2.0)
    np.testing.assert_allclose(geometry.robot_velocity_xy(r), [[1.0, math.sqrt(3)]])


def test_waving_flags_wall_clearance_and_closest_person() -> None:
    r = rec([0.0], people={1: (3.0, 0.0), 2: (1.0, 0.0)}, waving={2})
    flags = geometry.waving_flags(r)
    assert flags.dtype == bool and flags.tolist() == [[False, True]]
    assert geometry.closest_person(r) == 1  # column of id 2, 1 m away (clearance 0.5)
    walled = rec([0.0], walls=[(-5.0, 1.0, 5.0, 1.0)])
    np.testing.assert_allclose(geometry.wall_clearance(walled), [0.75])  # 1 m - radius


GROUP = {"groups": [(1, 2)], "people": {1: (2.0, 1.0), 2: (2.0, -1.0)}}


def test_driving_between_a_pair_and_touching_the_line_counts() -> None:
    # robot x = 0, 0.5, ..., 4 along y = 0: on the line x = 2 at step 4 (touching counts)
    xs = [0.5 * k for k in range(9)]
    assert geometry.group_crossing(rec(xs, **GROUP), 2.1, 0.05) == (4, 1, 2)
    # the other way (x = 4 ... 0, heading 180 deg): on the line at step 4 too
    back = rec(xs[::-1], th=math.pi, **GROUP)
    assert geometry.group_crossing(back, 2.1, 0.05) == (4, 1, 2)
    # crossing between two steps (1.75 -> 2.25): step 4; a 2-step log (1.5 -> 2.5): step 1
    assert geometry.group_crossing(rec([0.25 + 0.5 * k for k in range(9)], **GROUP), 2.1, 0.05) == (
        4,
        1,
        2,
    )
    assert geometry.group_crossing(rec([1.5, 2.5], **GROUP), 2.1, 0.05) == (1, 1, 2)


def test_crossing_at_a_members_centre_is_on_the_segment() -> None:
    xs = [0.5 * k for k in range(9)]
    at_a = {"groups": [(1, 2)], "people": {1: (2.0, 0.0), 2: (2.0, -2.0)}}  # along = 0
    assert geometry.group_crossing(rec(xs, **at_a), 2.1, 0.05) == (4, 1, 2)
    at_b = {"groups": [(1, 2)], "people": {1: (2.0, 2.0), 2: (2.0, 0.0)}}  # along = 1
    assert geometry.group_crossing(rec(xs, **at_b), 2.1, 0.05) == (4, 1, 2)


def test_the_first_pair_crossed_is_reported() -> None:
    xs = [0.5 * k for k in range(9)]
    # pair (1, 2) from (3, 1) to (2, -1) meets y = 0 at x = 2.5 (step 5); pair (1, 3) at
    # x = 3 (step 6); pair (2, 3) lies along y = -1
    first = {"groups": [(1, 2, 3)], "people": {1: (3.0, 1.0), 2: (2.0, -1.0), 3: (3.0, -1.0)}}
    assert geometry.group_crossing(rec(xs, **first), 2.1, 0.05) == (5, 1, 2)
    # swapped: (1, 2) at x = 3 (step 6), (1, 3) at x = 2.5 (step 5)
    second = {"groups": [(1, 2, 3)], "people": {1: (3.0, 1.0), 2: (3.0, -1.0), 3: (2.0, -1.0)}}
    assert geometry.group_crossing(rec(xs, **second), 2.1, 0.05) == (5, 1, 3)
    # a tie at step 6 (both on x = 3): the first pair in the group's order
    tie = {"groups": [(1, 2, 3)], "people": {1: (3.0, 1.0), 2: (3.0, -1.0), 3: (3.0, -2.0)}}
    assert geometry.group_crossing(rec(xs, **tie), 3.0, 0.05) == (6, 1, 2)


def test_closest_person_skips_the_steps_a_person_is_absent() -> None:
    """A person missing from some steps (NaN clearance there) still counts at the others."""
    r = rec([0.0, 0.0], people={2: (3.0, 0.0)})
    r.steps[0].pedestrians.append(PedestrianStep(1, 1.0, 0.0, 0.0, 0.0, R))  # id 1 at step 0 only
    # whatever the column order, the closest is id 1: clearance 1 - 0.5 = 0.5
    # (absent, NaN, at step 1) against 3 - 0.5 = 2.5 for id 2
    ids = r.pedestrian_ids()
    assert geometry.closest_person(r) == ids.index(1)


def test_a_crossing_back_inside_the_segment_after_one_outside_it() -> None:
    """Each step's sides are compared with the step before, not with the first step. The
    pair (2, 1)-(2, -1), the robot heading 180 deg at 1 m/s along (1, 3), (3, 3), (3, 0),
    (1, 0): side = 2 (x - 2) is -2, 2, 2, -2. Step 1 crosses x = 2 at y = 3 (along = (3 - 1)
    / -2 = -1: off the segment); step 3 crosses back at (2, 0) (along 0.5), gap 2 - 0.5 = 1.5,
    across -sign(2) * (1, 0) . (-1, 0) = 1 > 0.05: step 3. Against the first step's side
    instead, steps 1 and 2 would look crossed, at y = 3 and 1.5, both off the segment."""
    r = rec([1.0, 3.0, 3.0, 1.0], [3.0, 3.0, 0.0, 0.0], th=math.pi, **GROUP)
    assert geometry.group_crossing(r, 2.1, 0.05) == (3, 1, 2)


def test_an_oblique_crossing_is_placed_where_the_step_meets_the_line() -> None:
    """The robot at 1 m/s heading atan2(2, 1) through (-1, -6), (1, -2), (3, 2), the pair
    (2, 1)-(2, -1). side = 2 (x - 2): -6, -2, 2; step 2 crosses at u = -2 / (-2 - 2) = 0.5,
    hit (1, -2) + 0.5 (2, 4) = (2, 0), along (0 - 1) / -2 = 0.5; normal (-ab_y, ab_x) / 2 =
    (1, 0), across = -sign(-2) * (1, 0) . (1, 2) / sqrt(5) = 0.447 > 0.05: step 2. Placed
    wrong (u = 8, the step walked backwards, from the first step's start, or scaled by the
    step from the start) the hit is at y = 30, -4, -4 or 2, off the segment; and the
    normal (-ab_y, ab_y) / 2 = (1, -1) gives across (1 - 2) / sqrt(5) < 0."""
    r = rec([-1.0, 1.0, 3.0], [-6.0, -2.0, 2.0], th=math.atan2(2.0, 1.0), **GROUP)
    assert geometry.group_crossing(r, 2.1, 0.05) == (2, 1, 2)
