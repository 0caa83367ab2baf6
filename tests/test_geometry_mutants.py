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
