"""The stop gesture from body keypoints: a hand raised above the shoulder, forearm up.

Keypoints follow COCO's 17-point layout, as ultralytics' pose models return them: (x, y) in
image pixels (y grows downwards) plus a visibility confidence. The rule, per arm:

1. shoulder, elbow and wrist are all seen with confidence >= `min_keypoint_conf`;
2. the wrist is above its shoulder by at least `min_wrist_rise` of the person's box height
   (shoulder_y - wrist_y >= min_wrist_rise * box_height);
3. the forearm is raised: the elbow -> wrist vector points up, within `max_forearm_angle_deg`
   of vertical, and is at least `min_forearm_length` of the box height long (so that two
   keypoints on top of each other do not count).

A person makes the stop gesture when one arm passes (or both, with `require_both_arms`).
Measuring against the box height keeps the thresholds independent of distance and resolution.

The gesture's box is the raised forearm(s): elbow to wrist, widened by `box_margin` of the
person's height for the hand and clipped to the person's box, as the simulator's ground truth
boxes the forearm and hand of a gesturing pedestrian.
Pure functions on arrays: no model is needed to test them.
"""

from __future__ import annotations

import numpy as np
from pydantic import ConfigDict, Field

from vlm_social_nav.finite import FiniteModel

# COCO keypoint indices (ultralytics pose models)
NOSE = 0
LEFT_SHOULDER, RIGHT_SHOULDER = 5, 6
LEFT_ELBOW, RIGHT_ELBOW = 7, 8
LEFT_WRIST, RIGHT_WRIST = 9, 10
NUM_KEYPOINTS = 17
ARMS = (  # (shoulder, elbow, wrist) per arm: left, right (the person's own sides)
    (LEFT_SHOULDER, LEFT_ELBOW, LEFT_WRIST),
    (RIGHT_SHOULDER, RIGHT_ELBOW, RIGHT_WRIST),
)


class GestureRuleConfig(FiniteModel):
    """Thresholds of the keypoint stop-gesture rule (module docstring)."""

    model_config = ConfigDict(extra="forbid")

    min_keypoint_conf: float = Field(
        0.5, ge=0.0, le=1.0, description="least keypoint confidence for a joint to count [0-1]"
    )
    min_wrist_rise: float = Field(
        0.05,
        ge=0.0,
        description="how far the wrist must be above its shoulder [fraction of box height]",
    )
    max_forearm_angle_deg: float = Field(
        45.0, gt=0.0, le=90.0, description="largest angle of the forearm from vertical-up [deg]"
    )
    min_forearm_length: float = Field(
        0.04, ge=0.0, description="shortest elbow-wrist distance [fraction of box height]"
    )
    require_both_arms: bool = Field(False, description="both arms raised, not just one")
    box_margin: float = Field(
        0.06, ge=0.0, description="gesture box padding around the forearm [fraction of box height]"
    )


def raised_arms(
    keypoints: np.ndarray, box_heights: np.ndarray, config: GestureRuleConfig | None = None
) -> np.ndarray:
    """Which arms are raised: (N, 2) bool, column 0 the left arm, 1 the right arm.

    `keypoints` is (N, 17, 3) [x px, y px, confidence] or (N, 17, 2) (all seen);
    `box_heights` (N,) the person boxes' heights [px].
    """
    cfg = config or GestureRuleConfig()
    kp = np.asarray(keypoints, dtype=float)
    if kp.ndim != 3 or kp.shape[1] != NUM_KEYPOINTS or kp.shape[2] not in (2, 3):
        raise ValueError(f"keypoints must have shape (N, 17, 2|3), got {kp.shape}")
    if kp.shape[2] == 2:
        kp = np.concatenate([kp, np.ones((*kp.shape[:2], 1))], axis=2)
    h = np.asarray(box_heights, dtype=float).reshape(-1)
    if h.shape[0] != kp.shape[0]:
        raise ValueError(f"box_heights has {h.shape[0]} entries for {kp.shape[0]} people")
    h = np.maximum(h, 1e-6)
    cos_max = np.cos(np.radians(cfg.max_forearm_angle_deg))
    result = np.zeros((kp.shape[0], 2), dtype=bool)
    for side, (s, e, w) in enumerate(ARMS):
        seen = (kp[:, [s, e, w], 2] >= cfg.min_keypoint_conf).all(axis=1)
        wrist_rise = kp[:, s, 1] - kp[:, w, 1]  # > 0: wrist above shoulder (y grows down)
        fx = kp[:, w, 0] - kp[:, e, 0]
        fy = kp[:, e, 1] - kp[:, w, 1]  # > 0: wrist above elbow
        length = np.hypot(fx, fy)
        upright = fy >= cos_max * length  # angle from vertical-up <= max_forearm_angle_deg
        result[:, side] = (
            seen
            & (wrist_rise >= cfg.min_wrist_rise * h)
            & upright
            & (length >= cfg.min_forearm_length * h)
            & (length > 0)
        )
    return result


def stop_gestures(
    keypoints: np.ndarray, boxes: np.ndarray, config: GestureRuleConfig | None = None
) -> np.ndarray:
    """(N,) bool: which people show the stop gesture. `boxes` (N, 4) x1, y1, x2, y2 [px]."""
    cfg = config or GestureRuleConfig()
    b = np.asarray(boxes, dtype=float).reshape(-1, 4)
    arms = raised_arms(keypoints, b[:, 3] - b[:, 1], cfg)
    return arms.all(axis=1) if cfg.require_both_arms else arms.any(axis=1)


def gesture_boxes(
    keypoints: np.ndarray, boxes: np.ndarray, config: GestureRuleConfig | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(which people gesture (N,) bool, their gesture boxes (N, 4) x1, y1, x2, y2 [px]).

    A gesture box spans the elbows and wrists of the raised arms, padded by `box_margin` of
    the person's height, clipped to the person's box; rows of non-gesturing people are NaN.
    """
    cfg = config or GestureRuleConfig()
    b = np.asarray(boxes, dtype=float).reshape(-1, 4)
    kp = np.asarray(keypoints, dtype=float)
    heights = b[:, 3] - b[:, 1]
    arms = raised_arms(kp, heights, cfg)
    gesturing = arms.all(axis=1) if cfg.require_both_arms else arms.any(axis=1)
    out = np.full((len(b), 4), np.nan)
    for i in np.flatnonzero(gesturing):
        joints = [j for side, (_, e, w) in enumerate(ARMS) if arms[i, side] for j in (e, w)]
        xy = kp[i, joints, :2]
        pad = cfg.box_margin * max(heights[i], 0.0)
        x1, y1 = xy.min(axis=0) - pad
        x2, y2 = xy.max(axis=0) + pad
        out[i] = (max(x1, b[i, 0]), max(y1, b[i, 1]), min(x2, b[i, 2]), min(y2, b[i, 3]))
    return gesturing, out
