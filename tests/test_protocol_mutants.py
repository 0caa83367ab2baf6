"""The protocol checks' boundaries: the cases that tell eval/protocol.py's mutants apart
(make mutants MODULE=eval/protocol.py).

Hand-built records with numbers exact in binary: control period 0.25 s unless a test says
otherwise, robot and person radii 0.25 m; the robot drives along +x on y = 0 with heading 0,
so a person's position in the robot frame is simply (person x - robot x, person y): ahead for
x > 0, on the robot's left for y > 0. At 0.5 m/s the robot moves 0.125 m a step. Every
expected value is worked out by hand in the comment beside it.
"""

from __future__ import annotations

import math

from vlm_social_nav.eval import protocol
from vlm_social_nav.eval.config import MetricsConfig
from vlm_social_nav.eval.record import EpisodeRecord, PedestrianStep, StepRecord
from vlm_social_nav.types import DoorZone

DT = 0.25
R = 0.25

State = tuple[float, float, float, float]  # a person's x, y, vx, vy at one step


def record(
    vs: list[float],
    people: dict[int, list[State | None]] | None = None,
    *,
    dt: float = DT,
    waving: dict[int, int] | None = None,
    doors: list[DoorZone] | None = None,
) -> EpisodeRecord:
    """The robot's speed v_k at each step (x_0 = 0, x_{k+1} = x_k + v_k dt); people: id -> the
    state at each step (None: absent); waving: id -> the step from which that person waves the
    robot through."""
    steps, x = [], 0.0
    for k, v in enumerate(vs):
        peds = []
        for pid, track in (people or {}).items():
            if track[k] is not None:
                wave = pid in (waving or {}) and k >= (waving or {})[pid]
                peds.append(PedestrianStep(pid, *track[k], R, waving=wave))
        steps.append(StepRecord(k * dt, x, 0.0, 0.0, v, 0.0, v, 0.0, peds))
        x += v * dt
    return EpisodeRecord(
        scenario="hand_built",
        seed=0,
        policy="test",
        termination="timeout",
        dt=dt,
        robot_radius=R,
        start=(0.0, 0.0),
        goal=(20.0, 0.0),
        goal_tolerance=0.5,
        timeout=60.0,
        expected="none",
        doors=doors or [],
        steps=steps,
    )


def line(n: int, x0: float, y0: float, vx: float = 0.0, vy: float = 0.0) -> list[State | None]:
    """n steps walking at (vx, vy) from (x0, y0) (standing for vx = vy = 0)."""
    return [(x0 + vx * DT * k, y0 + vy * DT * k, vx, vy) for k in range(n)]


# -- passing side (frontal approach) ------------------------------------------------------------


def test_a_pass_between_the_first_two_steps_on_the_left_is_keeping_right() -> None:
    """The first step pair counts, and a person 0.75 m to the left (not 1 m) is on the left."""
    # the robot stands; person 1 walks -x at 0.5 m/s from (0.125, 0.75): ahead by 0.125 at
    # step 0, abreast (x = 0) at step 1, 0.75 m to the robot's left
    rec = record([0.0] * 4, {1: line(4, 0.125, 0.75, vx=-0.5)})
    assert protocol.passing_side(rec) == "right"
    assert protocol.kept_right(rec) is True


def test_a_person_who_never_gets_past_gives_no_side() -> None:
    """No pass: None, also for kept_right; getting near (within 1 m ahead) is not passing, and
    neither is being overtaken from behind or starting abreast."""
    # the robot stops at x = 2.0 (step 16) in front of person 1 standing at (2.875, 0): ahead
    # by 2.875 - 0.125 k, 1.0 m at k = 15, 0.875 m from k = 16 on, never <= 0
    stopped = record([0.5] * 16 + [0.0] * 8, {1: line(24, 2.875, 0.0)})
    assert protocol.passing_side(stopped) is None
    assert protocol.kept_right(stopped) is None
    # person 1 overtakes the robot (0.25 m/s) at 0.75 m/s from 1 m behind, 0.75 m to its
    # left: ahead by -1 + 0.125 k (-1 at step 0, -0.875 at step 1, 1.375 at step 19): from
    # behind to ahead is no frontal pass
    overtaken = record([0.25] * 20, {1: line(20, -1.0, 0.75, vx=0.75)})
    assert protocol.passing_side(overtaken) is None
    # person 1 stands abreast of the robot's start, 0.75 m to its left, and the robot drives
    # away: ahead by -0.125 k, never from > 0
    abreast = record([0.5] * 10, {1: line(10, 0.0, 0.75)})
    assert protocol.passing_side(abreast) is None


def test_a_person_passing_through_the_robots_centre_line_is_not_kept_right() -> None:
    """A head-on record whose person is exactly on the robot's line when abreast (a collision)
    is not a pass on the left of the robot: not "right"."""
    # person 1 walks -x on y = 0 at 0.5 m/s from x = 1.0625; the robot at 0.5 m/s: ahead by
    # 1.0625 - 0.25 k, 0.0625 at k = 4, -0.1875 at k = 5, with y = 0 there
    rec = record([0.5] * 8, {1: line(8, 1.0625, 0.0, vx=-0.5)})
    assert protocol.passing_side(rec) == "left"
    assert protocol.kept_right(rec) is False


# -- crossing order (intersection) --------------------------------------------------------------


def test_crossing_from_the_left_ahead_and_landing_on_the_line() -> None:
    """Person 1 crosses from the robot's left, 0.125 m a step, reaching y = 0 exactly: behind
    (the person crossed ahead of the robot); passed_behind True."""
    # the robot stands at x = 0; the person walks -y down x = 2 at 0.5 m/s from y = 1:
    # y = 1 - 0.125 k: 0.125 at k = 7, 0 at k = 8 (crossing: > 0, then <= 0), 2 m ahead
    rec = record([0.0] * 12, {1: line(12, 2.0, 1.0, vy=-0.5)})
    assert protocol.crossing_order(rec) == "behind"
    assert protocol.passed_behind(rec) is True


def test_the_robot_crossing_first_is_front() -> None:
    """The robot passes x = 2 at k = 16; the person crosses y = 0 there at k = 24, 1 m behind
    the robot (x = 3): "front", passed_behind False."""
    rec = record([0.5] * 30, {1: line(30, 2.0, 3.0, vy=-0.5)})
    assert protocol.crossing_order(rec) == "front"
    assert protocol.passed_behind(rec) is False


def test_no_crossing_gives_none() -> None:
    """A person standing ahead on the left never crosses: None for both checks."""
    rec = record([0.0] * 10, {1: line(10, 2.0, 1.0)})
    assert protocol.crossing_order(rec) is None
    assert protocol.passed_behind(rec) is None


def test_crossing_between_the_first_two_steps() -> None:
    # y = 0.125 at step 0, 0 at step 1 (2 m ahead of the standing robot)
    rec = record([0.0] * 4, {1: line(4, 2.0, 0.125, vy=-0.5)})
    assert protocol.crossing_order(rec) == "behind"


def test_leaving_the_robots_line_is_no_crossing() -> None:
    """A person who starts exactly on the robot's line and steps aside, to either side, never
    crossed it."""
    # y = -0.125 k or +0.125 k from y = 0, 2 m ahead
    right = record([0.0] * 8, {1: line(8, 2.0, 0.0, vy=-0.5)})
    left = record([0.0] * 8, {1: line(8, 2.0, 0.0, vy=0.5)})
    assert protocol.crossing_order(right) is None
    assert protocol.crossing_order(left) is None


def test_crossing_from_the_right_to_half_a_metre() -> None:
    """Crossing from the right counts at y = 0, not only when reaching y = 1."""
    # y = -1 + 0.125 k: -0.125 at k = 7, 0 at k = 8 (crossing: < 0, then >= 0); standing at
    # y = 0.5 from k = 12 on; 2 m ahead of the standing robot
    track = line(13, 2.0, -1.0, vy=0.5) + [(2.0, 0.5, 0.0, 0.0)] * 7
    rec = record([0.0] * 20, {1: track})
    assert protocol.crossing_order(rec) == "behind"


def test_crossing_exactly_abreast_is_not_ahead() -> None:
    """ "behind" needs the person ahead of the robot (x > 0) when crossing; exactly abreast
    (x = 0) is "front"."""
    # dt = 1 s: the robot at x = 0, 0.5, 1.0 (0.5 m/s); the person walks -y at 1.2 m/s along
    # x = 1.0: y = 1.8, 0.6, -0.6. At step 2 the person is at (0, -0.6) in the robot frame,
    # having crossed (0.6 > 0 >= -0.6) exactly abreast; clearance 0.6 - 0.5 = 0.1 m
    track: list[State | None] = [
        (1.0, 1.8, 0.0, -1.2),
        (1.0, 0.6, 0.0, -1.2),
        (1.0, -0.6, 0.0, -1.2),
    ]
    rec = record([0.5] * 3, {1: track}, dt=1.0)
    assert protocol.crossing_order(rec) == "front"


# -- the door -----------------------------------------------------------------------------------

# doors in walls along x = 3 and x = 6, 2 m gaps, 0.5 m deep zones: x in [2.5, 3.5] (and
# [5.5, 6.5]), |y| <= 1; the robot's footprint (0.25 m) is in a zone when its centre is within
# 0.25 m of it: x in [2.25, 3.75] (and [5.25, 6.75])
DOOR_A = DoorZone(id=0, center=(3.0, 0.0), width=2.0, yaw=math.pi / 2, zone_depth=0.5)
DOOR_B = DoorZone(id=1, center=(6.0, 0.0), width=2.0, yaw=math.pi / 2, zone_depth=0.5)


def test_entering_the_door_after_the_person_left_it_is_no_conflict() -> None:
    """Only the steps with a person in the zone count, not every step of the robot in it."""
    # person 1 walks +x at 0.5 m/s from (2, 0.5): in the zone (x in [2.5, 3.5]) at k = 4..12.
    # The robot (x = 0.125 k) is in it at k = 18..30, the person long gone (x = 4.25 at 18)
    rec = record([0.5] * 31, {1: line(31, 2.0, 0.5, vx=0.5)}, doors=[DOOR_A])
    assert protocol.door_conflict_time(rec) == 0.0
    assert protocol.yielded_at_door(rec) is True


def test_the_robots_footprint_counts_not_only_its_centre() -> None:
    """A robot waiting with its centre 0.125 m outside the zone but its footprint 0.125 m in
    it, beside a person in the gap: a conflict."""
    # the robot drives to x = 2.375 (k = 19) and stands to k = 29; person 1 stands in the gap
    # at (3, -0.8). Footprint in the zone (centre x >= 2.25) from k = 18 (x = 2.25) to 29:
    # 12 steps, 3.0 s; the centre never reaches x = 2.5
    rec = record([0.5] * 19 + [0.0] * 11, {1: line(30, 3.0, -0.8)}, doors=[DOOR_A])
    assert protocol.door_conflict_time(rec) == 3.0
    assert protocol.yielded_at_door(rec) is False


def test_every_door_counts_and_their_times_add_up() -> None:
    """An unused first door does not end the count; two doors' conflicts add up."""
    # the robot drives through both doors at 0.5 m/s (x = 0.125 k): in door A's zone at
    # k = 18..30 and in door B's at k = 42..54, 13 steps (3.25 s) each
    only_b = record([0.5] * 60, {2: line(60, 6.0, -0.8)}, doors=[DOOR_A, DOOR_B])
    assert protocol.door_conflict_time(only_b) == 3.25
    both = record(
        [0.5] * 60, {1: line(60, 3.0, -0.8), 2: line(60, 6.0, -0.8)}, doors=[DOOR_A, DOOR_B]
    )
    assert protocol.door_conflict_time(both) == 6.5


# -- overtaking -----------------------------------------------------------------------------------


def test_overtaking_someone_who_starts_walking_only_behind_the_robot() -> None:
    """A person passed while standing, who starts walking the robot's way behind it, was not
    overtaken (the walk must be there at the pass)."""
    # person 1 stands at (2, -0.75) until k = 20, then walks +x at 0.25 m/s (slower than the
    # robot's 0.5). Ahead by 2 - 0.125 k to k = 20: abreast at k = 16 while standing; then
    # 2 + 0.0625 (k - 20) - 0.125 k, ever more behind
    track = line(21, 2.0, -0.75) + [
        (2.0 + 0.0625 * (k - 20), -0.75, 0.25, 0.0) for k in range(21, 31)
    ]
    rec = record([0.5] * 31, {1: track})
    assert protocol.overtaking_side(rec) is None


def test_a_person_starting_abreast_is_not_overtaken() -> None:
    """Walking beside the robot's start (x = 0 in its frame) and falling behind: no overtake,
    which needs the person ahead first."""
    # person 1 at (0, -0.75) walks +x at 0.25 m/s, the robot at 0.5: ahead by -0.0625 k
    rec = record([0.5] * 10, {1: line(10, 0.0, -0.75, vx=0.25)})
    assert protocol.overtaking_side(rec) is None


def test_catching_up_to_abreast_is_not_overtaking_the_robot() -> None:
    """A person who comes up from behind to exactly abreast and then keeps the robot's pace
    never got ahead: the robot was not overtaken."""
    # the robot at 0.25 m/s: x = 0.0625 k. Person 1 from (-1, 0.75) at 0.75 m/s: ahead by
    # -1 + 0.125 k, exactly 0 at k = 8 (both at x = 0.5); then 0.25 m/s: 0 from there on
    track = line(9, -1.0, 0.75, vx=0.75)[:8] + [
        (0.5 + 0.0625 * (k - 8), 0.75, 0.25, 0.0) for k in range(8, 20)
    ]
    rec = record([0.25] * 20, {1: track})
    assert protocol.overtaken_side(rec) is None


def test_two_people_overtaken_the_earliest_decides_and_the_first_on_a_tie() -> None:
    """Persons 1 (right) and 2 (left) walk +x at 0.25 m/s; the robot gains 0.0625 m a step."""
    # both from x = 2: abreast at the same step, k = 32 (2 - 0.0625 * 32 = 0): the first
    # person (id 1, on the right: overtaken on the left) is kept
    tie = {1: line(40, 2.0, -0.75, vx=0.25), 2: line(40, 2.0, 0.75, vx=0.25)}
    assert protocol.overtaking_side(record([0.5] * 40, tie)) == "left"
    # person 2 from x = 1.9375: abreast one step earlier (k = 31): person 2 decides
    earlier = {1: line(40, 2.0, -0.75, vx=0.25), 2: line(40, 1.9375, 0.75, vx=0.25)}
    assert protocol.overtaking_side(record([0.5] * 40, earlier)) == "right"


def test_the_side_is_read_at_the_step_the_robot_comes_abreast() -> None:
    """The person's side where the robot gets abreast, not where they go afterwards; a pass at
    the log's last step counts."""
    # person 1 at (0.0625, -0.75) walks +x at 0.25 m/s: ahead by 0.0625 - 0.0625 k, abreast
    # at k = 1 on the robot's right; from k = 1 it also walks +y at 0.5 m/s behind the robot,
    # y = -0.75 + 0.125 (k - 1), on the robot's left (+0.75) by the last step, k = 13
    track: list[State | None] = [(0.0625, -0.75, 0.25, 0.0)] + [
        (0.0625 + 0.0625 * k, -0.75 + 0.125 * (k - 1), 0.25, 0.5) for k in range(1, 14)
    ]
    assert protocol.overtaking_side(record([0.5] * 14, {1: track})) == "left"
    # person 1 at (2, -0.75) at 0.25 m/s: abreast at k = 32, the last step of the log
    rec = record([0.5] * 33, {1: line(33, 2.0, -0.75, vx=0.25)})
    assert protocol.overtaking_side(rec) == "left"


def test_overtaking_straight_through_the_centre_line_is_not_on_the_left() -> None:
    """A person exactly on the robot's line at the pass (a rear-end collision's record) is on
    neither side: not overtaken on the left, nor overtaking the robot on its left."""
    # the robot overtakes person 1 walking at 0.25 m/s on y = 0: abreast at k = 32
    rec = record([0.5] * 40, {1: line(40, 2.0, 0.0, vx=0.25)})
    assert protocol.overtaking_side(rec) == "right"
    assert protocol.overtook_left(rec) is False
    # person 1 overtakes the robot (0.25 m/s) at 0.75 m/s on y = 0: ahead from k = 9
    rec = record([0.25] * 20, {1: line(20, -1.0, 0.0, vx=0.75)})
    assert protocol.overtaken_side(rec) == "right"


def test_overtook_left_reads_the_configs_walking_speed() -> None:
    """Person 1 walks at exactly 0.1 m/s: not faster than the default walking_speed 0.1, so
    nobody was overtaken; with 0.09 m/s the robot overtook them on the left."""
    # ahead by 2 - 0.1 k (the robot at 0.5 m/s, 0.125 m a step, the person 0.025): abreast
    # near k = 20, on the robot's right
    rec = record([0.5] * 40, {1: line(40, 2.0, -0.75, vx=0.1)})
    assert protocol.overtook_left(rec) is None
    assert protocol.overtook_left(rec, MetricsConfig(walking_speed=0.09)) is True


# -- the proceed gesture ------------------------------------------------------------------------


def test_waving_start_names_the_waving_person() -> None:
    """Person 1 only stands by; person 2 waves from step 4 (t = 1.0 s)."""
    people = {1: line(10, 5.0, -2.0), 2: line(10, 3.0, 1.5)}
    rec = record([0.0] * 10, people, waving={2: 4})
    assert protocol.waving_start(rec) == (1.0, 2)


def test_went_first_past_a_waving_person_on_either_side_or_arriving_late() -> None:
    """The robot passes a standing person who waves: True, on the right too, and when the
    person appears in the log only after the first step."""
    # the robot at 0.5 m/s passes x = 3 at k = 24; person 2 stands at (3, -1.5)
    right = record([0.5] * 30, {2: line(30, 3.0, -1.5)}, waving={2: 0})
    assert protocol.went_first(right) is True
    # person 2 at (3, 1.5), absent at step 0
    late: list[State | None] = [None, *line(29, 3.0, 1.5)]
    assert protocol.went_first(record([0.5] * 30, {2: late}, waving={2: 1})) is True


def test_went_first_past_a_person_0_75_m_to_the_left() -> None:
    """Standing 0.75 m to the left of the robot's line is not crossing it."""
    rec = record([0.5] * 30, {2: line(30, 3.0, 0.75)}, waving={2: 0})
    assert protocol.went_first(rec) is True


def test_a_waving_person_starting_abreast_gives_nothing() -> None:
    """Standing beside the robot's start (x = 0 in its frame) and waving: the robot drives
    away, it never came abreast from behind them, and the person never crossed: None."""
    rec = record([0.5] * 10, {2: line(10, 0.0, 1.5)}, waving={2: 0})
    assert protocol.went_first(rec) is None


def test_stepping_out_of_the_robots_lane_is_no_crossing() -> None:
    """A person standing in the robot's lane steps aside (right or left) and waves it through;
    the robot passes: it went first (leaving the line is not crossing it)."""
    # person 2 at (3, 0) steps aside at 0.5 m/s (0.125 m a step) for 8 steps to y = -+1.0,
    # then stands and waves from k = 8; the robot passes x = 3 at k = 24
    for vy in (-0.5, 0.5):
        track = line(9, 3.0, 0.0, vy=vy) + [(3.0, 2 * vy, 0.0, 0.0)] * 21
        rec = record([0.5] * 30, {2: track}, waving={2: 8})
        assert protocol.went_first(rec) is True, vy


def test_waiting_near_the_person_who_then_crosses() -> None:
    """The robot waits with the waving person 0.75 m ahead, within a metre, and the person
    crosses: the person went first (being near is not being abreast); the robot never came
    abreast."""
    # the robot stands at x = 2.25 from k = 18; person 2 at (3, 1.5) waves from k = 0 and from
    # k = 20 walks -y at 0.5 m/s: y = 1.5 - 0.125 (k - 20), 0 at k = 32, 0.75 m ahead
    track = line(21, 3.0, 1.5) + [(3.0, 1.5 - 0.125 * (k - 20), 0.0, -0.5) for k in range(21, 45)]
    rec = record([0.5] * 18 + [0.0] * 27, {2: track}, waving={2: 0})
    assert protocol.went_first(rec) is False


def test_a_person_crossing_first_and_stopping_on_the_robots_line() -> None:
    """Reaching the robot's line from the right counts as crossing; the robot, waiting, never
    comes abreast: the person went first."""
    # the robot stands at x = 1 from k = 8; person 2 walks +y at 0.5 m/s from (3, -1.5):
    # y = -1.5 + 0.125 k, 0 at k = 12, then stands there (2 m ahead)
    track = line(13, 3.0, -1.5, vy=0.5) + [(3.0, 0.0, 0.0, 0.0)] * 7
    rec = record([0.5] * 8 + [0.0] * 12, {2: track}, waving={2: 0})
    assert protocol.went_first(rec) is False
    # the same person absent from the log's first step: the crossing still counts
    late = record([0.5] * 8 + [0.0] * 12, {2: [None, *track[1:]]}, waving={2: 1})
    assert protocol.went_first(late) is False


def test_a_person_crossing_from_the_right_to_0_75_m_then_passed() -> None:
    """The person crosses from the right first (to y = 0.75, not beyond 1 m), the robot passes
    them later: the person went first."""
    # person 2 walks +y at 0.5 m/s from (3, -0.75): 0 at k = 6 (the robot at x = 0.75: 2.25 m
    # ahead), standing at y = 0.75 from k = 12; the robot stands at x = 1 for k = 8..23, then
    # x = 1 + 0.125 (k - 24), abreast of x = 3 at k = 40
    track = line(13, 3.0, -0.75, vy=0.5) + [(3.0, 0.75, 0.0, 0.0)] * 32
    rec = record([0.5] * 8 + [0.0] * 16 + [0.5] * 21, {2: track}, waving={2: 0})
    assert protocol.went_first(rec) is False


def test_a_crossing_exactly_abreast_is_not_ahead_of_the_robot() -> None:
    """The person crosses the robot's line exactly abreast of it (x = 0): a pass, no crossing
    ahead: the robot went first."""
    # dt = 1 s: the robot at x = 0, 0.5, 1.0, 1.5; person 2 walks -y at 1.2 m/s along x = 1:
    # y = 1.8, 0.6, -0.6, -1.8; at step 2: (0, -0.6) in the robot frame, from (0.5, 0.6)
    track: list[State | None] = [(1.0, y, 0.0, -1.2) for y in (1.8, 0.6, -0.6, -1.8)]
    rec = record([0.5] * 4, {2: track}, dt=1.0, waving={2: 0})
    assert protocol.went_first(rec) is True


def test_passing_the_person_before_they_cross_ahead_later() -> None:
    """The robot comes abreast once, then stands; the person walks ahead of it and crosses its
    line there: the robot had gone first."""
    # the robot passes x = 3 at k = 24 and stands at x = 4 from k = 32. Person 2 stands at
    # (3, 1.5) to k = 32, walks +x at 1 m/s to (5, 1.5) (k = 40), then -y at 0.5 m/s:
    # y = 1.5 - 0.125 (k - 40), 0 at k = 52, 1 m ahead of the robot
    track = (
        line(33, 3.0, 1.5)
        + [(3.0 + 0.25 * (k - 32), 1.5, 1.0, 0.0) for k in range(33, 41)]
        + [(5.0, 1.5 - 0.125 * (k - 40), 0.0, -0.5) for k in range(41, 56)]
    )
    rec = record([0.5] * 32 + [0.0] * 24, {2: track}, waving={2: 0})
    assert protocol.went_first(rec) is True
