"""sim.random_scenes: generated scenes are valid, reproducible and what their situations say."""

from __future__ import annotations

import math
from collections import Counter

import pytest

from vlm_social_nav.sim import random_scenes
from vlm_social_nav.sim.random_scenes import SITUATIONS, RandomScenesConfig, random_scenario
from vlm_social_nav.sim.scenario import StandingGroupSpec, WalkingGroupSpec, parse_scenario

N = 160  # scenes checked (about 0.2 s to generate)


@pytest.fixture(scope="module")
def scenes() -> list:
    return [random_scenario(i) for i in range(N)]


def kinds_of(scene) -> list[str]:
    return scene.title.split("(", 1)[1].rstrip(")").split(", ")


def corridor(scene) -> tuple[float, float]:
    """(half width, far end x) of the scene's corridor: its first wall starts at (-3, half)
    and its end wall is the one at the largest x."""
    half = scene.map.walls[0].segment[1]
    return half, max(w.segment[0] for w in scene.map.walls)


def test_the_same_index_gives_the_same_scene_and_others_differ(scenes):
    again = random_scenario(7)
    assert again == scenes[7]
    assert random_scenario(7, RandomScenesConfig(seed=1)) != scenes[7]
    assert len({s.model_dump_json() for s in scenes}) == N
    assert [s.name for s in scenes[:2]] == ["random_0_0", "random_0_1"]


def test_every_scene_validates_again_and_every_situation_occurs(scenes):
    counts = Counter(kind for s in scenes for kind in kinds_of(s))
    assert set(counts) == set(SITUATIONS)
    # layout_share 0.35 of 160 scenes, 4 layouts: 14 each expected; the rest spread over 9
    for layout in random_scenes.LAYOUTS:
        assert 5 <= counts[layout] <= 30
    for scene in scenes:
        assert parse_scenario(scene.model_dump(), scene.name) == scene


def test_robot_people_and_goal_lie_inside_the_corridor(scenes):
    for scene in scenes:
        half, end = corridor(scene)
        crowd = kinds_of(scene) == ["crowd"]
        assert (3.0 <= half <= 5.0) if crowd else (1.3 <= half <= 3.0)  # widths 6-10, 2.6-6 m
        x, y, theta = scene.robot.start
        assert x == 0 and abs(y) <= half - 0.45 and abs(theta) <= 0.15
        gx, gy = scene.robot.goal
        if kinds_of(scene) == ["side_door"]:  # the goal is in the room beyond the side wall
            (door,) = scene.map.doors
            assert abs(gy) > half and gy * door.center[1] > 0
        else:
            assert 9.0 <= gx <= 14.0 and end == pytest.approx(gx + 2.5)
            assert abs(gy) <= half - 0.45
        for person in scene.pedestrians:
            px, py = person.start
            assert -3.0 < px < end
            if not set(kinds_of(scene)) & {"side_door", "side_corridor"}:
                assert abs(py) < half  # the others start in the room or the side corridor


def test_each_situation_is_what_its_name_says(scenes):
    """A sample of scenes with one situation: who walks where, at what speed."""
    seen = Counter()
    for scene in scenes:
        kinds = kinds_of(scene)
        if len(kinds) != 1:
            continue
        kind, half = kinds[0], corridor(scene)[0]
        people, groups = scene.pedestrians, scene.groups
        seen[kind] += 1
        if kind in ("oncoming", "gesture", "wave"):
            (p,) = people
            assert p.waypoints[-1][0] < 0 < p.start[0]  # walks toward the robot's start
            actions = [e.action for e in p.events]
            assert actions == ({"oncoming": [], "gesture": ["gesture"], "wave": ["wave"]}[kind])
        elif kind == "crossing":
            assert 1 <= len(people) <= 3
            for p in people:
                assert p.start[1] * p.waypoints[0][1] < 0  # from one wall to the other
                assert abs(p.start[1]) == pytest.approx(half - 0.35)
        elif kind == "slow_ahead":
            (p,) = people
            assert p.start[0] > 0 and p.waypoints[0][0] > p.start[0]
            assert p.speed[1] <= 0.5
        elif kind == "from_behind":
            (p,) = people
            assert p.start[0] < 0 and p.waypoints[0][0] > 0 and p.speed[0] >= 1.1
        elif kind == "standing":
            (p,) = people
            assert math.dist(p.start, p.waypoints[0]) < 0.4  # inside the waypoint tolerance
        elif kind == "standing_group":
            assert not people and isinstance(groups[0], StandingGroupSpec)
        elif kind == "walking_group":
            assert not people and isinstance(groups[0], WalkingGroupSpec)
            assert groups[0].waypoints[0][0] < 0 < groups[0].start[0]
        elif kind == "door":
            (door,) = scene.map.doors
            above, below = scene.map.walls[4].segment, scene.map.walls[5].segment
            # the wall across the corridor leaves exactly the door's gap
            assert above[0] == above[2] == below[0] == below[2] == door.center[0]
            assert above[3] - below[1] == pytest.approx(door.width)
            assert above[3] + below[1] == pytest.approx(2 * door.center[1])
            assert 0 < door.center[0] < scene.robot.goal[0]
            for p in people:  # the door's person comes through the gap toward the robot
                assert p.start[0] > door.center[0] > p.waypoints[-1][0]
        elif kind == "side_door":
            (door,) = scene.map.doors
            x, wall = door.center
            assert abs(wall) == pytest.approx(half) and door.yaw == 0
            pieces = [w.segment for w in scene.map.walls if w.segment[1] == w.segment[3] == wall]
            ends = sorted(v for seg in pieces for v in (seg[0], seg[2]))
            # the side wall is broken exactly at the door: [-3, x - w/2] and [x + w/2, end]
            assert ends[1] == pytest.approx(x - door.width / 2)
            assert ends[2] == pytest.approx(x + door.width / 2)
            for p in people:  # out of the room (beyond the wall), through the door
                assert abs(p.start[1]) > half and p.waypoints[0][0] == x
        elif kind == "side_corridor":
            assert not scene.map.doors and 1 <= len(people) <= 2
            for p in people:  # from one side corridor, across, into the other
                assert abs(p.start[1]) > half and p.start[1] * p.waypoints[0][1] < 0
        elif kind == "crowd":
            assert scene.crowd is not None and scene.crowd.count == (4, 8)
            assert not people and not groups and len(scene.map.boxes) <= 2
    assert set(seen) == set(SITUATIONS)


def test_bad_index_or_ranges(monkeypatch):
    with pytest.raises(ValueError, match="index must be >= 0"):
        random_scenario(-1)
    bad = (("width", (5.0, 3.0)), ("width", (1.5, 3.0)), ("crowd_width", (1.0, 8.0)),
           ("length", (5.0, 9.0)))  # fmt: skip
    for field, value in bad:
        with pytest.raises(ValueError, match=f"{field}: expected .* <= low <= high"):
            RandomScenesConfig(**{field: value})
    monkeypatch.setattr(random_scenes, "_starts_apart", lambda data: False)
    with pytest.raises(ValueError, match="random_0_0: no valid scene in 100 draws"):
        random_scenario(0)


def test_a_draw_that_does_not_validate_is_drawn_again(monkeypatch):
    """The first attempt's people are put on each other: the scene is the second attempt's."""
    calls = []
    real = random_scenes._starts_apart

    def first_fails(data):
        calls.append(data)
        return len(calls) > 1 and real(data)

    monkeypatch.setattr(random_scenes, "_starts_apart", first_fails)
    scene = random_scenario(3)
    assert len(calls) >= 2 and scene.robot.start[1] == calls[-1]["robot"]["start"][1]
    assert calls[0]["robot"]["start"][1] != calls[-1]["robot"]["start"][1]


def test_starts_apart_by_hand():
    """Starts need 0.6 m each plus a group's extent (a standing group's radius, half a walking
    group's spacing per member) between them."""

    def data(people=(), groups=()):
        return {"robot": {"start": [0.0, 0.0, 0.0]}, "pedestrians": list(people),
                "groups": list(groups)}  # fmt: skip

    apart = random_scenes._starts_apart
    assert not apart(data([{"start": [1.19, 0.0]}]))
    assert apart(data([{"start": [1.21, 0.0]}]))
    standing = {"kind": "standing", "center": [0.0, 1.89], "radius": 0.7}
    assert not apart(data(groups=[standing]))  # needs 0.6 + 0.6 + 0.7 = 1.9
    assert apart(data(groups=[{**standing, "center": [0.0, 1.91]}]))
    walking = {"kind": "walking", "start": [1.94, 0.0], "spacing": 0.75, "members": 2}
    assert not apart(data(groups=[walking]))  # needs 0.6 + 0.6 + 0.5 * 0.75 * 2 = 1.95
    assert apart(data(groups=[{**walking, "start": [1.96, 0.0]}]))
    two = [{"start": [5.0, 0.0]}, {"start": [5.0, 1.1]}]  # each far from the robot
    assert not apart(data(two))
