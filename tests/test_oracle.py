"""The oracle backend: documented etiquette rules on hand-made scene descriptions."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from vlm_social_nav.social.answer import parse_answer
from vlm_social_nav.social.prompt import build_prompt
from vlm_social_nav.types import Behavior, DoorState, PersonState, SceneDescription
from vlm_social_nav.vlm.base import VLMError, VLMRequest, make_backend
from vlm_social_nav.vlm.oracle import (
    OracleBackend,
    OracleConfig,
    abreast_y,
    closest_approach,
    ego_speed,
    oracle_behavior,
)


def person(x, y, vx=0.0, vy=0.0, gesturing=False, pid=0):
    return PersonState(x=x, y=y, vx=vx, vy=vy, radius=0.25, gesturing=gesturing, person_id=pid)


def scene(*people, doors=()):
    return SceneDescription(people=tuple(people), doors=tuple(doors))


KEEP = ("straight", "constant")
STOP = ("straight", "stop")
RIGHT_SLOW = ("right", "slow down")
LEFT_SLOW = ("left", "slow down")
STRAIGHT_SLOW = ("straight", "slow down")
DOOR = DoorState(2.5, 0.0, 0.9)

RULE_TABLE = [
    ("empty corridor", scene(), KEEP, "default"),
    ("approaching ahead", scene(person(4.0, 0.3, vx=-1.0)), RIGHT_SLOW, "approach"),
    ("walking away ahead", scene(person(4.0, 0.0, vx=1.0)), KEEP, "default"),
    ("standing on the path", scene(person(4.0, 0.0)), RIGHT_SLOW, "standing"),
    ("standing left of the path", scene(person(4.0, 0.8)), RIGHT_SLOW, "standing"),
    ("standing right of the path", scene(person(4.0, -0.8)), LEFT_SLOW, "standing"),
    ("standing off the path", scene(person(4.0, 1.5)), KEEP, "default"),
    ("standing pair left", scene(person(4.0, 0.4), person(4.0, 1.4)), RIGHT_SLOW, "group"),
    ("standing pair right", scene(person(4.0, -0.4), person(4.0, -1.4)), LEFT_SLOW, "group"),
    ("pair on the path", scene(person(4.0, 0.5), person(4.0, -0.5)), RIGHT_SLOW, "group"),
    (
        "walking pair, centre right",
        scene(person(4.0, 0.1, vx=-1.0), person(4.0, -0.9, vx=-1.0)),
        LEFT_SLOW,
        "group",
    ),
    (
        "two apart are no group",
        scene(person(4.0, 0.1, vx=-1.0), person(4.0, -2.2, vx=-1.0)),
        RIGHT_SLOW,
        "approach",
    ),
    (
        "walking and standing are no group",
        scene(person(4.0, 0.2, vx=-1.0), person(4.0, -0.8)),
        RIGHT_SLOW,
        "approach",
    ),
    ("approaching too far", scene(person(9.0, 0.0, vx=-1.0)), KEEP, "default"),
    ("approaching off path", scene(person(4.0, 2.0, vx=-1.0)), KEEP, "default"),
    ("behind the robot", scene(person(-3.0, 0.0, vx=1.0)), KEEP, "default"),
    ("gesture ahead", scene(person(3.0, 0.0, vx=-0.5, gesturing=True)), STOP, "gesture"),
    ("gesture behind is unseen", scene(person(-2.0, 0.0, gesturing=True)), KEEP, "default"),
    ("about to cross", scene(person(3.0, -1.5, vy=1.0)), STRAIGHT_SLOW, "crossing"),
    ("crossing to the left", scene(person(3.0, -0.5, vy=1.0)), RIGHT_SLOW, "crossing"),
    ("crossing to the right", scene(person(3.0, 0.5, vy=-1.0)), LEFT_SLOW, "crossing"),
    ("crossing close: stop", scene(person(1.5, -0.3, vy=1.0)), STOP, "crossing"),
    ("crossed and leaving", scene(person(3.0, 2.0, vy=1.0)), KEEP, "default"),
    ("person in the doorway", scene(person(3.0, 0.0), doors=[DOOR]), STOP, "doorway"),
    ("heading for the door", scene(person(5.0, 0.0, vx=-1.0), doors=[DOOR]), STOP, "doorway"),
    ("door, person far", scene(person(8.0, 3.0, vy=1.0), doors=[DOOR]), KEEP, "default"),
    ("door with nobody", scene(doors=[DOOR]), KEEP, "default"),
]


@pytest.mark.parametrize(("description", "scene_", "expected", "rule"), RULE_TABLE)
def test_rules_table(description, scene_, expected, rule):
    behavior, name = oracle_behavior(scene_)
    assert (behavior.direction, behavior.speed) == expected, description
    assert name == rule, description


def test_gesture_wins_over_approach():
    s = scene(person(5.0, 0.0, vx=-1.0, pid=1), person(3.0, 0.5, gesturing=True, pid=2))
    assert oracle_behavior(s)[0] == Behavior("straight", "stop")


def test_left_hand_mirrors_the_keep_side_rule_only():
    left = OracleConfig(rules="left-hand")
    assert oracle_behavior(scene(person(4.0, 0.0, vx=-1.0)), left)[0] == Behavior(
        "left", "slow down"
    )
    # Passing behind a crossing person is physics, not etiquette: not mirrored.
    assert oracle_behavior(scene(person(3.0, -0.5, vy=1.0)), left)[0] == Behavior(
        "right", "slow down"
    )


def test_thresholds_are_config_fields():
    s = scene(person(7.0, 0.0, vx=-1.0))
    assert oracle_behavior(s)[1] == "default"
    assert oracle_behavior(s, OracleConfig(approach_range=8.0))[1] == "approach"


def test_backend_answers_in_vlm_format_through_the_real_parser():
    backend = make_backend("oracle")
    for s, expected in [
        (scene(person(4.0, 0.0, vx=-1.0)), Behavior("right", "slow down")),
        (scene(person(3.0, 0.0, gesturing=True)), Behavior("straight", "stop")),
        (scene(), Behavior("straight", "constant")),
    ]:
        reply = backend.query(VLMRequest(prompt="any", scene=s))
        assert reply.text.startswith("Move ")
        assert parse_answer(reply.text) == expected


def test_spec_and_options():
    assert make_backend("oracle:left-hand").config.rules == "left-hand"
    slow = make_backend("oracle", latency_s=2.0)
    assert slow.query(VLMRequest("p", scene=scene())).latency_s == 2.0
    with pytest.raises(ValueError, match="rules"):
        make_backend("oracle:middle")
    with pytest.raises(ValueError, match="approach_range"):
        OracleConfig(approach_range=-1.0)


def test_without_scene_is_a_vlm_error_not_a_crash():
    with pytest.raises(VLMError, match="scene"):
        OracleBackend().query(VLMRequest(prompt="p"))


def test_closest_approach():
    assert closest_approach(0, 0, 1, 0, 2, 1, 10.0) == pytest.approx(1.0)
    assert closest_approach(0, 0, 1, 0, 2, 1, 1.0) == pytest.approx(2**0.5)
    assert closest_approach(0, 0, 0, 0, 3, 4, 1.0) == pytest.approx(5.0)


finite = st.floats(-20, 20, allow_nan=False)


@given(
    st.lists(st.tuples(finite, finite, finite, finite, st.booleans()), max_size=4), st.booleans()
)
def test_always_a_valid_behavior(people, listed):
    s = scene(*[person(x, y, vx, vy, g, i) for i, (x, y, vx, vy, g) in enumerate(people)])
    behavior, name = oracle_behavior(s, speed=0.5, people_listed=listed)
    assert isinstance(behavior, Behavior)
    assert name in {
        "gesture",
        "doorway",
        "crowd",
        "crossing",
        "group",
        "approach",
        "overtake",
        "standing",
        "behind",
        "through_door",
        "resume",
        "default",
    }


# four people in view within 4 m, none of them on course to come within 1 m of the robot
# were it to drive straight at pass_speed 0.4 m/s (relative velocity (vx - 0.4, vy)):
# (3, 2) alongside at 0.4 m/s keeps 3.61 m; (2, -2.5) walking off to the right and (2.5, -1)
# walking ahead faster are nearest now (3.20 m, 2.69 m); the one crossing 1.53 m ahead at
# (1.5, 0.3), walking left off the path, comes nearest at t = 0.34 s: 1.49 m. Alone, that one
# is a "stop" for rule 4.
CROWD = (
    person(3.0, 2.0, vx=0.4, pid=0),
    person(2.0, -2.5, vy=-0.8, pid=1),
    person(2.5, -1.0, vx=0.5, pid=2),
    person(1.5, 0.3, vy=0.9, pid=3),
)


def test_a_yielding_robot_in_a_crowd_sets_off_into_a_gap():
    assert oracle_behavior(scene(CROWD[3]), speed=0.0) == (Behavior(*STOP), "crossing")
    # already yielding (ego speed below yield_speed 0.2 m/s): go on slowly, straight
    for speed in (0.0, 0.1, 0.19):
        assert oracle_behavior(scene(*CROWD), speed=speed) == (
            Behavior("straight", "speed up"),
            "crowd",
        )
    # moving (0.2 and faster) or speed unknown: the yielding rules apply, here the crossing
    # person 1.53 m ahead stops it
    for speed in (0.2, 0.5, None):
        assert oracle_behavior(scene(*CROWD), speed=speed) == (Behavior(*STOP), "crossing")
    assert oracle_behavior(scene(*CROWD), OracleConfig(yield_speed=0.3), speed=0.25)[1] == "crowd"
    # three are no crowd (crowd_count 4): the crossing person stops the robot again
    assert oracle_behavior(scene(*CROWD[1:]), speed=0.0) == (Behavior(*STOP), "crossing")
    assert oracle_behavior(scene(*CROWD[1:]), OracleConfig(crowd_count=3), speed=0.0)[1] == "crowd"


def with_first(first):
    return scene(first, *CROWD[1:])


def test_crowd_waits_while_someone_is_on_course_to_come_near():
    # (2, y) walking at -0.8 m/s: relative -1.2 m/s, abreast of the robot at t = 1.67 s, |y| away
    assert oracle_behavior(with_first(person(2.0, 1.0, vx=-0.8)), speed=0.0)[1] == "crowd"
    assert oracle_behavior(with_first(person(2.0, 0.9, vx=-0.8)), speed=0.0)[1] == "crossing"
    # standing at (2, 0.5): nearest only because the robot drives on at pass_speed, at t = 3 s
    # (0.8, 0.5): 0.94 m (a robot standing still would keep 2.06 m)
    standing = with_first(person(2.0, 0.5))
    assert oracle_behavior(standing, speed=0.0)[1] == "crossing"
    assert oracle_behavior(standing, OracleConfig(crowd_gap=0.9), speed=0.0)[1] == "crowd"
    # (3.9, 0) at -0.2 m/s: relative -0.6 m/s, 2.1 m away at the horizon 3 s, 0.9 m at 5 s
    slow = with_first(person(3.9, 0.0, vx=-0.2))
    assert oracle_behavior(slow, speed=0.0)[1] == "crowd"
    assert oracle_behavior(slow, OracleConfig(crowd_gap_horizon_s=5.0), speed=0.0)[1] == "crossing"


def test_crowd_range_is_inclusive_and_a_config_field():
    at_range = person(4.0, 0.0, vx=0.4, pid=0)  # exactly crowd_range 4.0 m away, keeping it
    beyond = person(4.01, 0.0, vx=0.4, pid=0)
    assert oracle_behavior(with_first(at_range), speed=0.0)[1] == "crowd"
    assert oracle_behavior(with_first(beyond), speed=0.0)[1] == "crossing"
    wide = OracleConfig(crowd_range=4.5)
    assert oracle_behavior(with_first(beyond), wide, speed=0.0)[1] == "crowd"
    # the distance, not x alone: (3.5, 2.5) is 4.30 m away
    aside = person(3.5, 2.5, vx=0.4, pid=0)
    assert oracle_behavior(with_first(aside), speed=0.0)[1] == "crossing"
    assert oracle_behavior(with_first(aside), wide, speed=0.0)[1] == "crowd"


def test_crowd_counts_people_behind_only_when_the_prompt_lists_them():
    behind = with_first(person(-2.0, 0.5, vx=0.4))  # out of the camera's view, 2.06 m
    assert oracle_behavior(behind, speed=0.0)[1] == "crossing"
    assert oracle_behavior(behind, speed=0.0, people_listed=True)[1] == "crowd"
    # the count is by distance, not by view: 4.5 m behind is too far either way
    far = with_first(person(-4.5, 0.0, vx=0.4))
    assert oracle_behavior(far, speed=0.0, people_listed=True)[1] == "crossing"


def test_a_gesture_or_a_door_in_use_still_stops_the_robot_in_a_crowd():
    assert oracle_behavior(scene(*CROWD), speed=0.0)[1] == "crowd"
    gesturing = with_first(person(3.0, 2.0, vx=0.4, gesturing=True))
    assert oracle_behavior(gesturing, speed=0.0) == (Behavior(*STOP), "gesture")
    in_door = scene(*CROWD, doors=(DOOR,))  # (2.5, -1) walks past the gap (2.5, 0) 1.0 m off
    assert oracle_behavior(in_door, speed=0.0) == (Behavior(*STOP), "doorway")


def test_abreast_y_is_where_a_person_will_be_when_the_robot_comes_abreast():
    config = OracleConfig()  # pass_horizon_s 3 s
    # closing at 0.5 + 1.0 = 1.5 m/s from 4 m: abreast at t = 8/3 s, y = 2 - 0.5 * 8/3
    assert abreast_y(person(4.0, 2.0, vx=-1.0, vy=-0.5), 0.5, config) == pytest.approx(2 / 3)
    # from 9 m that is 6 s away: the horizon, 3 s, y = 2 - 1.5
    assert abreast_y(person(9.0, 2.0, vx=-1.0, vy=-0.5), 0.5, config) == pytest.approx(0.5)
    short = OracleConfig(pass_horizon_s=1.0)
    assert abreast_y(person(4.0, 2.0, vx=-1.0, vy=-0.5), 0.5, short) == pytest.approx(1.5)
    # unknown ego speed: 0 (closing at 1 m/s from 2 m: t = 2 s)
    assert abreast_y(person(2.0, 2.0, vx=-1.0, vy=-0.5), None, config) == pytest.approx(1.0)
    # not closing in (walking away as fast, or faster) or not ahead: where they are
    assert abreast_y(person(4.0, 2.0, vx=0.5, vy=-0.5), 0.5, config) == 2.0
    assert abreast_y(person(4.0, 2.0, vx=1.0, vy=-0.5), 0.5, config) == 2.0
    assert abreast_y(person(-1.0, 2.0, vx=-1.0, vy=-0.5), 0.5, config) == 2.0
    assert abreast_y(person(0.0, 2.0, vx=-1.0, vy=-0.5), 0.5, config) == 2.0
    # close ahead: 0.5 m at 1.5 m/s, t = 1/3 s
    assert abreast_y(person(0.5, 2.0, vx=-1.0, vy=-0.5), 0.5, config) == pytest.approx(11 / 6)


def test_a_group_drifting_toward_the_path_is_not_passed_yet():
    # three abreast at y 1.2, 1.95, 2.7 (centre left: pass right), walking at (-1, -0.45): at
    # 0.5 m/s the robot is abreast in 8/3 s, when the nearest is at y = 0.0, not beyond
    # pass_offset 1.0 as now
    drifting = [person(4.0, y, vx=-1.0, vy=-0.45, pid=i) for i, y in enumerate((1.2, 1.95, 2.7))]
    assert oracle_behavior(scene(*drifting), speed=0.5) == (Behavior(*RIGHT_SLOW), "group")
    parallel = [person(4.0, y, vx=-1.0, pid=i) for i, y in enumerate((1.2, 1.95, 2.7))]
    assert oracle_behavior(scene(*parallel), speed=0.5) == (Behavior(*STRAIGHT_SLOW), "group")
    # one person approaching the same way: (4, 1.1) is at y = 1.1 - 0.3 * 8/3 = 0.3 abreast
    assert oracle_behavior(scene(person(4.0, 1.1, vx=-1.0, vy=-0.3)), speed=0.5) == (
        Behavior(*RIGHT_SLOW),
        "approach",
    )
    assert oracle_behavior(scene(person(4.0, 1.1, vx=-1.0)), speed=0.5) == (
        Behavior(*STRAIGHT_SLOW),
        "approach",
    )
    # the robot's own speed counts: (2, 0.7) drifting out at 0.2 m/s is at y = 0.97 when a
    # robot at 0.5 m/s is abreast (t = 4/3 s), not yet passed; at 1.1 for a standing robot
    drifting_out = person(2.0, 0.7, vx=-1.0, vy=0.2)
    assert oracle_behavior(scene(drifting_out), speed=0.5) == (Behavior(*RIGHT_SLOW), "approach")
    group_out = [person(2.0, y, vx=-1.0, vy=0.2, pid=i) for i, y in enumerate((0.7, 1.45, 2.2))]
    assert oracle_behavior(scene(*group_out), speed=0.5) == (Behavior(*RIGHT_SLOW), "group")
    # overtaking (3, -1.1) walking at (0.4, 0.1) at 0.6 m/s: closing at 0.2 m/s, abreast after
    # the horizon, 3 s: y = -0.8, not yet pass_offset to the right; walking straight: passed
    drifting_slow = person(3.0, -1.1, vx=0.4, vy=0.1)
    assert oracle_behavior(scene(drifting_slow), speed=0.6) == (
        Behavior("left", "speed up"),
        "overtake",
    )
    assert oracle_behavior(scene(person(3.0, -1.1, vx=0.4)), speed=0.6) == (
        Behavior("straight", "speed up"),
        "overtake",
    )
    # a standing person (0.15 m/s, below standing_speed) stepping toward the path: at 0.5 m/s
    # abreast after the horizon, y = 1.05 - 0.45 = 0.6
    shuffling = person(3.0, 1.05, vy=-0.15)
    assert oracle_behavior(scene(shuffling), speed=0.5) == (Behavior(*RIGHT_SLOW), "standing")
    assert oracle_behavior(scene(person(3.0, 1.05)), speed=0.5) == (
        Behavior(*STRAIGHT_SLOW),
        "standing",
    )


def test_resume_after_a_stop_when_the_way_is_clear():
    clear = scene(person(4.0, 0.0, vx=1.0))  # walking away: no hazard
    assert oracle_behavior(clear, speed=0.0) == (Behavior("straight", "speed up"), "resume")
    assert oracle_behavior(clear, speed=0.3) == (Behavior("straight", "speed up"), "resume")
    assert oracle_behavior(clear, speed=0.6) == (Behavior("straight", "constant"), "default")
    assert oracle_behavior(clear, speed=None)[1] == "default"
    gesture = scene(person(3.0, 0.0, gesturing=True))
    assert oracle_behavior(gesture, speed=0.0) == (Behavior("straight", "stop"), "gesture")


def test_a_stopped_robot_waits_for_an_approaching_person():
    coming = scene(person(3.0, 0.3, vx=-1.0))
    assert oracle_behavior(coming, speed=0.0) == (Behavior("straight", "stop"), "approach")
    assert oracle_behavior(coming, speed=0.5) == (Behavior("right", "slow down"), "approach")


def test_after_waiting_it_lines_up_with_a_free_door():
    off_left = DoorState(3.0, 1.0, 0.9)  # 18 deg to the left
    ahead = DoorState(3.0, 0.2, 0.9)  # 4 deg: already lined up
    assert oracle_behavior(scene(doors=[off_left]), speed=0.0) == (
        Behavior("left", "speed up"),
        "through_door",
    )
    # at 0.6 m/s, above pass_speed 0.4: turn into the door slowing down
    assert oracle_behavior(scene(doors=[DoorState(3.0, -1.0, 0.9)]), speed=0.6) == (
        Behavior("right", "slow down"),
        "through_door",
    )
    assert oracle_behavior(scene(doors=[ahead]), speed=0.0) == (
        Behavior("straight", "speed up"),
        "resume",
    )
    busy = scene(person(3.2, 1.0), doors=[off_left])  # someone in the door: wait
    assert oracle_behavior(busy, speed=0.0) == (Behavior("straight", "stop"), "doorway")


def test_reads_the_ego_speed_from_the_papers_prompt():
    for v in (0.0, 0.05, 0.28, 0.7):
        assert ego_speed(build_prompt(v, 0.0)) == pytest.approx(v, abs=0.005)
    assert ego_speed("no ego state here") is None
    backend = make_backend("oracle")
    stopped = backend.query(VLMRequest(prompt=build_prompt(0.0, 0.0), scene=scene()))
    moving = backend.query(VLMRequest(prompt=build_prompt(0.6, 0.0), scene=scene()))
    assert parse_answer(stopped.text) == Behavior("straight", "speed up")
    assert parse_answer(moving.text) == Behavior("straight", "constant")


def test_people_behind_count_only_when_the_prompt_lists_them():
    overtaker = scene(person(-2.0, 0.3, vx=1.0))
    # without the people section a VLM cannot know of someone behind it
    assert oracle_behavior(overtaker, speed=0.5)[1] == "default"
    behavior, rule = oracle_behavior(overtaker, speed=0.5, people_listed=True)
    assert (behavior.direction, behavior.speed, rule) == ("right", "constant", "behind")
    left = OracleConfig(rules="left-hand")
    straight_behind = scene(person(-2.0, 0.0, vx=1.0))
    assert oracle_behavior(straight_behind, left, speed=0.5, people_listed=True)[0].direction == (
        "left"
    )
    # closing speed 1.0 - 0.95 = 0.05 < approach_min_speed 0.1: not overtaking
    assert oracle_behavior(overtaker, speed=0.95, people_listed=True)[1] != "behind"
    # farther than behind_range (3 m) or off the path (|y| > 1.2 m): ignored
    assert (
        oracle_behavior(scene(person(-3.5, 0.0, vx=1.0)), speed=0.5, people_listed=True)[1]
        == "default"
    )
    assert (
        oracle_behavior(scene(person(-2.0, 1.5, vx=1.0)), speed=0.5, people_listed=True)[1]
        == "default"
    )


def test_backend_reads_the_people_section_of_the_prompt():
    from vlm_social_nav.social.prompt import describe_people
    from vlm_social_nav.types import RobotState, TrackedPerson

    overtaker = scene(person(-2.0, 0.3, vx=1.0))
    state = RobotState(0.0, 0.0, 0.0, 0.5, 0.0)
    lines = describe_people([TrackedPerson(1, -2.0, 0.3, 1.0, 0.0)], state)
    with_people = build_prompt(0.5, 0.0, people=lines)
    backend = OracleBackend()
    assert backend.query(VLMRequest(prompt=with_people, scene=overtaker)).text == (
        "Move right with constant"
    )
    assert backend.query(VLMRequest(prompt=build_prompt(0.5, 0.0), scene=overtaker)).text == (
        "Move straight with constant"
    )


def test_overtaking_a_slower_person_on_the_rule_sets_side():
    slow = scene(person(3.0, 0.2, vx=0.4))
    behavior, rule = oracle_behavior(slow, speed=0.6)  # closing at 0.2 m/s >= 0.1
    assert (behavior.direction, behavior.speed, rule) == ("left", "speed up", "overtake")
    mirrored = oracle_behavior(slow, OracleConfig(rules="left-hand"), speed=0.6)[0]
    assert mirrored.direction == "right"
    # closing at 0.05 m/s only: no overtaking (the default: keep going)
    assert oracle_behavior(slow, speed=0.45)[1] != "overtake"
    # already 1.0 m (pass_offset) to the person's left: straight on, still speeding up
    beside = oracle_behavior(scene(person(3.0, -1.0, vx=0.4)), speed=0.6)[0]
    assert (beside.direction, beside.speed) == ("straight", "speed up")
    assert oracle_behavior(scene(person(3.0, -0.99, vx=0.4)), speed=0.6)[0].direction == "left"


@pytest.mark.parametrize(
    ("speed", "pace"),
    [(0.0, "speed up"), (0.24, "speed up"), (0.25, "constant"), (0.39, "constant"),
     (0.4, "slow down"), (0.7, "slow down")],
)  # fmt: skip
def test_standing_people_are_passed_at_the_passing_pace(speed, pace):
    # pass_speed 0.4, speed_band 0.15: slow down from 0.4, speed up below 0.25
    assert oracle_behavior(scene(person(4.0, 0.5)), speed=speed)[0].speed == pace
    group = scene(person(4.0, 0.4), person(4.0, 1.4))
    assert oracle_behavior(group, speed=speed)[0].speed == pace


def test_passing_clear_goes_straight_instead_of_turning_further():
    # the standing person is 1.0 m (pass_offset) to the left: passing clear, go straight
    assert oracle_behavior(scene(person(3.0, 1.0)))[0].direction == "straight"
    assert oracle_behavior(scene(person(3.0, 0.99)))[0].direction == "right"
    # a pair whose nearer member is 1.0 m to the right: straight; 0.9 m: keep turning left
    assert oracle_behavior(scene(person(3.0, -1.0), person(3.0, -1.15)))[0].direction == (
        "straight"
    )
    assert oracle_behavior(scene(person(3.0, -0.9), person(3.0, -1.15)))[0].direction == "left"
    # an approaching person 1.0 m to the left: keep going straight, slowly
    approach = oracle_behavior(scene(person(4.0, 1.0, vx=-1.0)))
    assert approach == (Behavior("straight", "slow down"), "approach")


def test_a_door_ahead_is_passed_at_the_passing_pace():
    door = DoorState(2.0, 1.0, 0.9)  # 26.6 deg to the left: turn toward it
    assert oracle_behavior(scene(doors=[door]), speed=0.1)[0] == Behavior("left", "speed up")
    assert oracle_behavior(scene(doors=[door]), speed=0.3)[0] == Behavior("left", "constant")
    assert oracle_behavior(scene(doors=[door]), speed=0.5)[0] == Behavior("left", "slow down")
    ahead = DoorState(2.0, 0.0, 0.9)  # aligned: no turn, and no rush through the door
    assert oracle_behavior(scene(doors=[ahead]), speed=0.3) == (
        Behavior("straight", "constant"),
        "default",
    )
