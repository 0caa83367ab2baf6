"""The reflex rules by hand, at their boundaries: the cases that tell social/reflexes.py's
mutants apart (make mutants MODULE=social/reflexes.py).

Unless a test says otherwise the robot stands at the origin facing +x and drives at 0.5 m/s,
so the robot frame is the world frame and every position, speed and time is worked out by
hand in the comments. Boundary cases use values exact in binary (3.0, 0.2, 6.0, ...).
"""

from __future__ import annotations

import math

import pytest

from vlm_social_nav.social import reflexes
from vlm_social_nav.social.reflexes import (
    ApproachConfig,
    ApproachReflex,
    DoorConfig,
    DoorReflex,
    GestureConfig,
    GestureReflex,
    ReflexContext,
    ReflexRule,
    ReflexRuleConfig,
    closest_approach,
    make_reflexes,
    reflex_names,
    register_reflex,
    speed_toward,
)
from vlm_social_nav.types import Detection, RobotState, TrackedPerson

ROBOT = RobotState(0.0, 0.0, 0.0, 0.5, 0.0)  # at the origin, facing +x, 0.5 m/s
DOOR = Detection("door", (0, 0, 60, 200), score=0.7)


def person(x: float, y: float, vx: float, vy: float) -> TrackedPerson:
    return TrackedPerson(1, x, y, vx, vy)


def context(detections=(), people=(), state: RobotState = ROBOT) -> ReflexContext:
    return ReflexContext(tuple(detections), tuple(people), state, min_score=0.25)


# -- the geometry helpers -----------------------------------------------------------------


def test_robot_frame_of_a_robot_away_from_the_origin_facing_north() -> None:
    """Robot at (1, 2) heading pi/2 (cos 0, sin 1): forward is +y, left is -x. A person at
    (1.5, 5): dx = 0.5, dy = 3 -> forward c*dx + s*dy = 3, left -s*dx + c*dy = -0.5 (to the
    right). Velocity (0.3, -1): forward c*0.3 + s*(-1) = -1 (coming at the robot), left
    -s*0.3 + c*(-1) = -0.3. Tolerance: cos(pi/2) is 6e-17, not 0, in floats."""
    state = RobotState(1.0, 2.0, math.pi / 2, 0.5, 0.0)
    got = person(1.5, 5.0, 0.3, -1.0).seen_from(state)  # the reflexes' robot frame
    assert got == pytest.approx((3.0, -0.5, -1.0, -0.3), abs=1e-12)


def test_speed_toward_by_hand() -> None:
    """Speed toward the origin = -(x*vx + y*vy) / |(x, y)|."""
    # (3, 4) moving (-0.3, -0.4): -(-0.9 - 1.6) / 5 = 0.5, both terms and the full norm count
    assert speed_toward(3.0, 4.0, -0.3, -0.4) == pytest.approx(0.5)
    # at distance exactly 1: -(1 * -0.5) / 1 = 0.5 (distance 1 is no special case)
    assert speed_toward(1.0, 0.0, -0.5, 0.0) == 0.5
    # at the origin itself: no direction, 0 by definition (and no division by zero)
    assert speed_toward(0.0, 0.0, 1.0, 1.0) == 0.0


def test_closest_approach_special_speeds() -> None:
    """No relative motion: now is the closest (t = 0, no division by zero); a relative speed
    of exactly 1 m/s is no special case: (3, 0.5) moving (-1, 0) is closest at t = 3, 0.5 m."""
    assert closest_approach(2.0, 1.0, 0.0, 0.0) == (0.0, math.sqrt(5.0))
    assert closest_approach(3.0, 0.5, -1.0, 0.0) == pytest.approx((3.0, 0.5))


# -- registry and errors ------------------------------------------------------------------


def test_register_reflex_names_the_class_and_makes_it_buildable(monkeypatch) -> None:
    """A rule registered by name gets that name and is what make_reflexes builds for it (in
    a copy of the registry, so the real one is untouched)."""
    monkeypatch.setattr(reflexes, "_REFLEXES", dict(reflexes._REFLEXES))

    class Sneeze(ReflexRule):
        def fires(self, context: ReflexContext) -> bool:
            return True

    assert register_reflex("sneeze")(Sneeze) is Sneeze
    assert Sneeze.name == "sneeze"
    assert "sneeze" in reflex_names()
    (rule,) = make_reflexes({"sneeze": {"hold_s": 2.0}}, "X")
    assert type(rule) is Sneeze and rule.config == ReflexRuleConfig(hold_s=2.0)


def test_a_bad_option_is_one_line_naming_the_field_and_the_reason() -> None:
    """pydantic's first three lines ("1 validation error for ApproachConfig", "ttca_s",
    "  Input should be greater than 0 [...]") joined by spaces after the rule's path; the
    fourth (the "For further information" link) is left out."""
    with pytest.raises(ValueError) as info:
        make_reflexes({"approach": {"ttca_s": -1}}, "AdvisorConfig.reflex_rules")
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(
        "AdvisorConfig.reflex_rules.approach: 1 validation error for ApproachConfig ttca_s   "
        "Input should be greater than 0"
    )
    assert "further information" not in message


# -- the confidence gate ------------------------------------------------------------------


def test_a_score_exactly_at_min_score_is_a_cue() -> None:
    """score >= min_score (0.25): a gesture or a door box scoring exactly 0.25 counts."""
    gesture = Detection("gesture", (130, 30, 150, 60), score=0.25)
    assert GestureReflex(GestureConfig()).fires(context([gesture]))
    door = Detection("door", (0, 0, 60, 200), score=0.25)
    coming = person(5.5, 0.0, -1.0, 0.0)  # closing 1 + 0.5 m/s: 5.5 m in 3.7 s <= 4 s
    assert DoorReflex(DoorConfig()).fires(context([door], [coming]))


# -- the approach rule --------------------------------------------------------------------


def approach(p: TrackedPerson, state: RobotState = ROBOT, **config) -> bool:
    return ApproachReflex(ApproachConfig(**config)).fires(context(people=[p], state=state))


def test_approach_range_is_the_full_distance_and_inclusive() -> None:
    """range 3 m. At (3, 0) walking -1 m/s: distance exactly 3 (not beyond), relative speed
    -1.5 m/s: closest approach 0 m at t = 2 s -> fires. At (2.9, 0.8): distance
    sqrt(8.41 + 0.64) = 3.008 m > 3 -> ignored, although |x| = 2.9 and |y| = 0.8 are each
    within range and it would pass 0.8 m off (<= clearance 1) at t = 2.9 / 1.5 = 1.93 s."""
    assert approach(person(3.0, 0.0, -1.0, 0.0), range=3.0)
    assert not approach(person(2.9, 0.8, -1.0, 0.0), range=3.0)


def test_approach_needs_both_range_and_own_speed() -> None:
    """Within range, head-on, but walking at only 0.1 m/s (< min_speed 0.2): no reflex, even
    though the robot's 0.5 m/s closes the 2 m in 2 / 0.6 = 3.3 s <= ttca 4 s, 0 m off."""
    assert not approach(person(2.0, 0.0, -0.1, 0.0))


def test_a_standing_person_is_not_approaching_even_with_min_speed_zero() -> None:
    """min_speed 0: a standing person's speed toward the robot (0) passes that gate, but the
    head-on gate wants a velocity against the robot's heading (vx < 0): vx = 0 is not. (The
    robot itself would reach them: 1.5 m at 0.5 m/s in 3 s, 0 m off.)"""
    assert not approach(person(1.5, 0.0, 0.0, 0.0), min_speed=0.0)


def test_head_on_ratio_boundary() -> None:
    """Head-on: |vy| <= head_on_ratio (1) * -vx. At (2, 0.5) walking (-0.5, -0.5), exactly 45
    degrees: |vy| = 0.5 = 1 * 0.5 is head-on. Speed toward the robot -(2*-0.5 + 0.5*-0.5) /
    2.06 = 0.61 m/s; relative velocity (-1, -0.5): t = 2.25 / 1.25 = 1.8 s at (0.2, -0.4),
    0.45 m -> fires. At (2, 1) walking (-0.5, -0.8): |vy| 0.8 > 0.5, more sideways than
    head-on -> left to the VLM, though it would pass 0.47 m off (relative (-1, -0.8): t = 2.8
    / 1.64 = 1.71 s at (0.29, -0.37)) and its speed toward the robot is 1.8 / 2.24 = 0.8."""
    assert approach(person(2.0, 0.5, -0.5, -0.5))
    assert not approach(person(2.0, 1.0, -0.5, -0.8))


def test_approach_time_boundaries() -> None:
    """Closest approach in (0, ttca_s]. At (1, 0.3) walking -1 m/s: relative -1.5 m/s, closest
    0.3 m off at t = 1 / 1.5 = 0.67 s (under 1 s, still in the future) -> fires. At (-0.5, 1)
    walking (-0.5, -0.5) with the robot at 0.7 m/s and clearance 1.2: speed toward the robot
    -(0.25 - 0.5) / 1.118 = 0.22 m/s, head-on (|vy| = -vx), but the relative velocity
    (-1.2, -0.5) points away: x*rvx + y*rvy = 0.6 - 0.5 > 0, so now (t = 0) is the closest,
    1.118 m <= 1.2 -> no reflex: the closest approach is not ahead."""
    assert approach(person(1.0, 0.3, -1.0, 0.0))
    fast = RobotState(0.0, 0.0, 0.0, 0.7, 0.0)
    assert not approach(person(-0.5, 1.0, -0.5, -0.5), state=fast, clearance=1.2)


def test_approach_clearance_ttca_and_min_speed_are_inclusive() -> None:
    """At (4, 1) walking -1 m/s: relative -1.5 m/s, closest at t = 2.67 s exactly 1.0 m off
    (the lateral offset) = clearance -> fires. At (6, 0) walking -1 m/s: closest (0 m) at
    t = 6 / 1.5 = 4 s = ttca_s -> fires. At (2, 0) walking exactly min_speed 0.2 m/s:
    relative -0.7 m/s, 0 m off at 2 / 0.7 = 2.9 s -> fires."""
    assert approach(person(4.0, 1.0, -1.0, 0.0))
    assert approach(person(6.0, 0.0, -1.0, 0.0))
    assert approach(person(2.0, 0.0, -0.2, 0.0))


def test_approach_looks_past_people_who_do_not_count() -> None:
    """The first person is out of range (9 m), the second crosses (vx 0, sideways 1 m/s), the
    third comes head-on (4 m ahead, 0.3 m left, 1 m/s: 0.3 m off in 2.67 s): it fires."""
    rule = ApproachReflex(ApproachConfig())
    people = [person(9.0, 0.0, -1.0, 0.0), person(1.0, 1.0, 0.0, -1.0), person(4.0, 0.3, -1.0, 0.0)]
    assert rule.fires(context(people=people))


# -- the door rule ------------------------------------------------------------------------


def door(p: TrackedPerson | list[TrackedPerson], **config) -> bool:
    people = p if isinstance(p, list) else [p]
    return DoorReflex(DoorConfig(**config)).fires(context([DOOR], people))


def test_door_uses_the_full_distance() -> None:
    """At (5, 3) walking -1 m/s (along -x): d = sqrt(34) = 5.83 m, own speed toward the robot
    5 / 5.83 = 0.857, the robot's 0.5 * 5 / 5.83 = 0.429: closing 1.286 m/s, met in 4.53 s >
    horizon 4 s -> no reflex. (With d = |x| = 5 the test would read 5 <= 4 * 1.357.)"""
    assert not door(person(5.0, 3.0, -1.0, 0.0))


def test_door_a_person_standing_ahead_is_no_door_in_use() -> None:
    """Standing 1.5 m ahead: own speed 0 < min_speed 0.2 -> no reflex, though the robot alone
    (0.5 m/s) would close the gap in 3 s <= 4 s."""
    assert not door(person(1.5, 0.0, 0.0, 0.0))


def test_door_ahead_means_x_above_zero() -> None:
    """Abeam (x = 0, 1 m left) walking at the robot at 1 m/s: not ahead -> no reflex (it would
    meet in 1 s). At x = 0.8 (less than 1 m ahead) walking -1 m/s: closing 1.5 m/s, 0.53 s
    -> fires."""
    assert not door(person(0.0, 1.0, 0.0, -1.0))
    assert door(person(0.8, 0.0, -1.0, 0.0))


def test_door_range_speed_and_horizon_are_inclusive() -> None:
    """range 3: a person exactly 3 m ahead walking -1 m/s (meet in 3 / 1.5 = 2 s) counts. Own
    speed exactly min_speed: 1 m ahead at 0.2 m/s, closing 0.2 + 0.5 = 0.7 m/s, 1.43 s ->
    fires. Met exactly at the horizon: 6 m ahead at 1 m/s, closing 1.5 m/s: 6 = 1.5 * 4."""
    assert door(person(3.0, 0.0, -1.0, 0.0), range=3.0)
    assert door(person(1.0, 0.0, -0.2, 0.0))
    assert door(person(6.0, 0.0, -1.0, 0.0))


def test_door_looks_past_a_person_behind() -> None:
    """The first person is behind the robot (skipped), the second comes through the door
    (5.5 m at 1.5 m/s closing: 3.7 s <= 4 s): it fires."""
    assert door([person(-2.0, 0.0, 1.0, 0.0), person(5.5, 0.0, -1.0, 0.0)])
