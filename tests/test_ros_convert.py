"""vlm_social_nav.ros.convert: advice and truth JSON, trajectory markers (real ROS 1 messages).

Sensor, odometry, goal, twist and image conversions are data.messages: tests/test_messages.py.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from ros_messages import Marker, Point, ros1_wire
from vlm_social_nav.ros import convert
from vlm_social_nav.types import (
    Advice,
    Behavior,
    Detection,
    DoorState,
    PersonState,
    SceneDescription,
)


# -- advice, scene, markers --------------------------------------------------------------------
def test_advice_record_from_advice() -> None:
    advice = Advice(
        v_h=0.2, w_h=-0.3, weight=0.8, behavior=Behavior("right", "slow down"),
        answer="Move right with slow down", issued_at=4.0, age=1.5, latency_s=2.5,
    )  # fmt: skip
    record = json.loads(convert.advice_to_json(advice, t=5.5))
    assert record["active"] is True and record["t"] == 5.5
    assert record["behavior"] == "Move right with slow down"
    assert record["answer"] == "Move right with slow down"
    assert (record["age"], record["weight"], record["latency_s"]) == (1.5, 0.8, 2.5)
    assert (record["v_h"], record["w_h"]) == (0.2, -0.3)
    assert json.loads(convert.advice_to_json(None, 1.0)) == {"t": 1.0, "active": False}


def test_scene_and_truth_json_round_trip() -> None:
    scene = SceneDescription(
        people=(PersonState(2.0, 0.5, -1.0, 0.0, 0.25, gesturing=True, person_id=3),),
        doors=(DoorState(4.0, 0.0, 0.9),),
    )
    assert convert.scene_from_json(convert.scene_to_json(scene)) == scene
    detections = [Detection("person", (1.0, 2.0, 30.0, 140.0), 1.0, 3)]
    got_scene, got = convert.truth_from_json(convert.truth_to_json(scene, detections))
    assert got_scene == scene and got == detections
    relayed = convert.RelayedTruth(tuple(got))
    assert relayed.from_projection() == relayed.from_segmentation() == detections
    assert convert.truth_from_json(convert.truth_to_json(None, [])) == (None, [])


def test_plan_marker_lines_show_chosen_and_sampled_candidates() -> None:
    k, t = 120, 8
    traj = np.zeros((k, t, 3))
    traj[:, :, 0] = np.linspace(0, 1, t)
    traj[:, :, 1] = np.arange(k)[:, None] * 0.01
    admissible = np.arange(k) % 2 == 0
    lines = convert.plan_marker_lines(traj, best_index=37, admissible=admissible, max_candidates=10)
    candidates = [m for m in lines if m.ns == "candidates"]
    chosen = [m for m in lines if m.ns == "chosen"]
    assert len(candidates) == 10 and len(chosen) == 1
    np.testing.assert_array_equal(chosen[0].points, traj[37, :, :2])
    for m in candidates:
        want = convert.ADMISSIBLE_RGBA if admissible[m.id] else convert.INADMISSIBLE_RGBA
        assert m.rgba == want
    assert convert.plan_marker_lines(np.zeros((0, 5, 3)), 0) == []
    marker = ros1_wire(convert.fill_marker(Marker(), chosen[0], 2.0, "odom", Point))
    assert marker.type == Marker.LINE_STRIP and len(marker.points) == t
    assert marker.points[3].x == pytest.approx(traj[37, 3, 0])
    assert marker.header.frame_id == "odom"


def test_rollout_marker_lines_draw_the_rows_of_the_rollout_arrays() -> None:
    """The adapter's marker lines from the planner's (K, T) x and y: each line's points are
    the candidate's own samples, (x[i, j], y[i, j]) in order, and they are the lines that
    plan_marker_lines draws from the stacked (K, T, 3) array."""
    k, t = 30, 6
    rng = np.random.default_rng(3)
    x, y = rng.uniform(-2, 2, (k, t)), rng.uniform(-2, 2, (k, t))
    admissible = rng.random(k) < 0.5
    lines = convert.rollout_marker_lines(
        x, y, best_index=4, admissible=admissible, max_candidates=7
    )
    assert [m.ns for m in lines] == ["candidates"] * 7 + ["chosen"]
    for m in lines:
        i = 4 if m.ns == "chosen" else m.id
        assert m.points.shape == (t, 2)
        assert m.points.tolist() == [[x[i, j], y[i, j]] for j in range(t)]
    stacked = convert.plan_marker_lines(
        np.stack([x, y, np.zeros((k, t))], axis=2), 4, admissible, 7
    )
    assert [(m.ns, m.id, m.rgba, m.width) for m in lines] == [
        (m.ns, m.id, m.rgba, m.width) for m in stacked
    ]
    for a, b in zip(lines, stacked, strict=True):
        np.testing.assert_array_equal(a.points, b.points)
    assert convert.rollout_marker_lines(np.zeros((0, 5)), np.zeros((0, 5)), 0) == []
