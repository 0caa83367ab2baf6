"""What the nodes publish beyond sensor messages: advice and ground truth as JSON, markers.

Sensor messages, odometry, goals, twists and images are converted by
`vlm_social_nav.data.messages`, the one conversion the nodes share with the bag reader and the
bag replay. Nothing here imports rospy or rclpy either: markers are filled in place, so each
node constructs its own message classes and this module stays testable without ROS.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from vlm_social_nav.data.messages import fill_stamp
from vlm_social_nav.io import InputError
from vlm_social_nav.types import (
    Advice,
    Detection,
    DoorState,
    PersonState,
    SceneDescription,
)


# -- advice and scene as JSON (std_msgs/String) ------------------------------------------------
def advice_record(advice: Advice | None, t: float) -> dict[str, Any]:
    """The advice topic's JSON object: behaviour, age, weight, latency, preferred action;
    `active` is false when there is no advice (no social cost this tick)."""
    if advice is None:
        return {"t": t, "active": False}
    return {
        "t": t,
        "active": True,
        "behavior": advice.behavior.as_text() if advice.behavior else None,
        "answer": advice.answer,
        "age": advice.age,
        "weight": advice.weight,
        "latency_s": advice.latency_s,
        "v_h": advice.v_h,
        "w_h": advice.w_h,
    }


def advice_to_json(advice: Advice | None, t: float) -> str:
    return json.dumps(advice_record(advice, t), sort_keys=True)


def scene_to_json(scene: SceneDescription) -> str:
    return json.dumps(asdict(scene), sort_keys=True)


def scene_from_json(text: str) -> SceneDescription:
    return _scene_from_dict(json.loads(text))


def _scene_from_dict(data: dict[str, Any]) -> SceneDescription:
    return SceneDescription(
        people=tuple(PersonState(**p) for p in data.get("people", [])),
        doors=tuple(DoorState(**d) for d in data.get("doors", [])),
    )


def truth_to_json(scene: SceneDescription | None, detections: Sequence[Detection]) -> str:
    """Simulator ground truth for the `truth` topic (simulation only): the scene, for the
    `oracle` VLM, and the camera's true detections, for the `ground_truth` detector."""
    return json.dumps(
        {
            "scene": None if scene is None else asdict(scene),
            "detections": [d.to_dict() for d in detections],
        },
        sort_keys=True,
    )


def _no_constant(name: str) -> float:
    raise ValueError(f"{name} is not a finite number")


def truth_from_json(text: str) -> tuple[SceneDescription | None, list[Detection]]:
    """The `truth` topic's JSON (`truth_to_json`); InputError for text that is not that (bad
    JSON, NaN or Infinity, a missing or mistyped field)."""
    try:
        data = json.loads(text, parse_constant=_no_constant)
        scene = None if data.get("scene") is None else _scene_from_dict(data["scene"])
        detections = [Detection.from_dict(d) for d in data.get("detections", [])]
    except (AttributeError, KeyError, TypeError, ValueError, RecursionError) as exc:
        kind = "missing field" if isinstance(exc, KeyError) else type(exc).__name__
        raise InputError(f"truth JSON is not truth_to_json's: {kind}: {exc}") from None
    return scene, detections


@dataclass(frozen=True)
class RelayedTruth:
    """`Observation.truth` built from the truth topic: the `ground_truth` detector's source."""

    detections: tuple[Detection, ...]

    def from_projection(self) -> list[Detection]:
        return list(self.detections)

    def from_segmentation(self) -> list[Detection]:
        return list(self.detections)


# -- trajectory markers ------------------------------------------------------------------------
@dataclass(frozen=True)
class MarkerLine:
    """One trajectory to draw as a visualization_msgs/Marker LINE_STRIP, world frame."""

    ns: str  # "candidates" or "chosen"
    id: int
    points: np.ndarray  # (T, 2) [m]
    rgba: tuple[float, float, float, float]
    width: float  # line width [m]


CHOSEN_RGBA = (0.1, 0.9, 0.1, 1.0)
ADMISSIBLE_RGBA = (0.2, 0.4, 1.0, 0.4)
INADMISSIBLE_RGBA = (1.0, 0.2, 0.2, 0.3)


def plan_marker_lines(
    trajectories: np.ndarray,
    best_index: int,
    admissible: np.ndarray | None = None,
    max_candidates: int = 50,
) -> list[MarkerLine]:
    """The chosen trajectory plus up to `max_candidates` evenly spaced candidates.

    `trajectories` is the planner's (K, T, 3) [x, y, theta] rollout in the world frame.
    """
    traj = np.asarray(trajectories, dtype=float)
    if traj.ndim != 3 or traj.shape[0] == 0:
        return []
    return rollout_marker_lines(traj[..., 0], traj[..., 1], best_index, admissible, max_candidates)


def rollout_marker_lines(
    x: np.ndarray,
    y: np.ndarray,
    best_index: int,
    admissible: np.ndarray | None = None,
    max_candidates: int = 50,
) -> list[MarkerLine]:
    """`plan_marker_lines` from the rollout's (K, T) x and y [m] (`Plan.rollout.x`, `.y`):
    only the lines drawn are gathered, not the whole (K, T, 3) stack."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.ndim != 2 or x.shape[0] == 0:
        return []
    k = x.shape[0]
    ok = np.ones(k, bool) if admissible is None else np.asarray(admissible, bool)
    shown = np.unique(np.linspace(0, k - 1, min(max_candidates, k)).round().astype(int))

    rows = np.append(shown, best_index) if 0 <= best_index < k else shown
    xy = np.empty((len(rows), x.shape[1], 2))  # the drawn rows, one gather
    xy[:, :, 0] = x[rows]
    xy[:, :, 1] = y[rows]
    lines = [
        MarkerLine(
            ns="candidates",
            id=i,
            points=xy[n],
            rgba=ADMISSIBLE_RGBA if good else INADMISSIBLE_RGBA,
            width=0.01,
        )
        for n, (i, good) in enumerate(zip(shown.tolist(), ok[shown].tolist(), strict=True))
        if max_candidates > 0
    ]
    if 0 <= best_index < k:
        lines.append(MarkerLine(ns="chosen", id=0, points=xy[-1], rgba=CHOSEN_RGBA, width=0.04))
    return lines


MARKER_LINE_STRIP = 4  # visualization_msgs/Marker.LINE_STRIP
MARKER_ADD = 0  # visualization_msgs/Marker.ADD
MARKER_DELETEALL = 3  # visualization_msgs/Marker.DELETEALL


def fill_marker(
    msg: Any, line: MarkerLine, t: float, frame_id: str, make_point: Callable[[], Any]
) -> Any:
    """visualization_msgs/Marker <- one trajectory as a LINE_STRIP; `make_point` builds a
    geometry_msgs/Point of the caller's ROS version."""
    fill_stamp(msg.header.stamp, t)
    msg.header.frame_id = frame_id
    msg.ns, msg.id = line.ns, int(line.id)
    msg.type, msg.action = MARKER_LINE_STRIP, MARKER_ADD
    msg.pose.orientation.w = 1.0
    msg.scale.x = float(line.width)
    msg.color.r, msg.color.g, msg.color.b, msg.color.a = (float(c) for c in line.rgba)
    points = []
    for x, y in np.asarray(line.points, dtype=float).tolist():
        p = make_point()
        p.x, p.y, p.z = x, y, 0.0
        points.append(p)
    msg.points = points
    return msg


def fill_delete_all(msg: Any, t: float, frame_id: str) -> Any:
    """visualization_msgs/Marker that clears the previous tick's trajectories."""
    fill_stamp(msg.header.stamp, t)
    msg.header.frame_id = frame_id
    msg.action = MARKER_DELETEALL
    return msg
