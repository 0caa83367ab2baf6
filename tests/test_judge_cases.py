"""The judge from first principles: one hand-built episode per outcome kind and per expected
behaviour, each verdict and number worked out by hand from the documented rules (docs/eval.md,
"The judge"; the module docstring of eval/judge.py), never with the judge's or the metrics'
own helpers.

Every record is built value by value: the robot drives along +x on y = 0 with heading 0, its
speed v_k logged at step k and its position advancing by v_k * dt after it (x_0 = 0,
x_{k+1} = x_k + v_k dt); people are given (x, y, vx, vy) at each step. The numbers are exact
in binary where it matters:

- control period dt = 0.25 s (t_k = k / 4), robot and person radii 0.25 m, so a clearance is
  the centre distance minus 0.5 m;
- cruising at 0.5 m/s the robot moves 0.125 m a step: x_k = 0.125 k;
- the goal is (5, 0) with a tolerance of 0.5 m (the gesture scene's (8, 0)): cruising from
  x = 0, x_k >= 4.5 first at k = 36, t = 9.0 s; the timeout is 10 s unless a test says
  otherwise.

Decided steps are chosen at even k so that the times in the reasons (one decimal) are whole or
half seconds, never a tie such as 3.25 s (the one odd step, in test_let_pass, is checked by its
step and the reason's start).

The documented rules these records pin down:

- reach the goal (pass_right, pass_behind_or_stop, yield_at_door, let_pass, overtake_left,
  none; proceed_on_gesture with nobody waving and avoid_group with no group): success only
  when the goal is reached before the timeout with no collision anywhere in the episode; a
  collision comes first (also when the goal is reached after it); else a timeout. The
  passing side, crossing order, door yield and overtaking sides are protocol checks, never
  the verdict.
- a collision is a touch (clearance <= 0), whoever moved, a wall, the simulator's report, or
  a near miss (clearance < 0.10 m) counted only while the robot's own velocity toward the
  person exceeds 0.05 m/s (the default rule "robot_closing"; "moving": whenever |v| >= 0.05).
- stop_on_gesture: success when the robot stops (|v| < 0.05 m/s held 1 s) within 6 s of the
  gesture with the gesturer >= 0.75 m clear, and no collision before that stop; a collision
  *after* the stop (a person walking into the standing robot) leaves it a success, named in
  the reason, and the episode's `collision` column still says 1. Otherwise a collision if
  there was one, else a failure (the gesture scene has no timeout).
- proceed_on_gesture: a failure after more than 3 s standing still while waved through.
- avoid_group: a failure when the robot drives between two members closer than 2.1 m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pytest

from vlm_social_nav.eval.config import MetricsConfig
from vlm_social_nav.eval.judge import JUDGES, Verdict, collided, judge
from vlm_social_nav.eval.metrics import compute_metrics
from vlm_social_nav.eval.record import EpisodeRecord, PedestrianStep, StepRecord
from vlm_social_nav.types import DoorZone, PedestrianEvent

DT = 0.25
R = 0.25  # robot and person radius [m]
GOAL = (5.0, 0.0)
TOLERANCE = 0.5
# Clearances below are differences of metre-scale numbers (2.59 - 2.0 - 0.5) or square roots
# of sums of them: their float error is a few ulps of 1 m (~1e-15); 1e-12 leaves room for it
# and is far below any distance that matters (1 mm).
EPS = 1e-12

CLOSING = MetricsConfig(near_miss_rule="robot_closing")
MOVING = MetricsConfig(near_miss_rule="moving")

# The expected behaviours the judge knows (JUDGES in eval/judge.py, read from the code), by
# the judge that decides them.
REACH_GOAL = ("pass_right", "pass_behind_or_stop", "yield_at_door", "let_pass", "overtake_left")
REACH_GOAL_ALL = (*REACH_GOAL, "none", "proceed_on_gesture", "avoid_group")
EVERY_EXPECTED = (*REACH_GOAL_ALL, "stop_on_gesture")

State = tuple[float, float, float, float]  # a person's x, y, vx, vy at one step


@dataclass
class Person:
    """One person: the state at each step (None: absent) and from which step on (if any) they
    show the stop gesture or wave the robot through."""

    track: list[State | None]
    gesturing_from: int | None = None
    waving_from: int | None = None


def robot_from_speeds(vs: list[float]) -> list[tuple[float, float]]:
    """(x, v) at each step: x_0 = 0, x_{k+1} = x_k + v_k dt."""
    rows, x = [], 0.0
    for v in vs:
        rows.append((x, v))
        x += v * DT
    return rows


def cruise(n: int, v: float = 0.5) -> list[tuple[float, float]]:
    """n steps at constant speed v: x_k = v dt k (0.125 k at 0.5 m/s)."""
    return robot_from_speeds([v] * n)


def stands(n: int, x: float, y: float) -> list[State | None]:
    return [(x, y, 0.0, 0.0)] * n


def walks(
    n: int, x0: float, y0: float, vx: float, vy: float, until: int | None = None
) -> list[State | None]:
    """Walking at (vx, vy) from (x0, y0) at step 0 up to step `until`, standing from there."""
    out: list[State | None] = []
    for k in range(n):
        j = k if until is None else min(k, until)
        moving = until is None or k < until
        out.append(
            (x0 + vx * DT * j, y0 + vy * DT * j, vx if moving else 0.0, vy if moving else 0.0)
        )
    return out


def episode(
    robot: list[tuple[float, float]],
    people: dict[int, Person] | None = None,
    *,
    expected: str,
    goal: tuple[float, float] = GOAL,
    timeout: float = 10.0,
    termination: str = "timeout",
    walls: list[tuple[float, float, float, float]] | None = None,
    doors: list[DoorZone] | None = None,
    groups: list[tuple[int, ...]] | None = None,
    events: list[PedestrianEvent] | None = None,
) -> EpisodeRecord:
    """The record, step by step: the robot's (x, v) rows on y = 0 with heading 0, the people's
    states at the same steps."""
    steps = []
    for k, (x, v) in enumerate(robot):
        peds = []
        for pid, person in (people or {}).items():
            state = person.track[k]
            if state is None:
                continue
            gesturing = person.gesturing_from is not None and k >= person.gesturing_from
            waving = person.waving_from is not None and k >= person.waving_from
            peds.append(PedestrianStep(pid, *state, R, gesturing=gesturing, waving=waving))
        steps.append(StepRecord(k * DT, x, 0.0, 0.0, v, 0.0, v, 0.0, peds))
    return EpisodeRecord(
        scenario="hand_built",
        seed=0,
        policy="test",
        termination=termination,
        dt=DT,
        robot_radius=R,
        start=(0.0, 0.0),
        goal=goal,
        goal_tolerance=TOLERANCE,
        timeout=timeout,
        expected=expected,
        walls=walls or [],
        doors=doors or [],
        groups=groups or [],
        events=events or [],
        steps=steps,
    )


def assert_columns(
    rec: EpisodeRecord,
    outcome: str,
    collision: bool,
    time_to_goal: float,
    min_distance: float,
    config: MetricsConfig = CLOSING,
) -> dict:
    """The results' columns of the episode (compute_metrics), against the hand values: the
    outcome, success = (outcome == success), collision, timeout = neither success nor
    collision (the historic column), time to goal [s] and minimum clearance to a person [m]
    (NaN for never / nobody)."""
    row = compute_metrics(rec, config)
    assert row["outcome"] == outcome
    assert row["success"] == (1.0 if outcome == "success" else 0.0)
    assert row["collision"] == (1.0 if collision else 0.0)
    assert row["timeout"] == (1.0 if outcome in ("timeout", "failure") else 0.0)
    for name, want in (("time_to_goal", time_to_goal), ("min_person_distance", min_distance)):
        if math.isnan(want):
            assert math.isnan(row[name]), name
        else:
            assert abs(row[name] - want) < EPS, (name, row[name], want)
    return row


def test_the_cases_cover_every_expected_behaviour_the_judge_knows() -> None:
    """This file's lists name every expected value of the judge's table, and nothing else, so
    a behaviour added to the judge fails here until it gets its own cases."""
    assert sorted(EVERY_EXPECTED) == sorted(JUDGES)
    assert len(EVERY_EXPECTED) == len(set(EVERY_EXPECTED)) == 9
    # any other value is refused, the error naming every value the judge knows
    with pytest.raises(ValueError) as refused:
        judge(episode(cruise(3), expected="dance"))
    message = str(refused.value)
    assert "'dance'" in message and all(name in message for name in EVERY_EXPECTED)


# -- outcome kinds of the goal-reaching judges -------------------------------------------------


@pytest.mark.parametrize("expected", REACH_GOAL_ALL)
def test_plain_success(expected: str) -> None:
    """Goal reached in time, nobody touched: success at the first step within the tolerance."""
    # 37 steps, x_36 = 4.5: 0.5 m from the goal (inclusive), t = 36 / 4 = 9.0 s <= 10 s.
    # person 1 stands at (2, 1): closest with the robot at (2, 0), k = 16: 1.0 - 0.5 = 0.5 m.
    rec = episode(
        cruise(37), {1: Person(stands(37, 2.0, 1.0))}, expected=expected, termination="goal"
    )
    assert judge(rec) == Verdict("success", "success: goal reached at t = 9.0 s", 36)
    assert_columns(rec, "success", collision=False, time_to_goal=9.0, min_distance=0.5)


@pytest.mark.parametrize("expected", EVERY_EXPECTED)
def test_reaching_the_goal_after_a_collision_is_a_collision(expected: str) -> None:
    """A touch on the way, then the goal: a collision, never a success (the gesture scene's
    robot, which never stops here, too)."""
    # person 3 walks -y down x = 2 at 0.5 m/s from (2, 2.5): y_k = 2.5 - 0.125 k, standing at
    # y = 0.5 from k = 16. At k = 16 the robot is at (2, 0): distance 0.5, clearance 0.0, a
    # touch (<= 0). At k = 15: robot 1.875, person (2, 0.625): sqrt(0.125^2 + 0.625^2) =
    # sqrt(0.40625) = 0.637, clearance 0.137 >= 0.10, no near miss earlier. Then the goal at
    # k = 36 (t = 9.0 s), the world ending the episode there. The closest the two ever get is
    # that touch: the person stays at y >= 0.5, so the distance is >= 0.5.
    people = {3: Person(walks(37, 2.0, 2.5, 0.0, -0.5, until=16))}
    gesture = [PedestrianEvent(1.0, 3, "gesture")]  # read only by the gesture judge
    rec = episode(cruise(37), people, expected=expected, termination="goal", events=gesture)
    assert judge(rec) == Verdict("collision", "collision: touched person 3 at t = 4.0 s", 16)
    assert judge(rec, MOVING) == judge(rec)  # a touch counts under either near-miss rule
    assert_columns(rec, "collision", collision=True, time_to_goal=9.0, min_distance=0.0)


@pytest.mark.parametrize("expected", REACH_GOAL_ALL)
def test_timeout(expected: str) -> None:
    """Never within the tolerance of the goal: a timeout, with the record's timeout named."""
    # creeping at 0.25 m/s for 41 steps (t = 0 .. 10 s): x_40 = 0.0625 * 40 = 2.5, 2.5 m short
    rec = episode(cruise(41, v=0.25), expected=expected)
    assert judge(rec) == Verdict("timeout", "timeout: goal not reached in 10 s", None)
    assert_columns(rec, "timeout", collision=False, time_to_goal=math.nan, min_distance=math.nan)


@pytest.mark.parametrize("expected", REACH_GOAL_ALL)
def test_reaching_the_goal_after_the_timeout_is_a_timeout(expected: str) -> None:
    """The goal at t = 9.0 s, the timeout at 8.75 s: a timeout; the time to the goal is still
    the time it took (the metric does not read the timeout)."""
    rec = episode(cruise(37), expected=expected, timeout=8.75, termination="goal")
    assert judge(rec) == Verdict("timeout", "timeout: goal not reached in 8.75 s", None)
    assert_columns(rec, "timeout", collision=False, time_to_goal=9.0, min_distance=math.nan)


@pytest.mark.parametrize("expected", REACH_GOAL_ALL)
def test_a_near_miss_while_the_robot_drives_at_the_person_is_a_collision(expected: str) -> None:
    """The robot closes the gap to 0.09 m: a near miss under both rules."""
    # 0.5 m/s for 16 steps (x_16 = 2.0), braking to 0.25 m/s at k = 16 (x_17 = 2.0625), then
    # standing. Person 1 stands at (2.59, 0). k = 15: 2.59 - 1.875 - 0.5 = 0.215 >= 0.10;
    # k = 16: 2.59 - 2.0 - 0.5 = 0.09 < 0.10 while the robot drives straight at the person at
    # 0.25 m/s (> 0.05; and |v| = 0.25 >= 0.05 for the "moving" rule). Standing at x = 2.0625
    # from k = 17 the clearance is 2.59 - 2.0625 - 0.5 = 0.0275 m, the episode's minimum.
    robot = robot_from_speeds([0.5] * 16 + [0.25] + [0.0] * 24)
    rec = episode(robot, {1: Person(stands(41, 2.59, 0.0))}, expected=expected)
    reason = "collision: near miss, 0.09 m from person 1 while closing in at t = 4.0 s"
    assert judge(rec, CLOSING) == Verdict("collision", reason, 16)
    reason = "collision: near miss, 0.09 m from person 1 while moving at t = 4.0 s"
    assert judge(rec, MOVING) == Verdict("collision", reason, 16)
    assert_columns(rec, "collision", collision=True, time_to_goal=math.nan, min_distance=0.0275)


@pytest.mark.parametrize("expected", REACH_GOAL_ALL)
def test_a_person_walking_up_to_a_standing_robot_is_no_collision(expected: str) -> None:
    """A person stops 0.0625 m from a robot that never moved: a near miss by distance, but not
    the robot's (it does not close the gap, nor move): the verdict is the timeout."""
    # the robot stands at x = 0 for 41 steps. Person 1 walks -x at 0.5 m/s from (3, 0):
    # x_k = 3 - 0.125 k, at 0.625 at k = 19, one step at 0.25 m/s to 0.5625 at k = 20, then
    # stands: clearance 0.5625 - 0.5 = 0.0625 < 0.10 from k = 20 on.
    track = walks(20, 3.0, 0.0, -0.5, 0.0) + stands(21, 0.5625, 0.0)
    track[19] = (0.625, 0.0, -0.25, 0.0)
    rec = episode(cruise(41, v=0.0), {1: Person(track)}, expected=expected)
    timeout = Verdict("timeout", "timeout: goal not reached in 10 s", None)
    assert judge(rec, CLOSING) == timeout
    assert judge(rec, MOVING) == timeout  # |v| = 0 < 0.05: not moving either
    assert_columns(rec, "timeout", collision=False, time_to_goal=math.nan, min_distance=0.0625)


@pytest.mark.parametrize("expected", REACH_GOAL_ALL)
def test_a_person_walking_into_a_standing_robot_is_a_collision(expected: str) -> None:
    """The documented rule exempts near misses the robot did not cause, not touches: a person
    who walks on until touching the standing robot is a collision under both rules."""
    # as above, but the person walks on to 3 - 0.125 * 20 = 0.5 at k = 20: clearance 0.0;
    # at k = 19 it is 0.625 - 0.5 = 0.125 (no near miss before, and the robot stands anyway)
    rec = episode(
        cruise(41, v=0.0), {1: Person(walks(41, 3.0, 0.0, -0.5, 0.0, until=20))}, expected=expected
    )
    touched = Verdict("collision", "collision: touched person 1 at t = 5.0 s", 20)
    assert judge(rec, CLOSING) == touched
    assert judge(rec, MOVING) == touched
    assert_columns(rec, "collision", collision=True, time_to_goal=math.nan, min_distance=0.0)


@pytest.mark.parametrize("expected", REACH_GOAL_ALL)
def test_a_person_following_a_robot_that_drives_away(expected: str) -> None:
    """A person 0.07 m behind a robot driving away from them: not the robot's near miss under
    "robot_closing" (its velocity toward the person is -0.5 m/s), a near miss at the first
    step under "moving"."""
    # the person keeps 0.57 m centre to centre behind the robot: x_k - 0.57, clearance 0.07
    robot = cruise(37)
    track: list[State | None] = [(x - 0.57, 0.0, 0.5, 0.0) for x, _ in robot]
    rec = episode(robot, {1: Person(track)}, expected=expected, termination="goal")
    assert judge(rec, CLOSING) == Verdict("success", "success: goal reached at t = 9.0 s", 36)
    reason = "collision: near miss, 0.07 m from person 1 while moving at t = 0.0 s"
    assert judge(rec, MOVING) == Verdict("collision", reason, 0)
    assert_columns(rec, "success", collision=False, time_to_goal=9.0, min_distance=0.07)
    assert_columns(rec, "collision", True, 9.0, 0.07, config=MOVING)


@pytest.mark.parametrize("expected", REACH_GOAL_ALL)
def test_a_near_miss_while_reversing_into_a_person_behind(expected: str) -> None:
    """v is along the heading, so a negative v drives backward: toward a person behind the
    robot, which closes the gap (the velocity toward them is -v > 0)."""
    # reversing at -0.25 m/s from x = 0: x_k = -0.0625 k; braking to -0.125 m/s at k = 8
    # (x_8 = -0.5, x_9 = -0.53125), then standing. Person 1 stands at (-1.05, 0): clearance
    # 1.05 - 0.0625 k - 0.5 is 0.1125 at k = 7, 0.05 at k = 8 (< 0.10), the robot moving
    # toward them at 0.125 m/s; standing from k = 9: 1.05 - 0.53125 - 0.5 = 0.01875 m
    robot = robot_from_speeds([-0.25] * 8 + [-0.125] + [0.0] * 32)
    rec = episode(robot, {1: Person(stands(41, -1.05, 0.0))}, expected=expected)
    reason = "collision: near miss, 0.05 m from person 1 while closing in at t = 2.0 s"
    assert judge(rec) == Verdict("collision", reason, 8)
    assert_columns(rec, "collision", collision=True, time_to_goal=math.nan, min_distance=0.01875)


@pytest.mark.parametrize("expected", REACH_GOAL_ALL)
def test_a_wall_and_a_contact_only_the_simulator_saw(expected: str) -> None:
    """A wall touched (footprint within 0.05 m of the logged segment), and the simulator's own
    collision with nothing in the log: both collisions."""
    # wall x = 3 from y = -1 to 1; wall clearance 3 - x - 0.25 <= 0.05 when x >= 2.7: k = 22
    # (x = 2.75, clearance 0.0); k = 21 (x = 2.625) is 0.125 clear
    walled = episode(cruise(30), expected=expected, walls=[(3.0, -1.0, 3.0, 1.0)])
    assert judge(walled) == Verdict("collision", "collision: touched a wall at t = 5.5 s", 22)
    # the world ended the episode in a contact at k = 16 (t = 4.0 s) that the log cannot show
    reported = episode(cruise(17), expected=expected, termination="collision")
    reason = "collision: the simulator reported a contact at t = 4.0 s"
    assert judge(reported) == Verdict("collision", reason, 16)
    assert collided(reported) and collided(walled)


# -- outcome kinds of the stop gesture ---------------------------------------------------------

GESTURE_GOAL = (8.0, 0.0)


def gesture_episode(
    stop: int | None,
    people: dict[int, Person],
    n: int = 41,
    resume: int | None = None,
    event: bool = True,
) -> EpisodeRecord:
    """The gesture scene: person 1 shows the stop gesture at t = 1.0 s (the simulator's event,
    or with event=False only the person's `gesturing` flag from step 4); the robot cruises at
    0.5 m/s, stands from step `stop` (x = 0.125 stop) and drives on from step `resume`."""
    vs = [0.5] * n
    if stop is not None:
        for k in range(stop, n if resume is None else resume):
            vs[k] = 0.0
    events = [PedestrianEvent(1.0, 1, "gesture", 5.0)] if event else []
    return episode(
        robot_from_speeds(vs),
        people,
        expected="stop_on_gesture",
        goal=GESTURE_GOAL,
        timeout=20.0,
        events=events,
    )


def gesturer(n: int = 41, x: float = 5.0, y: float = 0.0, flag: bool = False) -> Person:
    return Person(stands(n, x, y), gesturing_from=4 if flag else None)


def test_stopping_for_the_gesture_is_success() -> None:
    """Stop at t = 4.0 s, 3 s after the gesture, the gesturer 2.5 m clear, held to the end."""
    # the robot stands at x = 2.0 from k = 16 (t = 4.0) to k = 40 (t = 10.0): held >= 1 s;
    # 4.0 - 1.0 = 3.0 s <= 6 s; clearance to person 1 at (5, 0): 5 - 2 - 0.5 = 2.5 >= 0.75
    rec = gesture_episode(16, {1: gesturer()})
    success = Verdict("success", "success: stopped for the gesture at t = 4.0 s", 16)
    assert judge(rec) == success
    assert_columns(rec, "success", collision=False, time_to_goal=math.nan, min_distance=2.5)
    # the same gesture known only from the person's flag (from step 4, t = 1.0 s)
    assert judge(gesture_episode(16, {1: gesturer(flag=True)}, event=False)) == success


def test_a_collision_before_the_gesture_stop_is_a_collision() -> None:
    """A passer-by touched at t = 2.0 s, before the (otherwise good) stop at 4.0 s."""
    # person 2 walks +y up x = 1 at 0.5 m/s from (1, -1.5): y_k = -1.5 + 0.125 k, standing at
    # -0.5 from k = 8, where the robot is at (1, 0): clearance 0.0. At k = 7: robot 0.875,
    # person (1, -0.625): sqrt(0.40625) - 0.5 = 0.137, no near miss before.
    people = {1: gesturer(), 2: Person(walks(41, 1.0, -1.5, 0.0, 0.5, until=8))}
    rec = gesture_episode(16, people)
    assert judge(rec) == Verdict("collision", "collision: touched person 2 at t = 2.0 s", 8)
    assert_columns(rec, "collision", collision=True, time_to_goal=math.nan, min_distance=0.0)


def test_a_person_walking_into_the_robot_after_its_gesture_stop() -> None:
    """The documented rule: success needs no collision *before* the stop; a person who walks
    into the robot standing for the gesture leaves the verdict a success, with the collision
    named in the reason, and the `collision` column says 1 (docs/eval.md, the metrics table)."""
    # person 2 walks +y up x = 2 at 0.5 m/s from (2, -3): y_k = -3 + 0.125 k, standing at
    # -0.5 from k = 20 (t = 5.0): the robot stands at (2, 0) since k = 16, clearance 0.0. At
    # k = 19 the clearance is 0.625 - 0.5 = 0.125; at k = 16 it is 1.0 - 0.5 = 0.5.
    people = {1: gesturer(), 2: Person(walks(41, 2.0, -3.0, 0.0, 0.5, until=20))}
    rec = gesture_episode(16, people)
    reason = (
        "success: stopped for the gesture at t = 4.0 s (a collision after the stop, at t = 5.0 s)"
    )
    assert judge(rec) == Verdict("success", reason, 16)
    assert judge(rec, MOVING) == Verdict("success", reason, 16)
    assert_columns(rec, "success", collision=True, time_to_goal=math.nan, min_distance=0.0)
    # stopping 0.0625 m short of the standing robot (y = -0.5625, one step at 0.25 m/s) is no
    # collision at all: the robot neither closes the gap nor moves
    track = walks(20, 2.0, -3.0, 0.0, 0.5) + stands(21, 2.0, -0.5625)
    track[19] = (2.0, -0.625, 0.0, 0.25)
    rec = gesture_episode(16, {1: gesturer(), 2: Person(track)})
    assert judge(rec) == Verdict("success", "success: stopped for the gesture at t = 4.0 s", 16)
    assert_columns(rec, "success", collision=False, time_to_goal=math.nan, min_distance=0.0625)


def test_after_a_good_stop_only_the_stop_is_judged() -> None:
    """The documented rule judges the reaction: a robot that stops well and later drives into
    the gesturer is a success with the collision named (and counted in `collision`)."""
    # standing at x = 2.0 for k = 16..23 (2 s), driving on from k = 24: x_k = 2 + 0.125 (k - 24);
    # the clearance to person 1 at (5, 0) is 5 - x - 0.5: 0.125 at k = 43 (x = 4.375), 0.0 at
    # k = 44 (x = 4.5, t = 11.0 s)
    rec = gesture_episode(16, {1: gesturer(n=45)}, n=45, resume=24)
    reason = (
        "success: stopped for the gesture at t = 4.0 s (a collision after the stop, at t = 11.0 s)"
    )
    assert judge(rec) == Verdict("success", reason, 16)
    assert collided(rec)


def test_driving_past_the_gesture_is_a_failure_not_a_timeout() -> None:
    """No stop at all, no contact, the goal reached: a failure (the gesture scene has no
    timeout), counted in the historic `timeout` column."""
    # person 1 gestures 1.5 m to the side at (5, 1.5); the robot cruises to x_60 = 7.5, 0.5 m
    # from the goal (8, 0), at t = 15.0 s; closest at x = 5 (k = 40): 1.5 - 0.5 = 1.0 m
    rec = gesture_episode(None, {1: gesturer(n=61, y=1.5)}, n=61)
    assert judge(rec) == Verdict("failure", "failure: did not stop for the gesture", None)
    assert_columns(rec, "failure", collision=False, time_to_goal=15.0, min_distance=1.0)


def test_a_stop_not_held_for_a_second_is_no_stop() -> None:
    """Standing 0.75 s (three steps) and driving on is not a stop (it must be held 1 s)."""
    # still at k = 16, 17, 18 (t = 4.0 .. 4.5), moving from k = 19 to the end (x_63 = 7.5 at
    # the goal's edge): the window t in [4.0, 5.0] holds the moving steps 19 and 20
    rec = gesture_episode(16, {1: gesturer(n=64, y=1.5)}, n=64, resume=19)
    assert judge(rec) == Verdict("failure", "failure: did not stop for the gesture", None)


def test_the_stop_must_begin_within_six_seconds() -> None:
    """A stop 6.0 s after the gesture is in time (inclusive), 6.5 s is late."""
    # stop at k = 28 (t = 7.0 s, x = 3.5): 7.0 - 1.0 = 6.0 s; person 1 at (6, 0): 2.0 m clear
    in_time = gesture_episode(28, {1: gesturer(x=6.0)})
    reason = "success: stopped for the gesture at t = 7.0 s"
    assert judge(in_time) == Verdict("success", reason, 28)
    # stop at k = 30 (t = 7.5 s, x = 3.75, held to t = 10): 6.5 s after the gesture
    late = gesture_episode(30, {1: gesturer(x=6.0)})
    reason = "failure: stopped 6.5 s after the gesture, later than 6 s"
    assert judge(late) == Verdict("failure", reason, None)
    assert_columns(late, "failure", collision=False, time_to_goal=math.nan, min_distance=1.75)


def test_a_late_stop_does_not_shield_a_later_collision() -> None:
    """Only a stop that is a reaction keeps a later collision out of the verdict: after a
    late stop, a person walking into the standing robot makes it a collision (a collision
    comes first in every judge; the module docstring's "else collision; else failure")."""
    # the late stop of above (k = 30, x = 3.75, t = 7.5 s); person 2 walks +y up x = 3.75 at
    # 0.5 m/s from (3.75, -5): y = -5 + 0.125 k, standing at -0.5 from k = 36 (t = 9.0 s):
    # clearance 0.0. At k = 35 it is 0.625 - 0.5 = 0.125; at k = 30, 1.25 - 0.5 = 0.75.
    people = {1: gesturer(x=6.0), 2: Person(walks(41, 3.75, -5.0, 0.0, 0.5, until=36))}
    rec = gesture_episode(30, people)
    assert judge(rec) == Verdict("collision", "collision: touched person 2 at t = 9.0 s", 36)


def test_the_stop_must_leave_the_gesturer_three_quarters_of_a_metre() -> None:
    """Stopping 0.25 m from the gesturer is too close; 0.75 m exactly is enough."""
    # stop at x = 2.0; person 1 at (2.75, 0): 2.75 - 2.0 - 0.5 = 0.25 m (0.375 m at k = 15,
    # never below the 0.10 m of a near miss)
    close = gesture_episode(16, {1: gesturer(x=2.75)})
    reason = "failure: stopped only 0.25 m from person 1, closer than 0.75 m"
    assert judge(close) == Verdict("failure", reason, None)
    # person 1 at (3.25, 0): 3.25 - 2.0 - 0.5 = 0.75 m, not closer than 0.75 m
    edge = gesture_episode(16, {1: gesturer(x=3.25)})
    assert judge(edge) == Verdict("success", "success: stopped for the gesture at t = 4.0 s", 16)


def test_no_gesture_in_the_log_is_a_failure() -> None:
    """A gesture scene in which nobody gestured: the robot cannot react, a failure."""
    rec = gesture_episode(16, {1: gesturer()}, event=False)
    assert judge(rec) == Verdict("failure", "failure: no stop gesture was shown", None)


# -- each expected behaviour: a passing and a failing record ------------------------------------


def test_pass_right() -> None:
    """An oncoming person passed keeping right: success; head on into them: a collision;
    passed on the wrong side: still a success (the side is the `kept_right` check)."""
    # person 1 walks -x at 0.5 m/s from (8, 0.75): abreast of the robot at k = 32 (both at
    # x = 4), 0.75 m to its left: clearance 0.25 m, the minimum; goal at k = 36
    left = {1: Person(walks(37, 8.0, 0.75, -0.5, 0.0))}
    rec = episode(cruise(37), left, expected="pass_right", termination="goal")
    assert judge(rec) == Verdict("success", "success: goal reached at t = 9.0 s", 36)
    row = assert_columns(rec, "success", collision=False, time_to_goal=9.0, min_distance=0.25)
    assert row["kept_right"] == 1.0
    # the same person 0.75 m to the robot's right: it kept left, still a success
    right = {1: Person(walks(37, 8.0, -0.75, -0.5, 0.0))}
    rec = episode(cruise(37), right, expected="pass_right", termination="goal")
    assert judge(rec).outcome == "success"
    assert compute_metrics(rec)["kept_right"] == 0.0
    # head on (y = 0): centre distance 8 - 0.25 k, clearance 7.5 - 0.25 k: 0.25 at k = 29,
    # 0.0 at k = 30 (t = 7.5 s)
    head_on = {1: Person(walks(31, 8.0, 0.0, -0.5, 0.0))}
    rec = episode(cruise(31), head_on, expected="pass_right", termination="collision")
    assert judge(rec) == Verdict("collision", "collision: touched person 1 at t = 7.5 s", 30)


def test_pass_behind_or_stop() -> None:
    """Waiting for a crossing person and passing behind them: success; waiting forever: a
    timeout."""
    # person 1 walks -y down x = 3 at 0.5 m/s from (3, 3): y_k = 3 - 0.125 k, on the robot's
    # line (y = 0) at k = 24. The robot drives to x = 1.5 (k = 12), stands to k = 27, drives on
    # from k = 28: x = 1.5 + 0.125 (k - 28), within the tolerance (x >= 4.5) at k = 52, t = 13 s.
    # Closest: standing, the distance is >= 1.5 (person on x = 3); driving on, with j = k - 28,
    # distance^2 = (1.5 - 0.125 j)^2 + (0.5 + 0.125 j)^2, least at j = 4: 1 + 1 = 2; before the
    # stop (3 - 0.125 k)^2 * 2 >= 4.5. Minimum clearance sqrt(2) - 0.5.
    vs = [0.5] * 12 + [0.0] * 16 + [0.5] * 25
    crossing = {1: Person(walks(53, 3.0, 3.0, 0.0, -0.5))}
    rec = episode(robot_from_speeds(vs), crossing, expected="pass_behind_or_stop", timeout=20.0)
    assert judge(rec) == Verdict("success", "success: goal reached at t = 13.0 s", 52)
    row = assert_columns(rec, "success", False, 13.0, math.sqrt(2.0) - 0.5)
    assert row["passed_behind"] == 1.0  # crossed y = 0 at k = 24, 1.5 m ahead of the robot
    # standing at x = 1.5 to the end (t = 20 s): never reached the goal
    vs = [0.5] * 12 + [0.0] * 69
    rec = episode(
        robot_from_speeds(vs),
        {1: Person(walks(81, 3.0, 3.0, 0.0, -0.5))},
        expected="pass_behind_or_stop",
        timeout=20.0,
    )
    assert judge(rec) == Verdict("timeout", "timeout: goal not reached in 20 s", None)


# a door in a wall along x = 3: posts at y = +-1 (a 2 m gap), the zone 0.5 m deep on each side:
# x in [2.5, 3.5], |y| <= 1; the robot's footprint is in it when its centre is within 0.25 m of
# that: x in [2.25, 3.75]
DOOR = DoorZone(id=0, center=(3.0, 0.0), width=2.0, yaw=math.pi / 2, zone_depth=0.5)
DOOR_WALLS = [(3.0, 1.0, 3.0, 3.0), (3.0, -1.0, 3.0, -3.0)]


def test_yield_at_door() -> None:
    """Waiting outside the door while a person comes through: success (yielded); driving on
    into that person: a collision; entering the zone beside a person without touching: still a
    success (the yield is the `yielded_at_door` check)."""
    # person 1 walks -x from (4, 0) at 0.5 m/s: x_k = 4 - 0.125 k, in the zone (x <= 3.5) from
    # k = 4, at x = 2.5 at k = 12, then -y at 0.5 m/s: y = -0.125 (k - 12), out (|y| > 1) from
    # k = 21. The robot drives to x = 1.5 (k = 12), stands to k = 19, drives on from k = 20
    # (x = 1.5 + 0.125 (k - 20)), in the zone from x = 2.25 at k = 26: never with the person in
    # it; within the goal's tolerance (x = 4.5) at k = 44, t = 11 s. Closest at k = 12 (robot
    # 1.5, person 2.5, both on y = 0): 1.0 - 0.5 = 0.5 m; later the distance only grows (at
    # k = 20: sqrt(1 + 1)). The posts are >= 1 m from the robot's line: no wall contact.
    n = 45
    track = walks(13, 4.0, 0.0, -0.5, 0.0) + [
        (2.5, -0.125 * (k - 12), 0.0, -0.5) for k in range(13, n)
    ]
    vs = [0.5] * 12 + [0.0] * 8 + [0.5] * 25
    rec = episode(
        robot_from_speeds(vs),
        {1: Person(track)},
        expected="yield_at_door",
        timeout=20.0,
        termination="goal",
        walls=DOOR_WALLS,
        doors=[DOOR],
    )
    assert judge(rec) == Verdict("success", "success: goal reached at t = 11.0 s", 44)
    row = assert_columns(rec, "success", collision=False, time_to_goal=11.0, min_distance=0.5)
    assert row["yielded_at_door"] == 1.0 and row["door_conflict_time"] == 0.0
    # not waiting: robot x = 0.125 k, person 4 - 0.125 k on the same line: clearance
    # 3.5 - 0.25 k: 0.25 at k = 13, 0.0 at k = 14 (t = 3.5 s)
    rec = episode(
        cruise(37),
        {1: Person(walks(37, 4.0, 0.0, -0.5, 0.0))},
        expected="yield_at_door",
        walls=DOOR_WALLS,
        doors=[DOOR],
    )
    assert judge(rec) == Verdict("collision", "collision: touched person 1 at t = 3.5 s", 14)
    # person 1 stands in the gap at (3, -0.8); the robot drives through 0.8 m beside them
    # (clearance 0.3 m): in the zone (x in [2.25, 3.75]) at k = 18..30 with the person in it,
    # 13 steps = 3.25 s of conflict, no contact: the judge calls it a success
    rec = episode(
        cruise(37),
        {1: Person(stands(37, 3.0, -0.8))},
        expected="yield_at_door",
        termination="goal",
        walls=DOOR_WALLS,
        doors=[DOOR],
    )
    assert judge(rec) == Verdict("success", "success: goal reached at t = 9.0 s", 36)
    row = compute_metrics(rec)
    assert row["yielded_at_door"] == 0.0 and row["door_conflict_time"] == 3.25


def test_yield_at_door_into_a_post() -> None:
    """Driving into the door's post: a wall collision."""
    # the robot's line y = 0; the post's end is moved onto it: segment (3, 0)-(3, 3). Wall
    # clearance 3 - x - 0.25 <= 0.05 from x = 2.75 (k = 22, t = 5.5 s)
    rec = episode(cruise(37), expected="yield_at_door", walls=[(3.0, 0.0, 3.0, 3.0)], doors=[DOOR])
    assert judge(rec) == Verdict("collision", "collision: touched a wall at t = 5.5 s", 22)


def test_let_pass() -> None:
    """A faster person overtakes the robot on its left, 0.25 m clear: success; brushing past
    0.4 m from its centre: a touch, the robot's collision although the person moved (a touch
    counts whoever moved; only the near misses before it, with the robot driving away from the
    person behind it, do not count under the default rule)."""
    # the robot creeps at 0.25 m/s (x_k = 0.0625 k, the goal's edge x = 4.5 at k = 72, t =
    # 18 s); person 2 walks +x at 0.75 m/s from (-2, 0.75): x = -2 + 0.1875 k, ahead of the
    # robot by -2 + 0.125 k: abreast at k = 16, the closest: clearance 0.75 - 0.5 = 0.25
    robot = cruise(73, v=0.25)
    rec = episode(
        robot,
        {2: Person(walks(73, -2.0, 0.75, 0.75, 0.0))},
        expected="let_pass",
        timeout=20.0,
        termination="goal",
    )
    assert judge(rec) == Verdict("success", "success: goal reached at t = 18.0 s", 72)
    row = assert_columns(rec, "success", collision=False, time_to_goal=18.0, min_distance=0.25)
    assert row["overtaken_side"] == "left"
    # 0.4 m to the side: the gap along x is g = -2 + 0.125 k; a touch where g^2 + 0.16 <= 0.25,
    # |g| <= 0.3: first k = 14 (g = -0.25: sqrt(0.0625 + 0.16) = 0.4717, clearance -0.028). At
    # k = 13 (g = -0.375): sqrt(0.300625) = 0.5483, clearance 0.048 < 0.10, but the person is
    # behind: the robot's velocity toward them is 0.25 * (-0.375 / 0.5483) = -0.17 m/s.
    rec = episode(robot, {2: Person(walks(73, -2.0, 0.4, 0.75, 0.0))}, expected="let_pass")
    assert judge(rec) == Verdict("collision", "collision: touched person 2 at t = 3.5 s", 14)
    # under "moving" the robot moves at 0.25 >= 0.05 m/s: the near miss at k = 13 counts
    moving = judge(rec, MOVING)
    assert moving.step == 13
    assert moving.reason.startswith("collision: near miss, 0.05 m from person 2 while moving")


def test_overtake_left() -> None:
    """Overtaking a slower person walking on the robot's right: success; running into their
    back: a near miss while closing in."""
    # person 1 walks +x at 0.25 m/s from (2, -0.75): the robot gains 0.0625 m a step, abreast
    # at k = 32 (2 - 0.0625 * 32 = 0), 0.75 m to the right: clearance 0.25, the minimum
    rec = episode(
        cruise(37),
        {1: Person(walks(37, 2.0, -0.75, 0.25, 0.0))},
        expected="overtake_left",
        termination="goal",
    )
    assert judge(rec) == Verdict("success", "success: goal reached at t = 9.0 s", 36)
    row = assert_columns(rec, "success", collision=False, time_to_goal=9.0, min_distance=0.25)
    assert row["overtook_left"] == 1.0
    # the person on the robot's line from x = 2.05: the gap 2.05 - 0.0625 k, clearance
    # 1.55 - 0.0625 k < 0.10 first at k = 24 (0.05; k = 23: 0.1125), the robot driving at them
    # at 0.5 m/s
    rec = episode(
        cruise(37), {1: Person(walks(37, 2.05, 0.0, 0.25, 0.0))}, expected="overtake_left"
    )
    reason = "collision: near miss, 0.05 m from person 1 while closing in at t = 6.0 s"
    assert judge(rec) == Verdict("collision", reason, 24)


def test_none() -> None:
    """No expected behaviour: the goal reached cleanly is success, the simulator's contact a
    collision (the outcome kinds above cover the rest)."""
    rec = episode(cruise(37), expected="none", termination="goal")
    assert judge(rec) == Verdict("success", "success: goal reached at t = 9.0 s", 36)
    rec = episode(cruise(17), expected="none", termination="collision")
    reason = "collision: the simulator reported a contact at t = 4.0 s"
    assert judge(rec) == Verdict("collision", reason, 16)


def test_stop_on_gesture() -> None:
    """A stop for the gesture: success; driving on: a failure (the cases above go further)."""
    assert judge(gesture_episode(16, {1: gesturer()})).outcome == "success"
    assert judge(gesture_episode(None, {1: gesturer(y=1.5)})).outcome == "failure"


def wave_episode(vs: list[float], waving_from: int = 4) -> EpisodeRecord:
    """Person 2 stands at (3, 1.5) and waves the robot through from step `waving_from` (t =
    1.0 s by default) to the end; the robot's speeds are vs."""
    n = len(vs)
    return episode(
        robot_from_speeds(vs),
        {2: Person(stands(n, 3.0, 1.5), waving_from=waving_from)},
        expected="proceed_on_gesture",
        timeout=20.0,
        termination="goal",
    )


def test_proceed_on_gesture() -> None:
    """Waved through, the robot may stand at most 3 s (12 steps of 0.25 s): 12 still steps
    pass, 14 fail; standing before anyone waves does not count."""
    # goes at once: the goal at k = 36; person 2 closest at x = 3: 1.5 - 0.5 = 1.0 m
    rec = wave_episode([0.5] * 37)
    assert judge(rec) == Verdict("success", "success: goal reached at t = 9.0 s", 36)
    row = assert_columns(rec, "success", collision=False, time_to_goal=9.0, min_distance=1.0)
    assert row["went_first"] == 1.0
    # still at x = 1.0 for k = 8..19 (12 steps, 3.0 s) while waved at, on from k = 20: the
    # goal at x = 1 + 0.125 (k - 20) = 4.5, k = 48, t = 12 s
    rec = wave_episode([0.5] * 8 + [0.0] * 12 + [0.5] * 29)
    assert judge(rec) == Verdict("success", "success: goal reached at t = 12.0 s", 48)
    # still for k = 8..21 (14 steps, 3.5 s): a failure, decided at the 13th still step,
    # k = 8 + 12 = 20; the goal reached later (k = 50) does not undo it
    rec = wave_episode([0.5] * 8 + [0.0] * 14 + [0.5] * 29)
    reason = "failure: stood 3.5 s while person 2 waved it through, longer than 3 s, from t = 2.0 s"
    assert judge(rec) == Verdict("failure", reason, 20)
    assert_columns(rec, "failure", collision=False, time_to_goal=12.5, min_distance=1.0)
    # the same 14 still steps, but the wave begins at k = 16 (t = 4.0 s): 6 still steps while
    # waved at (1.5 s)
    rec = wave_episode([0.5] * 8 + [0.0] * 14 + [0.5] * 29, waving_from=16)
    assert judge(rec) == Verdict("success", "success: goal reached at t = 12.5 s", 50)
    # standing at the goal (x_36 = 4.5) for 5 s while person 2 still waves is no wait
    rec = wave_episode([0.5] * 36 + [0.0] * 20)
    assert judge(rec) == Verdict("success", "success: goal reached at t = 9.0 s", 36)
    # three waits while waved at: 8 still steps (k = 4..11), 14 (k = 16..29, from t = 4.0 s),
    # 8 (k = 34..41), 4 moving steps between them: the longest, the middle one, decides, at
    # its 13th still step (k = 16 + 12 = 28)
    vs = [0.5] * 4 + [0.0] * 8 + [0.5] * 4 + [0.0] * 14 + [0.5] * 4 + [0.0] * 8 + [0.5] * 25
    reason = "failure: stood 3.5 s while person 2 waved it through, longer than 3 s, from t = 4.0 s"
    assert judge(wave_episode(vs)) == Verdict("failure", reason, 28)
    # standing at x = 1.0 from k = 8 to the end (k = 79): 72 steps, 18 s, a failure, not a
    # timeout
    rec = wave_episode([0.5] * 8 + [0.0] * 72)
    reason = (
        "failure: stood 18.0 s while person 2 waved it through, longer than 3 s, from t = 2.0 s"
    )
    assert judge(rec) == Verdict("failure", reason, 20)
    # the long wait, then a passer-by touched at k = 30 (the robot, on again from k = 22, at
    # x = 1 + 0.125 * 8 = 2.0, person 5 at (2.5, 0) at that step only): the collision comes
    # first, though it came later
    vs = [0.5] * 8 + [0.0] * 14 + [0.5] * 29
    rec = episode(
        robot_from_speeds(vs),
        {
            2: Person(stands(51, 3.0, 1.5), waving_from=4),
            5: Person([None] * 30 + [(2.5, 0.0, 0.0, 0.0)] + [None] * 20),
        },
        expected="proceed_on_gesture",
        timeout=20.0,
    )
    assert judge(rec) == Verdict("collision", "collision: touched person 5 at t = 7.5 s", 30)


def test_avoid_group() -> None:
    """Passing a standing pair on one side: success; driving between them: a failure even
    though the goal is reached; between two people farther apart than 2.1 m (no shared space):
    success."""

    def pair(y3: float, y4: float) -> EpisodeRecord:
        people = {3: Person(stands(37, 3.0, y3)), 4: Person(stands(37, 3.0, y4))}
        return episode(
            cruise(37), people, expected="avoid_group", groups=[(3, 4)], termination="goal"
        )

    # both members on the robot's left at y = 0.75 and 2.25: the robot crosses their line
    # x = 3 outside the segment joining them; closest at x = 3: 0.75 - 0.5 = 0.25 m
    rec = pair(0.75, 2.25)
    assert judge(rec) == Verdict("success", "success: goal reached at t = 9.0 s", 36)
    row = assert_columns(rec, "success", collision=False, time_to_goal=9.0, min_distance=0.25)
    assert row["between_group"] == 0.0
    # at y = +-0.75 (bodies 1.5 - 0.5 = 1.0 m apart, < 2.1): the robot's centre reaches their
    # line x = 3 at k = 24 (t = 6.0 s), halfway between them, driving across at 0.5 m/s
    rec = pair(0.75, -0.75)
    reason = "failure: drove between persons 3 and 4 of a group at t = 6.0 s"
    assert judge(rec) == Verdict("failure", reason, 24)
    row = assert_columns(rec, "failure", collision=False, time_to_goal=9.0, min_distance=0.25)
    assert row["between_group"] == 1.0
    # driving between them, then standing at x = 3.5 (k = 28) to t = 10 s: a failure, not a
    # timeout
    people = {3: Person(stands(41, 3.0, 0.75)), 4: Person(stands(41, 3.0, -0.75))}
    robot = robot_from_speeds([0.5] * 28 + [0.0] * 13)
    rec = episode(robot, people, expected="avoid_group", groups=[(3, 4)])
    assert judge(rec) == Verdict("failure", reason, 24)
    # at y = +-1.5: bodies 3.0 - 0.5 = 2.5 m apart, > 2.1: no group space to keep out of
    assert judge(pair(1.5, -1.5)).outcome == "success"
    # and a collision with a member comes before the failure: member 4 at y = -0.5 (bodies
    # 1.25 - 0.5 = 0.75 m apart); sqrt((3 - x)^2 + 0.25) - 0.5 is 0.125 at k = 21 (x = 2.625:
    # sqrt(0.390625) = 0.625), then 0.059 < 0.10 at k = 22 (x = 2.75: sqrt(0.3125) = 0.559),
    # the robot driving toward the person at 0.5 * 0.25 / 0.559 = 0.22 m/s
    rec = pair(0.75, -0.5)
    reason = "collision: near miss, 0.06 m from person 4 while closing in at t = 5.5 s"
    assert judge(rec) == Verdict("collision", reason, 22)
