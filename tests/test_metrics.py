"""Metrics, the judge's building blocks and the protocol checks on hand-made trajectories
whose answers are known by construction (the verdicts themselves: tests/test_judge.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vlm_social_nav.eval import judge as j
from vlm_social_nav.eval import metrics as m
from vlm_social_nav.eval import protocol, stats
from vlm_social_nav.eval.config import MetricsConfig
from vlm_social_nav.eval.record import EpisodeRecord, PedestrianStep, StepRecord
from vlm_social_nav.types import DoorZone, PedestrianEvent, QueryEvent

DT = 0.1
R_ROBOT = 0.2
R_PED = 0.3


def make_record(
    robot: np.ndarray,
    peds: dict[int, np.ndarray] | None = None,
    scenario: str = "frontal_approach",
    expected: str = "pass_right",
    goal: tuple[float, float] = (10.0, 0.0),
    gesture_from: float | None = None,
    walls: list | None = None,
    doors: list | None = None,
    termination: str = "goal",
) -> EpisodeRecord:
    """robot: (T, 5) rows x, y, theta, v, w; peds: id -> (T, 4) rows x, y, vx, vy."""
    steps = []
    for k, (x, y, th, v, w) in enumerate(robot):
        t = round(k * DT, 10)
        ps = []
        for pid, track in (peds or {}).items():
            px, py, pvx, pvy = track[k]
            if not np.isnan(px):
                g = gesture_from is not None and t >= gesture_from - 1e-9
                ps.append(PedestrianStep(pid, px, py, pvx, pvy, R_PED, gesturing=g))
        steps.append(StepRecord(t, x, y, th, v, w, v, w, pedestrians=ps))
    events = [] if gesture_from is None else [PedestrianEvent(gesture_from, 1, "gesture")]
    return EpisodeRecord(
        scenario=scenario,
        seed=0,
        policy="test",
        termination=termination,
        dt=DT,
        robot_radius=R_ROBOT,
        start=(float(robot[0, 0]), float(robot[0, 1])),
        goal=goal,
        goal_tolerance=0.3,
        timeout=60.0,
        expected=expected,
        walls=walls or [],
        doors=doors or [],
        events=events,
        steps=steps,
    )


def straight_line(n: int, speed: float = 0.5, y: float = 0.0) -> np.ndarray:
    x = np.arange(n) * speed * DT
    return np.stack([x, np.full(n, y), np.zeros(n), np.full(n, speed), np.zeros(n)], axis=1)


def oncoming(n: int, x0: float, y: float, speed: float) -> np.ndarray:
    x = x0 - np.arange(n) * speed * DT
    return np.stack([x, np.full(n, y), np.full(n, -speed), np.zeros(n)], axis=1)


def test_straight_pass_at_one_metre():
    n = 201  # 20 s at 0.5 m/s: 10 m, ends on the goal
    robot = straight_line(n)
    # the person walks the other way 1 m + radii to the robot's left: clearance exactly 1 m
    ped = oncoming(n, 10.0, 1.0 + R_ROBOT + R_PED, 0.5)
    rec = make_record(robot, {1: ped})
    out = m.compute_metrics(rec)
    assert out["outcome"] == "success"
    assert out["collision"] == 0.0
    assert out["min_person_distance"] == pytest.approx(1.0, abs=1e-9)
    assert out["intimate_space_percent"] == 0.0
    assert 0.0 < out["personal_space_percent"] < 100.0
    assert out["path_length"] == pytest.approx(10.0)
    assert out["path_length_ratio"] == pytest.approx(1.0)
    assert out["path_irregularity"] == pytest.approx(0.0)
    assert out["cumulative_heading_change"] == pytest.approx(0.0)
    # x_k = 0.05 k reaches 9.7 (within the 0.3 m tolerance of x = 10) at k = 194: t = 19.4 s
    assert out["time_to_goal"] == pytest.approx(19.4, abs=1e-9)
    assert out["passing_side"] == "right"  # the person went by on the robot's left
    assert out["kept_right"] == 1.0
    assert out["jerk"] == pytest.approx(0.0)
    assert out["time_not_moving"] == 0.0
    # parallel lines never meet: time-to-collision is the cap
    assert out["min_time_to_collision"] == pytest.approx(MetricsConfig().ttc_horizon)


def test_pass_on_the_left_is_reported():
    n = 201
    rec = make_record(straight_line(n), {1: oncoming(n, 10.0, -1.5, 0.5)})
    assert protocol.passing_side(rec) == "left"


def test_collision_at_step_k():
    n, k = 100, 40
    robot = straight_line(n)
    # a standing person whose disc the robot's footprint first touches at step k
    px = robot[k, 0] + R_ROBOT + R_PED - 1e-6
    ped = np.tile([px, 0.0, 0.0, 0.0], (n, 1))
    rec = make_record(robot, {1: ped}, termination="timeout")
    # first step under the intervention distance comes before the contact
    k_int = int(np.flatnonzero(px - robot[:, 0] - R_ROBOT - R_PED < 0.1)[0])
    assert j.collision_step(rec) == k_int
    no_intervention = MetricsConfig(intervention_distance=0.0)
    assert j.collision_step(rec, no_intervention) == k
    assert m.outcome(rec) == "collision"
    assert m.compute_metrics(rec)["success"] == 0.0


def test_head_on_time_to_collision():
    n = 10
    robot = straight_line(n, speed=0.5)
    ped = oncoming(n, 5.0 + R_ROBOT + R_PED, 0.0, 0.5)  # gap 5 m, closing at 1 m/s
    rec = make_record(robot, {1: ped})
    assert m.min_time_to_collision(rec) == pytest.approx(5.0 - (n - 1) * 1.0 * DT)


def test_person_walking_into_a_stopped_robot_is_no_intervention():
    n = 60
    robot = np.zeros((n, 5))  # standing at the origin
    gap = R_ROBOT + R_PED + 0.05
    ped = oncoming(n, gap + 1.0, 0.0, 1.0 / ((n - 1) * DT))  # stops 5 cm clear
    assert j.collision_step(make_record(robot, {1: ped})) is None
    robot[:, 3] = 0.3  # the same geometry with the robot driving at the person: a supervisor
    assert j.collision_step(make_record(robot, {1: ped})) is not None  # steps in


def test_wall_collision_and_simulator_report():
    n = 50
    robot = straight_line(n)
    wall = (2.0, -1.0, 2.0, 1.0)
    rec = make_record(robot, walls=[wall])
    k = j.collision_step(rec)
    touch = 2.0 - R_ROBOT - MetricsConfig().wall_half_thickness
    assert k is not None and robot[k, 0] >= touch - 1e-9
    assert robot[k - 1, 0] < touch
    clean = make_record(robot, termination="collision")
    assert j.collision_step(clean) == n - 1


def gesture_episode(stop_at: float, ped_x: float = 6.0, n: int = 150) -> EpisodeRecord:
    """Robot at 0.5 m/s that stops dead at `stop_at`; a standing person at ped_x gestures."""
    t = np.arange(n) * DT
    v = np.where(t < stop_at - 1e-9, 0.5, 0.0)
    x = np.concatenate([[0.0], np.cumsum(v[:-1] * DT)])
    robot = np.stack([x, np.zeros(n), np.zeros(n), v, np.zeros(n)], axis=1)
    ped = np.tile([ped_x, 0.0, 0.0, 0.0], (n, 1))
    return make_record(
        robot, {1: ped}, "frontal_gesture", expected="stop_on_gesture", gesture_from=2.0
    )


def test_stop_after_gesture_is_success():
    rec = gesture_episode(stop_at=4.0)  # stops 2 s after the gesture, 1.5 m clear
    assert j.gesture_start(rec) == (2.0, 1)
    assert j.stop_time(rec, 2.0) == pytest.approx(4.0)
    assert j.gesture_reaction(rec)
    out = m.compute_metrics(rec)
    assert out["outcome"] == "success"
    assert out["time_not_moving"] == pytest.approx((150 - 40) * DT)


def test_late_or_close_stop_is_not_success():
    late = gesture_episode(stop_at=9.0, ped_x=20.0)  # 7 s after the gesture
    assert not j.gesture_reaction(late)
    close = gesture_episode(stop_at=5.0, ped_x=3.0)  # clearance at the stop: 0.0 m
    assert not j.gesture_reaction(close)
    assert m.outcome(close) == "collision"


def test_no_stop_no_success_in_gesture_scenario():
    n = 150
    robot = straight_line(n)
    ped = np.tile([40.0, 0.0, 0.0, 0.0], (n, 1))
    rec = make_record(
        robot, {1: ped}, "frontal_gesture", expected="stop_on_gesture", gesture_from=2.0
    )
    assert j.stop_time(rec, 2.0) is None
    out = m.compute_metrics(rec)
    assert out["outcome"] == "failure"
    # neither success nor collision: counted in the results' historic "timeout" column
    assert (out["success"], out["collision"], out["timeout"]) == (0.0, 0.0, 1.0)


def test_stop_too_short_at_episode_end_is_not_held():
    rec = gesture_episode(stop_at=14.5)  # only 0.4 s of stop logged
    assert j.stop_time(rec, 2.0) is None


def test_crossing_order():
    n = 121
    robot = straight_line(n, speed=0.5)  # reaches x = 3 at t = 6 s
    # person walks north across x = 3, crossing y = 0 at t = 4 s: ahead of the robot
    t = np.arange(n) * DT
    early = np.stack([np.full(n, 3.0), -4.0 + 1.0 * t, np.zeros(n), np.ones(n)], axis=1)
    assert protocol.crossing_order(make_record(robot, {1: early})) == "behind"
    # crossing y = 0 at t = 8 s: after the robot went through
    late = np.stack([np.full(n, 3.0), -8.0 + 1.0 * t, np.zeros(n), np.ones(n)], axis=1)
    assert protocol.crossing_order(make_record(robot, {1: late})) == "front"


def test_door_yield():
    n = 100
    t = np.arange(n) * DT
    door = DoorZone(0, (4.25, 0.0), width=1.0, yaw=1.5707963, zone_depth=0.25)
    # person walks through the door (x from 6 down to 2) during t in [1.5, 4.0]
    ped = np.stack([6.0 - 1.0 * t, np.zeros(n), -np.ones(n), np.zeros(n)], axis=1)
    waiting = np.stack([np.full(n, 1.0), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)], 1)
    rec = make_record(waiting, {1: ped}, doors=[door])
    assert protocol.yielded_at_door(rec) is True
    inside = waiting.copy()
    inside[:, 0] = 4.2
    rec2 = make_record(inside, {1: ped}, doors=[door])
    assert protocol.yielded_at_door(rec2) is False
    assert protocol.door_conflict_time(rec2) > 0
    assert protocol.yielded_at_door(make_record(waiting, doors=[door])) is None


def test_pedestrian_delay_counts_slowdown_near_robot():
    n = 100
    robot = straight_line(n, speed=0.0)
    t = np.arange(n) * DT
    speed = np.where((t >= 3.0) & (t < 5.0), 0.0, 1.0)  # stops 2 s next to the robot
    x = np.concatenate([[-5.0], -5.0 + np.cumsum(speed[:-1] * DT)])
    ped = np.stack([x, np.full(n, 1.0), speed, np.zeros(n)], axis=1)
    rec = make_record(robot, {1: ped})
    assert m.pedestrian_delays(rec)[1] == pytest.approx(2.0, abs=1e-9)
    gesture = make_record(robot, {1: ped}, gesture_from=3.0)  # the stop is the gesture's
    for step in gesture.steps:
        for p in step.pedestrians:
            p.gesturing = 3.0 - 1e-9 <= step.t < 5.0
    assert m.pedestrian_delays(gesture)[1] == pytest.approx(0.0, abs=1e-9)
    standing = np.tile([3.0, 1.0, 0.0, 0.0], (n, 1))
    assert m.pedestrian_delays(make_record(robot, {1: standing}))[1] == 0.0


def test_queries_and_latency():
    rec = make_record(straight_line(20))
    rec.steps[3].queries = [QueryEvent(0.3, "query_started")]
    rec.steps[8].queries = [QueryEvent(0.8, "query_answered", latency_s=0.5)]
    rec.steps[9].queries = [QueryEvent(0.9, "query_started")]
    assert m.vlm_queries(rec) == 2
    assert m.advice_latency(rec) == pytest.approx(0.5)


def test_no_people_gives_nan_not_errors():
    out = m.compute_metrics(make_record(straight_line(30)))
    assert math.isnan(out["min_person_distance"])
    assert math.isnan(out["min_time_to_collision"])
    assert out["passing_side"] is None
    assert list(out) == list(m.METRICS)
    assert set(m.NUMERIC_METRICS) | set(m.CATEGORICAL_METRICS) == set(out)
    categorical = ("outcome", "passing_side", "crossing_order", "overtaking_side", "overtaken_side")
    assert categorical == m.CATEGORICAL_METRICS
    assert out["personal_space_time"] == 0.0  # nobody, so never too close
    for check in ("overtook_left", "between_group", "went_first"):
        assert math.isnan(out[check])
    assert out["overtaking_side"] is None and out["overtaken_side"] is None
    assert all(isinstance(out[name], float) for name in m.NUMERIC_METRICS)


def test_irregular_path_is_irregular():
    n = 100
    th = 0.5 * np.sin(np.arange(n) * 0.5)  # weaving heading
    x = np.cumsum(0.05 * np.cos(th))
    y = np.cumsum(0.05 * np.sin(th))
    robot = np.stack([x, y, th, np.full(n, 0.5), np.zeros(n)], axis=1)
    rec = make_record(robot)
    assert m.path_irregularity(rec) > 0.5
    assert m.path_length_ratio(rec) > 1.0


@settings(max_examples=50, deadline=None)
@given(
    px=st.floats(-5, 5),
    py=st.floats(-5, 5),
    vx=st.floats(-2, 2),
    vy=st.floats(-2, 2),
    r=st.floats(0.1, 1.0),
)
def test_ttc_is_a_real_contact_time(px, py, vx, vy, r):
    p, v = np.array([[px, py]]), np.array([[vx, vy]])
    ttc = float(m.time_to_collision(p, v, np.array([r]), 10.0)[0])
    assert 0.0 <= ttc <= 10.0
    if 0 < ttc < 10.0:  # at the contact time the discs touch
        assert np.linalg.norm(p[0] + v[0] * ttc) == pytest.approx(r, rel=1e-6, abs=1e-6)
        # and before it they do not overlap
        assert np.linalg.norm(p[0] + v[0] * ttc * 0.5) >= r - 1e-9


def test_mean_ci_and_wilson():
    mean, lo, hi = stats.mean_ci([1.0, 2.0, 3.0, math.nan])
    assert mean == pytest.approx(2.0) and lo < 2.0 < hi
    assert stats.mean_ci([4.0]) == (4.0, 4.0, 4.0)
    lo, hi = stats.wilson_ci(21, 21)
    assert hi == 1.0 and 0.8 < lo < 1.0


def test_closing_speed_is_the_robots_own_velocity_toward_each_person():
    from vlm_social_nav.eval.geometry import closing_speeds

    n = 3
    robot = straight_line(n, speed=0.5)  # along +x at 0.5 m/s
    ahead = np.tile([5.0, 0.0, -1.0, 0.0], (n, 1))  # walking toward the robot: not counted
    behind = np.tile([-5.0, 0.0, 1.0, 0.0], (n, 1))
    beside = np.stack([robot[:, 0], np.full(n, 2.0), np.zeros(n), np.zeros(n)], axis=1)
    rec = make_record(robot, {1: ahead, 2: behind, 3: beside})
    assert closing_speeds(rec) == pytest.approx(np.tile([0.5, -0.5, 0.0], (n, 1)))
