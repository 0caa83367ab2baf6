"""Ground-truth perception: the same boxes from segmentation and from projection."""

from __future__ import annotations

import numpy as np
import pytest

from vlm_social_nav.perception.base import detector_names, make_detector
from vlm_social_nav.perception.ground_truth import GroundTruthDetector
from vlm_social_nav.sim.scenario import load_scenario, parse_scenario
from vlm_social_nav.sim.world import World
from vlm_social_nav.types import Command, GroundTruthSource, Observation, RobotState


def room(pedestrians=(), walls=(), start=(0.0, 0.0, 0.0)):
    outer = [{"segment": [-5, 3, 9, 3]}, {"segment": [-5, -3, 9, -3]},
             {"segment": [-5, -3, -5, 3]}, {"segment": [9, -3, 9, 3]}]
    return parse_scenario({
        "name": "gt_room", "expected": "none", "timeout": 10.0,
        "map": {"walls": outer + list(walls)},
        "robot": {"start": list(start), "goal": [4.0, 0.0]}, "pedestrians": list(pedestrians),
    })


def by_kind(detections, kind):
    return [d for d in detections if d.kind == kind]


def test_registered_by_name_and_validates_its_options():
    assert "ground_truth" in detector_names()
    detector = make_detector("ground_truth")
    assert isinstance(detector, GroundTruthDetector) and detector.name == "ground_truth"
    with pytest.raises(ValueError, match="source 'lidar' not in"):
        make_detector("ground_truth", source="lidar")
    with pytest.raises(ValueError, match=r"kinds \['cat'\] not in"):
        make_detector("ground_truth", kinds=["cat"])
    # a robot's observation has no ground truth: nothing detected, no error
    assert detector.detect(Observation(t=0.0, state=RobotState(0, 0, 0), goal=(1, 0))) == []


@pytest.mark.parametrize("distance", [2.0, 3.5, 6.0])
def test_segmentation_and_projection_boxes_agree(distance: float):
    ped = {"start": [distance, -0.4], "waypoints": [[-4.0, 0.5]], "speed": 1.0}
    world = World(room([ped]))
    world.reset(0)
    for _ in range(6):  # walking: limbs apart, body turned a little
        obs = world.step(Command(0.0, 0.0))
    projected = make_detector("ground_truth", source="projection").detect(obs)
    segmented = make_detector("ground_truth", source="segmentation").detect(obs)
    (p,) = by_kind(projected, "person")
    (s,) = by_kind(segmented, "person")
    assert p.track_id == s.track_id == 0 and p.score == s.score == 1.0
    np.testing.assert_allclose(p.box, s.box, atol=2.0)


def test_nearer_people_have_taller_boxes():
    heights = []
    for distance in (2.5, 4.0, 6.0, 8.0):
        ped = {"start": [distance, 0.0], "waypoints": [[distance, 2.0]], "start_delay": 50.0}
        obs = World(room([ped])).reset(0)
        (person,) = make_detector("ground_truth").detect(obs)
        heights.append(person.height)
    assert heights == sorted(heights, reverse=True)
    # a 1.76 m person at 4 m, focal 171 px: about 75 px tall
    assert heights[1] == pytest.approx(1.76 * 171.4 / 4.0, rel=0.1)


def test_auto_uses_segmentation_only_when_the_frame_was_rendered(monkeypatch):
    ped = {"start": [3.0, 0.0], "waypoints": [[-4.0, 0.0]], "speed": 1.0}
    world = World(room([ped]))
    obs = world.reset(0)
    calls = []
    truth = obs.truth
    monkeypatch.setattr(truth, "from_segmentation",
                        lambda: calls.append("seg") or [])
    monkeypatch.setattr(truth, "from_projection", lambda: calls.append("proj") or [])
    detector = make_detector("ground_truth")
    detector.detect(obs)
    assert calls == ["proj"] and world.camera.frames_rendered == 0
    obs.image()
    detector.detect(obs)
    assert calls == ["proj", "seg"]


def test_gesture_is_detected_only_while_shown():
    ped = {"start": [3.0, 0.0], "waypoints": [[-4.0, 1.5]], "speed": 1.0,
           "events": [{"action": "gesture", "when": {"at_time": 0.5}, "duration": 3.0}]}
    world = World(room([ped], start=(-1.0, 0.0, 0.0)))
    world.reset(0)
    detector = make_detector("ground_truth")
    obs = world.step(Command(0.0, 0.0))
    assert by_kind(detector.detect(obs), "gesture") == []
    for _ in range(15):
        obs = world.step(Command(0.0, 0.0))
    assert world.pedestrians[0].gesturing
    for source in ("projection", "segmentation"):
        found = make_detector("ground_truth", source=source).detect(obs)
        (person,) = by_kind(found, "person")
        (gesture,) = by_kind(found, "gesture")
        assert gesture.track_id == 0
        # the raised hand is in the upper part of the person's box
        assert gesture.box[1] == pytest.approx(person.box[1], abs=0.25 * person.height)
        assert gesture.box[3] < person.box[1] + 0.5 * person.height
    only_people = make_detector("ground_truth", kinds=["person"]).detect(obs)
    assert [d.kind for d in only_people] == ["person"]
    for _ in range(40):
        obs = world.step(Command(0.0, 0.0))
    assert by_kind(detector.detect(obs), "gesture") == []


def test_a_person_behind_a_wall_is_not_detected():
    ped = {"start": [4.0, 0.0], "waypoints": [[4.0, 2.0]], "start_delay": 50.0}
    screen = [{"segment": [2.0, -1.5, 2.0, 1.5]}]
    obs = World(room([ped], walls=screen)).reset(0)
    for source in ("projection", "segmentation"):
        assert by_kind(make_detector("ground_truth", source=source).detect(obs), "person") == []
    visible = World(room([ped])).reset(0)
    assert by_kind(make_detector("ground_truth").detect(visible), "person")


def test_door_frame_is_detected_in_the_doorway_scenario():
    world = World(load_scenario("narrow_doorway"))
    obs = world.reset(0)
    for source in ("projection", "segmentation"):
        (door,) = by_kind(make_detector("ground_truth", source=source).detect(obs), "door")
        assert door.track_id == 0
        assert door.height > 60 and door.width > 25
    (p,) = by_kind(make_detector("ground_truth", source="projection").detect(obs), "door")
    (s,) = by_kind(make_detector("ground_truth", source="segmentation").detect(obs), "door")
    np.testing.assert_allclose(p.box, s.box, atol=2.0)


def test_both_truth_sources_satisfy_the_protocol():
    from vlm_social_nav.ros.convert import RelayedTruth

    world = World(room([{"start": [3.0, 0.0], "waypoints": [[-4.0, 0.0]], "speed": 1.0}]))
    try:
        obs = world.reset(0)
        assert isinstance(obs.truth, GroundTruthSource)
        relayed = RelayedTruth(detections=())
        assert isinstance(relayed, GroundTruthSource)
        assert relayed.from_projection() == [] and relayed.from_segmentation() == []
    finally:
        world.close()


def test_truth_of_a_past_tick_is_refused():
    world = World(room([{"start": [3.0, 0.0], "waypoints": [[-4.0, 0.0]], "speed": 1.0}]))
    try:
        old = world.reset(0)
        world.step(Command(0.0, 0.0))
        for read in (old.truth.from_projection, old.truth.from_segmentation, old.image):
            with pytest.raises(RuntimeError, match="stale observation: it is from tick 0"):
                read()
    finally:
        world.close()
