"""The keypoint stop-gesture rule on synthetic COCO keypoints."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vlm_social_nav.perception.gestures import (
    LEFT_ELBOW,
    LEFT_SHOULDER,
    LEFT_WRIST,
    RIGHT_ELBOW,
    RIGHT_SHOULDER,
    RIGHT_WRIST,
    GestureRuleConfig,
    gesture_boxes,
    raised_arms,
    stop_gestures,
)

BOX = np.array([[100.0, 100.0, 200.0, 400.0]])  # a 300 px tall person
HEIGHT = 300.0


def standing_person(conf: float = 0.9) -> np.ndarray:
    """(1, 17, 3) keypoints of a person facing the camera with both arms hanging down."""
    kp = np.zeros((1, 17, 3))
    kp[0, :, 2] = conf
    kp[0, :, 0] = 150.0
    kp[0, :, 1] = 130.0  # head keypoints
    kp[0, LEFT_SHOULDER, :2] = (175.0, 170.0)  # the person's left is the image's right
    kp[0, RIGHT_SHOULDER, :2] = (125.0, 170.0)
    kp[0, LEFT_ELBOW, :2] = (180.0, 230.0)
    kp[0, RIGHT_ELBOW, :2] = (120.0, 230.0)
    kp[0, LEFT_WRIST, :2] = (182.0, 285.0)
    kp[0, RIGHT_WRIST, :2] = (118.0, 285.0)
    kp[0, 11:, 1] = 300.0  # hips and legs
    return kp


def raise_forearm(kp: np.ndarray, side: str, angle_deg: float, length: float = 60.0) -> None:
    """Put the elbow beside the shoulder and the wrist `angle_deg` from vertical-up above it."""
    s, e, w = (
        (LEFT_SHOULDER, LEFT_ELBOW, LEFT_WRIST)
        if side == "left"
        else (RIGHT_SHOULDER, RIGHT_ELBOW, RIGHT_WRIST)
    )
    outward = 1.0 if side == "left" else -1.0
    sx, sy = kp[0, s, :2]
    ex, ey = sx + outward * 40.0, sy + 5.0
    kp[0, e, :2] = (ex, ey)
    a = math.radians(angle_deg)
    kp[0, w, :2] = (ex + outward * length * math.sin(a), ey - length * math.cos(a))


def test_arms_down_is_no_gesture():
    assert not stop_gestures(standing_person(), BOX).any()
    assert not raised_arms(standing_person(), [HEIGHT]).any()


@pytest.mark.parametrize("side, column", [("left", 0), ("right", 1)])
def test_one_raised_forearm_is_a_stop_gesture(side, column):
    kp = standing_person()
    raise_forearm(kp, side, angle_deg=10.0)
    arms = raised_arms(kp, [HEIGHT])
    assert arms[0, column] and not arms[0, 1 - column]
    assert stop_gestures(kp, BOX).tolist() == [True]


def test_forearm_angle_threshold():
    cfg = GestureRuleConfig(max_forearm_angle_deg=45.0)
    for angle, expected in ((40.0, True), (50.0, False), (90.0, False)):
        kp = standing_person()
        raise_forearm(kp, "right", angle_deg=angle)
        assert stop_gestures(kp, BOX, cfg).tolist() == [expected], angle


def test_wrist_must_be_above_its_shoulder():
    kp = standing_person()
    raise_forearm(kp, "right", angle_deg=0.0, length=20.0)  # wrist 15 px above the shoulder
    assert stop_gestures(kp, BOX, GestureRuleConfig(min_wrist_rise=0.04)).tolist() == [True]
    assert stop_gestures(kp, BOX, GestureRuleConfig(min_wrist_rise=0.06)).tolist() == [False]


def test_unseen_joints_do_not_count():
    kp = standing_person()
    raise_forearm(kp, "left", angle_deg=0.0)
    kp[0, LEFT_WRIST, 2] = 0.3
    assert stop_gestures(kp, BOX, GestureRuleConfig(min_keypoint_conf=0.5)).tolist() == [False]
    assert stop_gestures(kp, BOX, GestureRuleConfig(min_keypoint_conf=0.2)).tolist() == [True]


def test_collapsed_forearm_does_not_count():
    kp = standing_person()
    kp[0, RIGHT_ELBOW, :2] = kp[0, RIGHT_WRIST, :2] = (125.0, 100.0)  # both above the shoulder
    assert stop_gestures(kp, BOX).tolist() == [False]


def test_require_both_arms():
    kp = standing_person()
    raise_forearm(kp, "left", angle_deg=0.0)
    both = GestureRuleConfig(require_both_arms=True)
    assert stop_gestures(kp, BOX, both).tolist() == [False]
    raise_forearm(kp, "right", angle_deg=0.0)
    assert stop_gestures(kp, BOX, both).tolist() == [True]


def test_two_dimensional_keypoints_and_several_people():
    down, up = standing_person(), standing_person()
    raise_forearm(up, "right", angle_deg=5.0)
    kp = np.concatenate([down, up, down])[:, :, :2]  # no confidences: all seen
    boxes = np.repeat(BOX, 3, axis=0)
    assert stop_gestures(kp, boxes).tolist() == [False, True, False]
    assert stop_gestures(np.zeros((0, 17, 3)), np.zeros((0, 4))).shape == (0,)


def test_bad_shapes_raise():
    with pytest.raises(ValueError, match="17"):
        stop_gestures(np.zeros((1, 5, 3)), BOX)
    with pytest.raises(ValueError, match="box_heights"):
        raised_arms(standing_person(), [1.0, 2.0])


@settings(max_examples=60, deadline=None)
@given(
    angle=st.floats(0.0, 180.0),
    side=st.sampled_from(["left", "right"]),
    scale=st.floats(0.1, 10.0),
    dx=st.floats(-500.0, 500.0),
    dy=st.floats(-500.0, 500.0),
)
def test_rule_ignores_scale_translation_and_mirroring(angle, side, scale, dx, dy):
    kp = standing_person()
    raise_forearm(kp, side, angle_deg=angle)
    expected = stop_gestures(kp, BOX)[0]
    moved = kp.copy()
    moved[0, :, :2] = moved[0, :, :2] * scale + (dx, dy)
    box = BOX * scale + (dx, dy, dx, dy)
    assert stop_gestures(moved, box)[0] == expected
    mirrored = kp.copy()
    mirrored[0, :, 0] = -mirrored[0, :, 0]
    mirror_box = np.array([[-BOX[0, 2], BOX[0, 1], -BOX[0, 0], BOX[0, 3]]])
    assert stop_gestures(mirrored, mirror_box)[0] == expected
    # far from the threshold the verdict is what the geometry says
    if angle < 40.0:
        assert expected
    if angle > 50.0:
        assert not expected


def test_gesture_box_spans_the_raised_forearm():
    kp = standing_person()
    raise_forearm(kp, "right", angle_deg=0.0, length=60.0)
    down = standing_person()
    both = np.concatenate([kp, down])
    boxes = np.repeat([[60.0, 100.0, 240.0, 400.0]], 2, axis=0)  # wide enough for the arm
    gesturing, out = gesture_boxes(both, boxes, GestureRuleConfig(box_margin=0.0))
    assert gesturing.tolist() == [True, False]
    ex, ey = kp[0, RIGHT_ELBOW, :2]
    wx, wy = kp[0, RIGHT_WRIST, :2]
    np.testing.assert_allclose(out[0], [min(ex, wx), min(ey, wy), max(ex, wx), max(ey, wy)])
    assert np.isnan(out[1]).all()
    _, padded = gesture_boxes(both, boxes, GestureRuleConfig(box_margin=0.1))  # 30 px, clipped
    np.testing.assert_allclose(padded[0], [max(ex - 30, 60), max(wy - 30, 100), ex + 30, ey + 30])
    assert padded[0][3] - padded[0][1] < HEIGHT  # a forearm, not the whole person
