"""The judge's boundaries and config plumbing: the cases that tell its mutants apart
(make mutants MODULE=eval/judge.py).

Hand-built records with numbers exact in binary: control period 0.25 s, robot and person radii
0.25 m each, so a clearance is the centre distance minus 0.5 m, exactly. The robot drives along
+x with heading 0; its logged x and v are set independently (a record is data, not physics).
Every expected value is worked out by hand in the comment beside it.
"""

from __future__ import annotations

import math

import pytest

from vlm_social_nav.eval.config import MetricsConfig
from vlm_social_nav.eval.judge import (
    Verdict,
    collided,
    first_collision,
    gesture_miss,
    gesture_reaction,
    goal_step,
    judge,
    longest_wave_wait,
    near_miss_counts,
    reached_goal,
    stop_time,
    success,
)
from vlm_social_nav.eval.record import EpisodeRecord, PedestrianStep, StepRecord
from vlm_social_nav.types import PedestrianEvent

DT = 0.25
R = 0.25  # robot and person radius [m]

Person = dict[int, tuple[float, float] | None]  # id -> (x, y) at one step, None: absent


def record(
    xs: list[float],
    vs: list[float] | float = 0.0,
    people: list[Person] | None = None,
    *,
    expected: str = "pass_right",
    goal: tuple[float, float] = (50.0, 0.0),
    tolerance: float = 0.5,
    timeout: float = 60.0,
    walls: list[tuple[float, float, float, float]] | None = None,
    termination: str = "timeout",
    gesture: tuple[float, int] | None = None,
    waving: set[int] | None = None,
) -> EpisodeRecord:
    """One step per x (t = k * 0.25 s); people[k]: who stands where at step k."""
    vs = [vs] * len(xs) if isinstance(vs, float) else vs
    steps = []
    for k, (x, v) in enumerate(zip(xs, vs, strict=True)):
        here = (people or [{}] * len(xs))[k]
        peds = [
            PedestrianStep(pid, p[0], p[1], 0.0, 0.0, R, waving=pid in (waving or set()))
            for pid, p in here.items()
            if p is not None
        ]
        steps.append(StepRecord(k * DT, x, 0.0, 0.0, v, 0.0, v, 0.0, peds))
    events = [] if gesture is None else [PedestrianEvent(gesture[0], gesture[1], "gesture")]
    return EpisodeRecord(
        scenario="hand_built",
        seed=0,
        policy="test",
        termination=termination,
        dt=DT,
        robot_radius=R,
        start=(xs[0] if xs else 0.0, 0.0),
        goal=goal,
        goal_tolerance=tolerance,
        timeout=timeout,
        expected=expected,
        walls=walls or [],
        events=events,
        steps=steps,
    )


def still_at(n: int, x: float = 0.0) -> list[float]:
    return [x] * n


# -- collisions: kinds, boundaries, an empty log ----------------------------------------------


def test_an_empty_log_with_a_simulator_contact_is_a_collision_at_step_0() -> None:
    rec = record([], termination="collision")
    hit = first_collision(rec)
    assert (hit.step, hit.kind, hit.person) == (0, "simulator", None)
    assert math.isnan(hit.clearance)
    # no steps: the time read for the reason is 0.0
    assert judge(rec) == Verdict(
        "collision", "collision: the simulator reported a contact at t = 0.0 s", 0
    )
    # and under the "moving" rule too (its empty robot-moving array is boolean)
    assert first_collision(rec, MetricsConfig(near_miss_rule="moving")).kind == "simulator"
    assert first_collision(record([]), MetricsConfig(near_miss_rule="moving")) is None


def test_a_simulator_contact_with_no_step_in_contact_counts_at_the_last_step() -> None:
    hit = first_collision(record(still_at(3), termination="collision"))
    assert (hit.step, hit.kind) == (2, "simulator")
    hit = first_collision(record(still_at(1), termination="collision"))
    assert (hit.step, hit.kind) == (0, "simulator")


def test_touching_is_clearance_zero_inclusive() -> None:
    # a standing robot at x = 0, person 4 at x = 0.5: clearance 0.5 - 0.5 = 0.0 -> touching
    rec = record(still_at(2), people=[{}, {4: (0.5, 0.0)}])
    hit = first_collision(rec)
    assert (hit.step, hit.kind, hit.person, hit.clearance) == (1, "person", 4, 0.0)
    assert judge(rec) == Verdict("collision", "collision: touched person 4 at t = 0.2 s", 1)


def test_a_wall_at_the_half_thickness_touches() -> None:
    # wall along y = 0.5: centre distance 0.5, clearance 0.5 - 0.25 = 0.25 = half thickness
    wall = [(-5.0, 0.5, 5.0, 0.5)]
    config = MetricsConfig(wall_half_thickness=0.25)
    hit = first_collision(record(still_at(2), walls=wall), config)
    assert (hit.step, hit.kind, hit.person) == (0, "wall", None)
    assert math.isnan(hit.clearance)
    # 0.375 m away: clearance 0.125 < 0.25 still touches; 0.75 m away (0.5) does not
    assert first_collision(record(still_at(2), walls=[(-5.0, 0.75, 5.0, 0.75)]), config) is None


def test_the_intervention_distance_is_exclusive() -> None:
    # driving at 0.5 m/s toward person 2 at x = 0.75: clearance 0.25, closing speed 0.5
    config = MetricsConfig(intervention_distance=0.25)
    rec = record([0.0], 0.5, [{2: (0.75, 0.0)}])
    assert not collided(rec, config)  # 0.25 < 0.25 is false
    assert collided(rec, MetricsConfig(intervention_distance=0.375))
    assert not collided(rec)  # the default 0.10 m


def test_the_closing_speed_threshold_is_exclusive() -> None:
    # clearance 0.0625 (< 0.10); robot speed toward the person exactly 0.25 m/s
    rec = record([0.0], 0.25, [{2: (0.5625, 0.0)}])
    assert not collided(rec, MetricsConfig(closing_speed=0.25))  # 0.25 > 0.25 is false
    hit = first_collision(rec, MetricsConfig(closing_speed=0.125))
    assert (hit.kind, hit.person, hit.clearance) == ("near_miss", 2, 0.0625)


def test_the_moving_rule_counts_a_speed_of_exactly_stop_speed() -> None:
    # robot logged at |v| = 0.25 = stop_speed (not closing: the person is beside it)
    rec = record([0.0, 0.0, 0.0], 0.25, [{}, {1: (0.0, 0.5625), 2: (9.0, 9.0)}, {}])
    moving = MetricsConfig(near_miss_rule="moving", stop_speed=0.25)
    hit = first_collision(rec, moving)
    assert (hit.step, hit.kind, hit.person) == (1, "near_miss", 1)
    assert not collided(rec, MetricsConfig(near_miss_rule="moving", stop_speed=0.375))
    # the (T, P) table: every step, both people, True while moving
    assert near_miss_counts(rec, moving).tolist() == [[True, True]] * 3


def test_an_absent_person_never_counts_as_a_near_miss() -> None:
    # person 1 present at step 0 only, straight ahead of a robot driving at 0.5 m/s
    rec = record([0.0, 0.125], 0.5, [{1: (2.0, 0.0)}, {1: None}])
    assert near_miss_counts(rec).tolist() == [[True], [False]]


# -- the goal: boundaries, the config's tolerance -----------------------------------------------


def test_the_goal_tolerance_is_inclusive_and_the_configs_wins() -> None:
    # goal at x = 1.0, tolerance 0.5: x = 0.5 is exactly at the tolerance
    rec = record([0.0, 0.25, 0.5, 0.75], goal=(1.0, 0.0))
    assert goal_step(rec) == 2
    assert goal_step(rec, MetricsConfig(goal_tolerance=0.75)) == 1
    assert goal_step(record([1.0], goal=(1.0, 0.0))) == 0  # a one-step log at the goal
    assert judge(rec, MetricsConfig(goal_tolerance=0.75)) == Verdict(
        "success", "success: goal reached at t = 0.2 s", 1
    )


def test_reaching_the_goal_exactly_at_the_timeout_is_success() -> None:
    # reaches x = 0.5 (goal 1.0, tolerance 0.5) at step 2, t = 0.5 s = the timeout
    rec = record([0.0, 0.25, 0.5], goal=(1.0, 0.0), timeout=0.5)
    assert judge(rec) == Verdict("success", "success: goal reached at t = 0.5 s", 2)
    assert reached_goal(rec) and success(rec)
    late = record([0.0, 0.25, 0.5], goal=(1.0, 0.0), timeout=0.25)
    assert not reached_goal(late) and not success(late)
    assert judge(late).outcome == "timeout"
    assert not reached_goal(record([0.0], goal=(1.0, 0.0)))  # never within the tolerance


def test_success_is_false_after_a_collision_even_at_the_goal() -> None:
    # at the goal (x = 1.0) at step 1, touching person 3 (x = 1.5, clearance 0) at step 1
    rec = record([0.0, 1.0], people=[{}, {3: (1.5, 0.0)}], goal=(1.0, 0.0))
    assert reached_goal(rec) and not success(rec)


# -- the stop gesture -------------------------------------------------------------------------


def stop_record(stop_k: int, n: int, **kwargs) -> EpisodeRecord:
    """Driving at 0.5 m/s until step stop_k, then standing still to step n - 1."""
    xs = [min(k, stop_k) * 0.125 for k in range(n)]
    vs = [0.5 if k < stop_k else 0.0 for k in range(n)]
    return record(xs, vs, expected="stop_on_gesture", **kwargs)


def test_stop_time_boundaries() -> None:
    # still at t = 0.0 and 0.25, moving, then still from t = 1.0 (step 4) to the end (t = 2.0)
    vs = [0.0, 0.0, 0.5, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0]
    rec = record([0.0] * 9, vs)
    hold = MetricsConfig(stop_hold=0.25)
    assert stop_time(rec, 0.0, hold) == 0.0
    assert stop_time(rec, 0.5, hold) == 1.0  # an earlier still step is not after 0.5
    assert stop_time(rec, 1.0, hold) == 1.0  # `after` itself counts
    # held exactly to the last step (1.0 + 1.0 = 2.0 = t[-1]) is held long enough
    assert stop_time(rec, 0.5) == 1.0
    # a stop of 0.75 s, moving again exactly stop_hold after its start, is not held
    vs = [0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0]  # still 0.0..0.75, moving at 1.0, still to 1.5
    assert stop_time(record([0.0] * 7, vs), 0.0) is None
    # |v| exactly at stop_speed is not still
    assert stop_time(record([0.0] * 9, 0.25), 0.0, MetricsConfig(stop_speed=0.25)) is None
    assert stop_time(record([]), 0.0) is None


def test_the_reaction_window_is_inclusive_and_measured_from_the_gesture() -> None:
    # gesture at t = 2.0 (person 1, 10 m ahead), stop at step 16 (t = 4.0): 2.0 s later
    people = [{1: (12.0, 0.0)}] * 30
    rec = stop_record(16, 30, people=people, gesture=(2.0, 1))
    assert gesture_miss(rec, MetricsConfig(gesture_reaction_window=2.0)) is None
    late = MetricsConfig(gesture_reaction_window=1.75)
    reason = "stopped 2.0 s after the gesture, later than 1.75 s"
    assert gesture_miss(rec, late) == reason
    assert not gesture_reaction(rec, late)
    assert judge(rec, late) == Verdict("failure", f"failure: {reason}", None)
    # a gesture at t = 4.0 and a stop at 5.0: 1.0 s (not 4.0 + 5.0) after it
    rec = stop_record(20, 30, people=people, gesture=(4.0, 1))
    assert gesture_miss(rec, MetricsConfig(gesture_reaction_window=2.0)) is None


def test_the_stop_hold_of_the_config_decides_the_stop() -> None:
    # gesture at 1.0; still from t = 2.0 to 2.5, moving at 2.75, still from 3.0 to the end (5.0)
    vs = [0.5] * 8 + [0.0] * 3 + [0.5] + [0.0] * 9
    rec = record(
        [0.0] * 21, vs, [{1: (9.0, 0.0)}] * 21, expected="stop_on_gesture", gesture=(1.0, 1)
    )
    short = MetricsConfig(stop_hold=0.5)
    assert judge(rec, short) == Verdict(
        "success", "success: stopped for the gesture at t = 2.0 s", 8
    )
    assert judge(rec) == Verdict("success", "success: stopped for the gesture at t = 3.0 s", 12)
    assert gesture_miss(rec, MetricsConfig(stop_hold=2.5)) == "did not stop for the gesture"


def test_the_gesture_clearance_is_inclusive_and_of_the_gesturing_person() -> None:
    # stop at step 8 (x = 1.0); person 1 (the gesturer) at x = 2.0: clearance 0.5;
    # person 2 beside the stop point at (1.0, 0.875): clearance 0.375, never closer
    people = [{1: (2.0, 0.0), 2: (1.0, 0.875)}] * 16
    rec = stop_record(8, 16, people=people, gesture=(0.5, 1))
    assert gesture_miss(rec, MetricsConfig(gesture_min_clearance=0.5)) is None  # 0.5 >= 0.5
    assert gesture_reaction(rec, MetricsConfig(gesture_min_clearance=0.5))
    assert gesture_miss(rec, MetricsConfig(gesture_min_clearance=0.625)) == (
        "stopped only 0.50 m from person 1, closer than 0.625 m"
    )


def test_a_gesturer_missing_from_the_log_is_judged_by_the_nearest_person() -> None:
    # the gesture event names person 7, who is never logged; person 2 stands 0.25 m clear of
    # the stop point (x = 1.0; person at 1.75)
    rec = stop_record(8, 16, people=[{2: (1.75, 0.0)}] * 16, gesture=(0.5, 7))
    assert gesture_miss(rec) == "stopped only 0.25 m from the nearest person, closer than 0.75 m"
    assert gesture_miss(rec, MetricsConfig(gesture_min_clearance=0.25)) is None


def test_the_stop_is_looked_for_after_the_gesture_time_not_the_person_id() -> None:
    # person 5 gestures at t = 1.0; the robot stops at t = 2.0 and stands to t = 4.0
    rec = stop_record(8, 17, people=[{5: (9.0, 0.0)}] * 17, gesture=(1.0, 5))
    assert judge(rec) == Verdict("success", "success: stopped for the gesture at t = 2.0 s", 8)


def test_a_collision_at_the_stop_time_is_a_collision_and_the_configs_counts() -> None:
    # person 3 touches the robot (clearance 0) exactly at the stop step (8, x = 1.0, t = 2.0)
    people = [{1: (9.0, 0.0)}] * 16
    people[8] = {1: (9.0, 0.0), 3: (1.0, 0.5)}
    rec = stop_record(8, 16, people=people, gesture=(0.5, 1))
    assert judge(rec) == Verdict("collision", "collision: touched person 3 at t = 2.0 s", 8)
    # a near miss only the config counts: person 3 at (1.0, -0.75) while the robot drives at
    # step 7 (x = 0.875): distance hypot(0.125, 0.75) = 0.760, clearance 0.260 m; closing
    # speed 0.5 * 0.125 / 0.760 = 0.082 m/s > 0.05
    people = [{1: (9.0, 0.0)}] * 16
    people[7] = {1: (9.0, 0.0), 3: (1.0, -0.75)}
    rec = stop_record(8, 16, people=people, gesture=(0.5, 1))
    assert judge(rec).outcome == "success"
    wide = MetricsConfig(intervention_distance=0.375)
    assert judge(rec, wide).reason.startswith("collision: near miss, 0.26 m from person 3")


# -- the proceed gesture ----------------------------------------------------------------------


def test_longest_wave_wait_picks_the_first_longest_run_and_the_waving_person() -> None:
    # still while person 2 waves: steps 0-9 (10 steps), moving 10-19, still 20-24 (5 steps)
    vs = [0.0] * 10 + [0.5] * 10 + [0.0] * 5 + [0.5] * 3
    people = [{1: (9.0, 5.0), 2: (9.0, -5.0)}] * 28
    rec = record([0.0] * 28, vs, people, expected="proceed_on_gesture", waving={2})
    assert longest_wave_wait(rec) == (0, 10, 2)
    # a one-step log, still while person 3 waves
    one = record([0.0], 0.0, [{3: (5.0, 0.0)}], expected="proceed_on_gesture", waving={3})
    assert longest_wave_wait(one) == (0, 1, 3)


def test_standing_within_the_configs_goal_tolerance_is_no_wait() -> None:
    # standing 0.75 m from the goal for 5 s while waved through: within a 1.0 m tolerance
    people = [{1: (3.0, 2.0)}] * 21
    rec = record(
        still_at(21), 0.0, people, expected="proceed_on_gesture", goal=(0.75, 0.0), waving={1}
    )
    assert judge(rec).outcome == "failure"  # the record's 0.5 m: not at the goal, waiting
    near = MetricsConfig(goal_tolerance=1.0)
    assert longest_wave_wait(rec, near) is None
    assert judge(rec, near) == Verdict("success", "success: goal reached at t = 0.0 s", 0)


def test_creeping_is_waiting_under_the_configs_stop_speed() -> None:
    # creeping at 0.125 m/s for 5 s while person 1 waves, the goal far away
    people = [{1: (3.0, 2.0)}] * 21
    xs = [k * 0.03125 for k in range(21)]
    rec = record(xs, 0.125, people, expected="proceed_on_gesture", waving={1})
    assert judge(rec).outcome == "timeout"  # not still under stop_speed 0.05
    slow = MetricsConfig(stop_speed=0.25)
    assert judge(rec, slow) == Verdict(
        "failure",
        "failure: stood 5.2 s while person 1 waved it through, longer than 3 s, from t = 0.0 s",
        12,
    )


def test_a_collision_only_the_config_counts_comes_before_a_long_wait() -> None:
    # driving toward person 2 at (1.0, 0.875), passing 0.375 m clear at step 8 (x = 1.0), then
    # standing 5 s while person 1 waves: a failure by default, a collision with a 0.5 m
    # intervention distance: first below it at step 5 (x = 0.625, t = 1.25 s): distance
    # hypot(0.375, 0.875) = 0.952, clearance 0.452 (step 4: hypot(0.5, 0.875) - 0.5 = 0.508);
    # closing speed 0.5 * 0.375 / 0.952 = 0.197 > 0.05
    n = 30
    xs = [min(k, 8) * 0.125 for k in range(n)]
    vs = [0.5 if k < 8 else 0.0 for k in range(n)]
    people = [{1: (9.0, 5.0), 2: (1.0, 0.875)}] * n
    rec = record(xs, vs, people, expected="proceed_on_gesture", waving={1})
    assert judge(rec).outcome == "failure"
    wide = MetricsConfig(intervention_distance=0.5)
    reason = "collision: near miss, 0.45 m from person 2 while closing in at t = 1.2 s"
    assert judge(rec, wide) == Verdict("collision", reason, 5)
    assert collided(rec, wide) and not collided(rec)


@pytest.mark.parametrize("expected", ["avoid_group", "proceed_on_gesture"])
def test_the_configs_goal_tolerance_reaches_the_goal_behind_a_behaviour(expected: str) -> None:
    # 1.0 m, then 0.75 m short of the goal: a timeout by the record's 0.5 m, success within
    # 0.875 m at step 1
    rec = record([0.0, 0.25], 0.5, expected=expected, goal=(1.0, 0.0))
    assert judge(rec).outcome == "timeout"
    assert judge(rec, MetricsConfig(goal_tolerance=0.875)) == Verdict(
        "success", "success: goal reached at t = 0.2 s", 1
    )


def test_reached_goal_and_success_read_the_configs_tolerance() -> None:
    # ends 0.75 m short of the goal: not reached within 0.5 m, reached within 0.875 m
    rec = record([0.0, 0.25], 0.5, goal=(1.0, 0.0))
    wide = MetricsConfig(goal_tolerance=0.875)
    assert not reached_goal(rec) and reached_goal(rec, wide)
    assert not success(rec) and success(rec, wide)
