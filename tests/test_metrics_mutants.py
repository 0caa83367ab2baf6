"""The field's metrics at their edges, on hand-built records: the cases that tell the mutants of
eval/metrics.py apart (make mutants MODULE=eval/metrics.py).

Robot and person radii 0.25 m (a clearance is the centre distance minus 0.5 m); every expected
value is worked out by hand in the comment beside it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vlm_social_nav.eval import metrics
from vlm_social_nav.eval.config import MetricsConfig
from vlm_social_nav.eval.record import EpisodeRecord, PedestrianStep, StepRecord
from vlm_social_nav.types import QueryEvent

R = 0.25


def step(t, x=0.0, y=0.0, th=0.0, v=0.0, w=0.0, peds=(), queries=()) -> StepRecord:
    """peds: (id, x, y, vx, vy[, gesturing])."""
    people = [PedestrianStep(p[0], p[1], p[2], p[3], p[4], R, *p[5:]) for p in peds]
    return StepRecord(t, x, y, th, v, w, v, w, people, queries=list(queries))


def rec(steps, dt=0.5, goal=(50.0, 0.0), expected="pass_right") -> EpisodeRecord:
    return EpisodeRecord(
        scenario="hand_built",
        seed=0,
        policy="test",
        termination="timeout",
        dt=dt,
        robot_radius=R,
        start=(0.0, 0.0),
        goal=goal,
        goal_tolerance=0.5,
        timeout=60.0,
        expected=expected,
        steps=list(steps),
    )


def line(xs, dt=0.5, t0=0.0, **kwargs) -> EpisodeRecord:
    return rec([step(t0 + k * dt, x=x) for k, x in enumerate(xs)], dt=dt, **kwargs)


# -- outcome, time and path -------------------------------------------------------------------


def test_outcome_metrics_read_the_config() -> None:
    # ends 0.75 m short of the goal: a timeout by the record's 0.5 m, success within 0.875 m
    r = line([0.0, 0.25], goal=(1.0, 0.0))
    wide = MetricsConfig(goal_tolerance=0.875)
    assert metrics.outcome(r) == "timeout" and metrics.outcome(r, wide) == "success"
    assert metrics.neither_success_nor_collision(r)
    assert not metrics.neither_success_nor_collision(r, wide)
    assert not metrics.success(r) and metrics.success(r, wide)


def test_time_to_goal_counts_from_the_first_step() -> None:
    # steps at t = 1.0, 1.5, 2.0; at the goal (x = 1.0) from step 2: 1.0 s after the start
    r = line([0.0, 0.25, 1.0], t0=1.0, goal=(1.0, 0.0))
    assert metrics.time_to_goal(r) == 1.0
    assert metrics.time_to_goal(r, MetricsConfig(goal_tolerance=0.875)) == 0.5


def test_path_length_and_ratio_edges() -> None:
    assert metrics.path_length(line([])) == 0.0
    assert metrics.path_length(line([3.0])) == 0.0
    assert metrics.path_length(line([0.0, 1.5])) == 1.5
    assert metrics.compute_metrics(line([0.0, 1.5]))["path_length"] == 1.5
    assert math.isnan(metrics.path_length_ratio(line([3.0])))
    assert metrics.path_length_ratio(line([1.0, 2.0])) == 1.0  # from x = 1: 1 m of 1 m
    assert metrics.path_length_ratio(line([0.0, 2.0, 1.0])) == 3.0  # 3 m for 1 m net
    assert math.isnan(metrics.path_length_ratio(line([0.0, 1.0, 0.0])))  # back at the start
    assert math.isnan(metrics.path_length_ratio(line([0.0, 0.01])))  # 1 cm is not more
    assert metrics.path_length_ratio(line([0.0, 0.5])) == 1.0


def turns(ths, xs) -> EpisodeRecord:
    return rec([step(0.5 * k, x=x, th=th) for k, (x, th) in enumerate(zip(xs, ths, strict=True))])


def test_heading_change_and_irregularity_by_hand() -> None:
    assert metrics.cumulative_heading_change(turns([0.5], [0.0])) == 0.0
    assert metrics.cumulative_heading_change(turns([0.0, 0.5], [0.0, 1.0])) == 0.5
    # headings 0, 0.5, 0.25 over 2 m: 0.75 rad in all, 0.25 net -> (0.75 - 0.25) / 2 = 0.25
    assert metrics.path_irregularity(turns([0.0, 0.5, 0.25], [0.0, 1.0, 2.0])) == 0.25
    # two steps, one clean turn of 0.5 rad over 1 m: 0.0; over exactly 1 cm: still defined
    assert metrics.path_irregularity(turns([0.0, 0.5], [0.0, 1.0])) == 0.0
    assert metrics.path_irregularity(turns([0.0, 0.5], [0.0, 0.01])) == 0.0
    assert math.isnan(metrics.path_irregularity(turns([0.0, 0.5], [0.0, 0.0])))


# -- people -----------------------------------------------------------------------------------


def near_far() -> EpisodeRecord:
    # clearances 1.0 (person at 1.5) and 2.0 (at 2.5), then nobody
    return rec([step(0.0, peds=[(1, 1.5, 0.0, 0, 0)]), step(0.5, peds=[(1, 2.5, 0.0, 0, 0)])])


def test_person_distances_and_space_shares() -> None:
    r = near_far()
    assert metrics.min_person_distance(r) == 1.0 and metrics.avg_person_distance(r) == 1.5
    assert math.isnan(metrics.min_person_distance(rec([])))  # no steps: NaN, no error
    # within 1.5 m: the first step of two; a step with nobody is not within
    gone = rec([*r.steps, step(1.0)])
    assert metrics.personal_space_percent(r, MetricsConfig(personal_distance=1.5)) == 50.0
    assert metrics.personal_space_percent(gone, MetricsConfig(personal_distance=1.5)) == (
        pytest.approx(100 / 3)
    )
    # a clearance of exactly the radius is not within it; one step is a whole episode
    assert metrics.intimate_space_percent(r, MetricsConfig(intimate_distance=1.0)) == 0.0
    one = rec([step(0.0, peds=[(1, 1.5, 0.0, 0, 0)])])
    assert metrics.intimate_space_percent(one, MetricsConfig(intimate_distance=1.25)) == 100.0


def test_time_to_collision_by_hand() -> None:
    ttc = metrics.time_to_collision
    h = 10.0
    r = np.array([0.5])

    def one(p, v):
        return float(ttc(np.array([p], float), np.array([v], float), r, h)[0])

    assert one((0.5, 0.0), (1.0, 0.0)) == 0.0  # touching, separating: already overlapping
    assert one((0.25, 0.0), (1.0, 0.0)) == 0.0  # overlapping and separating
    # 1 m apart closing at 1 m/s: a = 1, b = -2, c = 0.75, disc = 1: t = (2 - 1) / 2 = 0.5
    assert one((1.0, 0.0), (-1.0, 0.0)) == 0.5
    # grazing: (1, 0.5) closing along x: disc = 4 - 4 * 1 = 0, t = 1
    assert one((1.0, 0.5), (-1.0, 0.0)) == 1.0
    # (1, 0.25): c = 0.8125, disc = 0.75, t = (2 - sqrt(0.75)) / 2
    assert one((1.0, 0.25), (-1.0, 0.0)) == pytest.approx((2 - math.sqrt(0.75)) / 2)
    assert one((1.0, 0.0), (0.0, 1.0)) == h  # passing by (disc < 0)
    assert one((1.0, 0.0), (0.0, 0.0)) == h  # no relative motion


def test_min_time_to_collision_of_one_person_step() -> None:
    # the robot at 0 driving +x at 1 m/s, the person 1 m ahead standing: 0.5 s (as above)
    r = rec([step(0.0, v=1.0, peds=[(1, 1.0, 0.0, 0.0, 0.0)])])
    assert metrics.min_time_to_collision(r) == 0.5


# -- motion -----------------------------------------------------------------------------------


def speeds(ts, vs, ws=None) -> EpisodeRecord:
    ws = ws or [0.0] * len(vs)
    return rec([step(t, v=v, w=w) for t, v, w in zip(ts, vs, ws, strict=True)])


def test_mean_jerk_by_hand() -> None:
    assert math.isnan(metrics.mean_jerk(speeds([], [])))
    # v 0, 1, 0 every 0.5 s: a = 2, -2; jerk -8: mean |jerk| 8 (w is not the speed)
    assert metrics.mean_jerk(speeds([0.0, 0.5, 1.0], [0.0, 1.0, 0.0], [3.0, 0.0, 3.0])) == 8.0
    # a repeated time is skipped: t 0, 0.5, 0.5, 1, 1.5 with v 0, 1, 2, 2, 2: a = 2, -, 0, 0;
    # the only defined jerk is (0 - 0) / 0.5 = 0
    assert metrics.mean_jerk(speeds([0.0, 0.5, 0.5, 1.0, 1.5], [0.0, 1.0, 2.0, 2.0, 2.0])) == 0.0


def test_time_not_moving_edges() -> None:
    assert metrics.time_not_moving(speeds([], [])) == 0.0
    assert metrics.time_not_moving(speeds([0.0], [0.0])) == 0.5  # one period
    exact = MetricsConfig(still_speed=0.25, still_yaw_rate=0.25)
    assert metrics.time_not_moving(speeds([0.0], [0.25]), exact) == 0.0
    assert metrics.time_not_moving(speeds([0.0], [0.0], [0.25]), exact) == 0.0
    assert metrics.time_not_moving(speeds([0.0], [0.125], [0.125]), exact) == 0.5


# -- pedestrian delay -------------------------------------------------------------------------


def walker(speeds_, x_robot=0.0, pid=1, gesturing=False, y=1.0):
    """One person walking along +x at the given speeds, 1 m beside the robot (clearance 0.5)."""
    return [(pid, x_robot, y, s, 0.0, gesturing) for s in speeds_]


def delay_record(*people_per_step) -> EpisodeRecord:
    n = max(len(p) for p in people_per_step)
    steps = []
    for k in range(n):
        peds = [p[k] for p in people_per_step if k < len(p)]
        steps.append(step(0.5 * k, peds=peds))
    return rec(steps)


def test_pedestrian_delays_by_hand() -> None:
    # speeds 0, 1: free = p90 = 0.9; lost = 1 - s / 0.9 clipped: 1, 0 -> 1 step * 0.5 s
    d = metrics.pedestrian_delays(delay_record(walker([0.0, 1.0])))
    assert d == {1: 0.5}
    assert metrics.pedestrian_delay(delay_record(walker([0.0, 1.0]))) == 0.5
    # seen once at 1 m/s: free 1.0, lost 0
    assert metrics.pedestrian_delays(delay_record(walker([1.0]))) == {1: 0.0}
    # a person gesturing all along is left out; the next one still counts
    g = walker([1.0, 1.0], pid=1, gesturing=True)
    assert metrics.pedestrian_delays(delay_record(g, walker([0.0, 1.0], pid=2))) == {2: 0.5}
    # a standing person (free < min_free_speed) gets 0; the next one still counts
    standing = walker([0.0, 0.0], pid=1)
    assert metrics.pedestrian_delays(delay_record(standing, walker([0.0, 1.0], pid=2))) == {
        1: 0.0,
        2: 0.5,
    }
    # free speed exactly min_free_speed (0.5: nine steps at 0.5, one at 0) is not "slower"
    d = metrics.pedestrian_delays(
        delay_record(walker([0.5] * 9 + [0.0])), MetricsConfig(min_free_speed=0.5)
    )
    assert d == {1: 0.5}
    # faster than the free speed loses nothing (not a negative delay): speeds 0, 0, 1 ... p90
    # of (0, 0, 1) is 0.8; lost 1, 1, 0 (1 - 1.25 clipped) -> 2 steps * 0.5 s
    assert metrics.pedestrian_delays(delay_record(walker([0.0, 0.0, 1.0]))) == {1: 1.0}


def test_pedestrian_delay_edges_of_distance_and_config() -> None:
    # clearance exactly social_distance (0.5 m beside: 1 m centre distance) is not near
    r = delay_record(walker([0.0, 1.0]))
    assert metrics.pedestrian_delays(r, MetricsConfig(social_distance=0.5)) == {1: 0.0}
    assert metrics.pedestrian_delay(r, MetricsConfig(social_distance=0.5)) == 0.0
    assert math.isnan(metrics.pedestrian_delay(rec([step(0.0)])))


# -- the VLM ----------------------------------------------------------------------------------


def test_advice_latency_reads_finished_queries_only() -> None:
    queries = [
        QueryEvent(t=0.0, event="query_started", latency_s=9.0),
        QueryEvent(t=0.5, event="query_answered", latency_s=0.5),
        QueryEvent(t=1.0, event="query_failed", kind="timeout"),  # no latency
        QueryEvent(t=1.5, event="query_failed", kind="http_error", latency_s=1.5),
    ]
    r = rec([step(0.0, queries=queries)])
    assert metrics.advice_latency(r) == 1.0  # (0.5 + 1.5) / 2
    assert metrics.vlm_queries(r) == 1


def test_record_only_adapts_a_one_argument_metric() -> None:
    adapted = metrics._record_only(metrics.path_length)
    assert adapted(line([0.0, 1.5]), MetricsConfig()) == 1.5


def test_the_free_speed_is_the_90th_percentile() -> None:
    # speeds 0, 0.5, 1: p90 = 0.5 + 0.8 * 0.5 = 0.9; lost 1, 1 - 0.5 / 0.9, 0 (clipped)
    d = metrics.pedestrian_delays(delay_record(walker([0.0, 0.5, 1.0])))
    assert d[1] == pytest.approx((1.0 + (1.0 - 0.5 / 0.9)) * 0.5)
