"""Scenario files: the packaged ones load, and broken files give errors naming file and field."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import pytest
import yaml

from vlm_social_nav.sim.scenario import (
    SCENARIO_DIR,
    Scenario,
    load_scenario,
    parse_scenario,
    scenario_names,
)

PROTOCOL = ("frontal_approach", "frontal_gesture", "intersection", "narrow_doorway")


def test_packaged_scenarios_are_listed_and_load_by_name_and_path():
    names = scenario_names()
    for name in (*PROTOCOL, "open_crowd"):
        assert name in names
        by_name = load_scenario(name)
        by_path = load_scenario(SCENARIO_DIR / f"{name}.yaml")
        assert isinstance(by_name, Scenario)
        assert by_name == by_path
        assert by_name.name == name


def test_protocol_scenarios_are_realistic():
    expected = {
        "frontal_approach": "pass_right",
        "frontal_gesture": "stop_on_gesture",
        "intersection": "pass_behind_or_stop",
        "narrow_doorway": "yield_at_door",
    }
    for name, behaviour in expected.items():
        sc = load_scenario(name)
        assert sc.expected == behaviour
        assert 20.0 <= sc.timeout <= 60.0
        assert len(sc.pedestrians) == 1
        ped = sc.pedestrians[0]
        assert 0.5 <= ped.speed[0] <= ped.speed[1] <= 1.6
        start = sc.robot.start
        distance = math.hypot(sc.robot.goal[0] - start[0], sc.robot.goal[1] - start[1])
        assert 8.0 <= distance <= 15.0
    gesture = load_scenario("frontal_gesture").pedestrians[0].events[0]
    assert gesture.action == "gesture" and gesture.when.robot_within is not None
    door = load_scenario("narrow_doorway").map.doors[0]
    assert 0.9 <= door.width <= 1.0
    walls_y = sorted({w.segment[1] for w in load_scenario("frontal_approach").map.walls
                      if w.segment[1] == w.segment[3]})
    assert 2.5 <= walls_y[-1] - walls_y[0] <= 3.0  # corridor width


def test_number_means_fixed_range_and_list_means_uniform_range():
    data = yaml.safe_load((SCENARIO_DIR / "frontal_approach.yaml").read_text())
    data["pedestrians"][0]["speed"] = 1.1
    data["pedestrians"][0]["start_delay"] = [0.5, 2.0]
    sc = parse_scenario(data)
    assert sc.pedestrians[0].speed == (1.1, 1.1)
    assert sc.pedestrians[0].start_delay == (0.5, 2.0)


def _base() -> dict:
    return yaml.safe_load((SCENARIO_DIR / "frontal_gesture.yaml").read_text())


def _set(data: dict, path: str, value) -> dict:
    data = copy.deepcopy(data)
    *parents, last = path.split(".")
    node = data
    for key in parents:
        node = node[int(key)] if key.isdigit() else node[key]
    if value is _DELETE:
        del node[last]
    else:
        node[int(last) if last.isdigit() else last] = value
    return data


_DELETE = object()

# (what is broken, path to set, value, fragments the error must contain)
BROKEN = [
    ("unknown top-level key", "colour", "red", ["field 'colour'", "allowed keys", "pedestrians"]),
    ("unknown pedestrian key", "pedestrians.0.spede", 1.0,
     ["field 'pedestrians.0.spede'", "allowed keys", "speed"]),
    ("unknown behaviour", "pedestrians.0.behavior", "Boids",
     ["field 'pedestrians.0.behavior'", "'SocialForce' or 'ORCA'"]),
    ("unknown expected behaviour", "expected", "dance",
     ["field 'expected'", "pass_right", "yield_at_door"]),
    ("wrong type", "timeout", "long", ["field 'timeout'", "number"]),
    ("negative timeout", "timeout", -5, ["field 'timeout'", "greater than 0"]),
    ("zero goal tolerance", "robot.goal_tolerance", 0.0,
     ["field 'robot.goal_tolerance'", "greater than 0"]),
    ("speed range reversed", "pedestrians.0.speed", [1.2, 0.9],
     ["field 'pedestrians.0.speed'", "low <= high"]),
    ("speed too high", "pedestrians.0.speed", [1.0, 9.0],
     ["field 'pedestrians.0.speed'", "(0, 2.5]"]),
    ("range of three", "pedestrians.0.start_delay", [0, 1, 2],
     ["field 'pedestrians.0.start_delay'", "[low, high]"]),
    ("no waypoints", "pedestrians.0.waypoints", [],
     ["field 'pedestrians.0.waypoints'", "at least 1"]),
    ("both triggers", "pedestrians.0.events.0.when", {"at_time": 1.0, "robot_within": 3.0},
     ["field 'pedestrians.0.events.0.when'", "exactly one of 'at_time' or 'robot_within'"]),
    ("no trigger", "pedestrians.0.events.0.when", {},
     ["field 'pedestrians.0.events.0.when'", "exactly one"]),
    ("unknown action", "pedestrians.0.events.0.action", "dance",
     ["field 'pedestrians.0.events.0.action'", "'wait', 'gesture' or 'wave'"]),
    ("missing robot", "robot", _DELETE, ["field 'robot'", "required field is missing"]),
    ("zero-length wall", "map.walls.0.segment", [1.0, 1.0, 1.0, 1.0],
     ["field 'map.walls.0.segment'", "zero length"]),
    ("door too narrow", "map.doors", [{"center": [5, 0], "width": 0.3}],
     ["field 'map.doors.0.width'", "greater than 0.5"]),
    ("pedestrian too big", "pedestrians.0.radius", 2.0,
     ["field 'pedestrians.0.radius'", "less than or equal to 0.5"]),
    ("negative jitter", "randomization.robot_start_jitter", [-0.1, 0.0, 0.0],
     ["field 'randomization.robot_start_jitter'", ">= 0"]),
]


@pytest.mark.parametrize(("what", "path", "value", "fragments"), BROKEN,
                         ids=[b[0] for b in BROKEN])
def test_broken_scenario_files_name_file_field_and_rule(tmp_path: Path, what, path, value,
                                                        fragments):
    file = tmp_path / "broken.yaml"
    file.write_text(yaml.safe_dump(_set(_base(), path, value)))
    with pytest.raises(ValueError) as info:
        load_scenario(file)
    message = str(info.value)
    assert str(file) in message
    for fragment in fragments:
        assert fragment in message, f"{what}: {fragment!r} not in {message!r}"


def test_invalid_yaml_and_non_mapping_and_missing_files(tmp_path: Path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(ValueError, match=r"bad\.yaml: not valid YAML"):
        load_scenario(bad)
    listy = tmp_path / "list.yaml"
    listy.write_text("- 1\n- 2\n")
    with pytest.raises(ValueError, match=r"list\.yaml: expected a mapping"):
        load_scenario(listy)
    with pytest.raises(ValueError, match="scenario file not found"):
        load_scenario(tmp_path / "absent.yaml")
    with pytest.raises(ValueError, match=r"unknown scenario 'corridor_9'.*frontal_approach"):
        load_scenario("corridor_9")


def test_a_user_scenario_with_a_crowd_validates_its_ranges():
    data = _set(_base(), "crowd", {"count": [5, 2], "area": [0, 0, 5, 5]})
    with pytest.raises(ValueError, match=r"field 'crowd'.*0 <= low <= high"):
        parse_scenario(data, source="mine.yaml")
    data = _set(_base(), "crowd", {"count": [1, 3], "area": [0, 0, 5, 5], "speed": 1.0})
    assert parse_scenario(data).crowd.count == (1, 3)


# -- groups, the wave action, suites ---------------------------------------------------------

from vlm_social_nav.sim.scenario import (  # noqa: E402
    EXPECTED_BEHAVIORS,
    StandingGroupSpec,
    WalkingGroupSpec,
    suite_scenarios,
)

FRANCIS_REQUIRED = (
    "pedestrian_overtaking", "robot_overtaking", "down_path", "pedestrian_obstruction",
    "intersection_wait_gesture", "intersection_proceed_gesture", "blind_corner",
    "narrow_hallway", "entering_room", "exiting_room", "parallel_traffic",
    "perpendicular_traffic", "circular_crossing", "crowd", "group_standing_pair",
    "group_standing_three", "group_walking_pair", "group_walking_three",
)


def _corridor(groups: list, boxes: list | None = None) -> dict:
    """A 4 m wide corridor (walls at y = +-2, 0.1 m thick, x in [-3, 16]) with `groups`."""
    data = yaml.safe_load((SCENARIO_DIR / "frontal_approach.yaml").read_text())
    data["map"]["walls"] = [
        {"segment": [-3.0, 2.0, 16.0, 2.0]},
        {"segment": [-3.0, -2.0, 16.0, -2.0]},
        {"segment": [-3.0, -2.0, -3.0, 2.0]},
        {"segment": [16.0, -2.0, 16.0, 2.0]},
    ]
    data["map"]["boxes"] = boxes or []
    data["pedestrians"] = []
    data["groups"] = groups
    return data


def test_group_specs_with_their_defaults_and_ranges():
    sc = parse_scenario(_corridor([
        {"kind": "standing", "center": [6.0, 0.5], "yaw": [1.3, 1.8]},
        {"kind": "walking", "start": [13.0, 0.0], "waypoints": [[-2.0, 0.0]], "members": 3,
         "speed": 1.1},
    ]))
    standing, walking = sc.groups
    assert isinstance(standing, StandingGroupSpec) and isinstance(walking, WalkingGroupSpec)
    assert (standing.members, standing.radius, standing.yaw) == (2, 0.7, (1.3, 1.8))
    assert standing.duration is None and standing.waypoints == []
    assert (walking.members, walking.spacing, walking.speed) == (3, 0.75, (1.1, 1.1))
    assert walking.start_delay == (0.0, 0.0) and walking.member_radius == 0.25


BAD_GROUPS = [
    # a pair 1.4 m across, centred 1.5 m off the corridor's axis: member 1 at (6, 2.2)
    ("in a wall", [{"kind": "standing", "center": [6.0, 1.5], "yaw": 1.5707963}], None,
     "field 'groups.0': member 0 at (6.00, 2.20) is inside wall map.walls.0"),
    ("near a wall", [{"kind": "walking", "start": [10.0, 1.4], "waypoints": [[0.0, 1.4]]}], None,
     # member 0 walks on the right of the westward direction: y = 1.4 + 0.375 = 1.775,
     # 0.175 m from the wall's face at 1.95
     "field 'groups.0': member 0 at (10.00, 1.77) is inside wall map.walls.0 (0.18 m"),
    ("in a box", [{"kind": "standing", "center": [6.0, 0.0]}],
     [{"center": [6.9, 0.0], "size": [0.4, 0.4]}],
     "field 'groups.0': member 0 at (6.70, 0.00) is inside box map.boxes.0"),
    ("overlapping", [{"kind": "walking", "start": [10.0, 0.0], "waypoints": [[0.0, 0.0]],
                      "spacing": 0.45}], None,
     "field 'groups.0': members 0 and 1 overlap: centres 0.45 m apart, bodies need >= 0.50 m"),
    ("outside", [{"kind": "standing", "center": [17.0, 0.0]}], None,
     "field 'groups.0': member 0 at (17.70, 0.00) is outside the walls' bounding box"),
    ("walks into a wall", [{"kind": "walking", "start": [10.0, 0.0],
                            "waypoints": [[5.0, 0.0], [5.0, 1.8]]}], None,
     "field 'groups.0': member 0 at"),
    ("unknown kind", [{"kind": "sitting", "center": [6.0, 0.0]}], None,
     "field 'groups.0': Input tag 'sitting' found using 'kind' does not match any of the "
     "expected tags: 'standing', 'walking'"),
    ("unknown key", [{"kind": "walking", "start": [9, 0], "waypoints": [[0, 0]], "spaing": 1}],
     None, "field 'groups.0.spaing': Extra inputs are not permitted; allowed keys: kind, start"),
    ("too many", [{"kind": "standing", "center": [6.0, 0.0], "members": 4}], None,
     "field 'groups.0.members': Input should be less than or equal to 3"),
    ("walks without a duration", [{"kind": "standing", "center": [6.0, 0.0],
                                   "waypoints": [[2.0, 0.0]]}], None,
     "field 'groups.0': Value error, 'waypoints' need a 'duration'"),
]


@pytest.mark.parametrize(("what", "groups", "boxes", "fragment"), BAD_GROUPS,
                         ids=[b[0] for b in BAD_GROUPS])
def test_a_group_that_cannot_stand_there_is_a_one_line_error(tmp_path, what, groups, boxes,
                                                              fragment):
    file = tmp_path / "x.yaml"
    file.write_text(yaml.safe_dump(_corridor(groups, boxes)))
    with pytest.raises(ValueError) as info:
        load_scenario(file)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{file}: "), message
    assert fragment in message, f"{what}: {fragment!r} not in {message!r}"


def test_a_group_that_fits_loads():
    # the same pair as "in a wall", 0.5 m further in: member 0 at y = 1.7, 0.25 m clear of 1.95
    sc = parse_scenario(_corridor([{"kind": "standing", "center": [6.0, 1.0],
                                    "yaw": 1.5707963}]))
    assert sc.groups[0].center == (6.0, 1.0)


def test_wave_is_an_event_action():
    data = _set(_base(), "pedestrians.0.events.0.action", "wave")
    assert parse_scenario(data).pedestrians[0].events[0].action == "wave"


def test_suite_field_and_the_suites():
    assert parse_scenario(_base()).suite == "paper"
    assert parse_scenario(_set(_base(), "suite", _DELETE)).suite == "other"
    with pytest.raises(ValueError, match="field 'suite'"):
        parse_scenario(_set(_base(), "suite", "mine"))
    assert suite_scenarios("paper") == list(PROTOCOL)
    francis = suite_scenarios("francis")
    assert set(FRANCIS_REQUIRED) <= set(francis) and len(francis) >= 14
    assert suite_scenarios("all") == [*PROTOCOL, *francis]
    assert "open_crowd" not in suite_scenarios("all")
    with pytest.raises(ValueError, match="unknown suite 'mine'; allowed are paper, francis, all"):
        suite_scenarios("mine")


def test_every_packaged_scenario_loads_and_the_francis_ones_are_complete():
    for name in scenario_names():
        sc = load_scenario(name)
        assert sc.name == name and sc.expected in EXPECTED_BEHAVIORS
    for name in suite_scenarios("francis"):
        sc = load_scenario(name)
        text = (SCENARIO_DIR / f"{name}.yaml").read_text()
        assert sc.suite == "francis" and sc.title
        assert text.startswith("# ") and "Francis et al. 2023" in text, name
        randomized = (
            any(sc.randomization.pedestrian_start_jitter)
            or any(sc.randomization.robot_start_jitter)
        )
        assert randomized, name
