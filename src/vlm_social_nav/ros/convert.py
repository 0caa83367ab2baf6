"""Conversions between ROS messages and the package's value types, for ROS 1 and ROS 2 alike.

Nothing here imports rospy or rclpy. Incoming messages are read by attribute (ROS 1 genpy
messages, ROS 2 rclpy messages and `rosbags` dataclasses have the same field names); outgoing
messages are filled in place (`fill_*`), so each node constructs its own message classes and
this module stays testable without ROS.

Frames: odometry and goals are in the world frame (`world_frame`, usually `odom`); scans and
point clouds are in the robot's base frame (x forward, y left), as the planner expects.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from vlm_social_nav.types import (
    Advice,
    Command,
    Detection,
    DoorState,
    LaserScan,
    PersonState,
    RobotState,
    SceneDescription,
)

# sensor_msgs/PointField datatypes -> numpy dtypes (little endian unless is_bigendian).
# sensor_msgs/Image encodings we decode -> (channels, channel order to RGB).
IMAGE_ENCODINGS = {
    "rgb8": (3, [0, 1, 2]),
    "bgr8": (3, [2, 1, 0]),
    "rgba8": (4, [0, 1, 2]),
    "bgra8": (4, [2, 1, 0]),
    "mono8": (1, [0, 0, 0]),
}


# -- time and angles ---------------------------------------------------------------------------
def stamp_to_sec(stamp: Any) -> float:
    """A header stamp in seconds: ROS 1 (`secs`, `nsecs`) or ROS 2 (`sec`, `nanosec`)."""
    if hasattr(stamp, "secs"):
        return float(stamp.secs) + 1e-9 * float(stamp.nsecs)
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def fill_stamp(stamp: Any, t: float) -> Any:
    """Set a ROS 1 or ROS 2 time object to `t` seconds (t >= 0)."""
    if t < 0 or not math.isfinite(t):
        raise ValueError(f"stamp time must be finite and >= 0, got {t!r}")
    sec = math.floor(t)
    nsec = min(round((t - sec) * 1e9), 999_999_999)
    if hasattr(stamp, "secs"):
        stamp.secs, stamp.nsecs = sec, nsec
    else:
        stamp.sec, stamp.nanosec = sec, nsec
    return stamp


def quaternion_to_yaw(q: Any) -> float:
    """Heading [rad] of a geometry_msgs/Quaternion (rotation about z; roll and pitch ignored)."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def yaw_to_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the rotation by `yaw` [rad] about z."""
    return 0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)


# -- incoming messages -------------------------------------------------------------------------
def scan_from_msg(msg: Any) -> LaserScan:
    """sensor_msgs/LaserScan -> LaserScan; NaN and ranges outside [range_min, range_max] -> inf."""
    ranges = np.asarray(msg.ranges, dtype=float).copy()
    bad = ~np.isfinite(ranges) | (ranges < float(msg.range_min)) | (ranges > float(msg.range_max))
    ranges[bad] = np.inf
    return LaserScan(
        ranges=ranges,
        angle_min=float(msg.angle_min),
        angle_increment=float(msg.angle_increment),
        range_max=float(msg.range_max),
    )


def state_from_odom(msg: Any) -> RobotState:
    """nav_msgs/Odometry -> RobotState (pose in the odometry frame, twist in the base frame)."""
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    return RobotState(
        x=float(p.x),
        y=float(p.y),
        theta=quaternion_to_yaw(q),
        v=float(msg.twist.twist.linear.x),
        w=float(msg.twist.twist.angular.z),
    )


def goal_from_pose(msg: Any) -> tuple[float, float]:
    """geometry_msgs/PoseStamped (or Pose, or Point) -> (x, y) [m]."""
    pose = getattr(msg, "pose", msg)
    position = getattr(pose, "position", pose)
    x, y = float(position.x), float(position.y)
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f"goal position must be finite, got ({x}, {y})")
    return x, y


def image_from_msg(msg: Any) -> np.ndarray:
    """sensor_msgs/Image -> HxWx3 uint8 RGB. Encodings: rgb8, bgr8, rgba8, bgra8, mono8."""
    if msg.encoding not in IMAGE_ENCODINGS:
        raise ValueError(
            f"image encoding {msg.encoding!r} not supported; allowed are {sorted(IMAGE_ENCODINGS)}"
        )
    channels, order = IMAGE_ENCODINGS[msg.encoding]
    raw = np.frombuffer(bytes(msg.data), dtype=np.uint8)
    rows = raw.reshape(msg.height, msg.step)[:, : msg.width * channels]
    pixels = rows.reshape(msg.height, msg.width, channels)
    return np.ascontiguousarray(pixels[:, :, order])


# -- outgoing messages (filled in place) -------------------------------------------------------
def fill_twist(msg: Any, command: Command) -> Any:
    """geometry_msgs/Twist <- Command (linear.x, angular.z; all else zero)."""
    v, w = float(command.v), float(command.w)
    if not (math.isfinite(v) and math.isfinite(w)):
        v, w = 0.0, 0.0
    msg.linear.x, msg.linear.y, msg.linear.z = v, 0.0, 0.0
    msg.angular.x, msg.angular.y, msg.angular.z = 0.0, 0.0, w
    return msg


def fill_scan(msg: Any, scan: LaserScan, t: float, frame_id: str) -> Any:
    """sensor_msgs/LaserScan <- LaserScan (inf stays inf: 'no return', as REP 117 allows)."""
    fill_stamp(msg.header.stamp, t)
    msg.header.frame_id = frame_id
    msg.angle_min = float(scan.angle_min)
    msg.angle_increment = float(scan.angle_increment)
    msg.angle_max = float(scan.angle_min + scan.angle_increment * (len(scan.ranges) - 1))
    msg.range_min = 0.0
    msg.range_max = float(scan.range_max)
    msg.ranges = np.asarray(scan.ranges, dtype=float).tolist()
    return msg


def fill_odom(msg: Any, state: RobotState, t: float, frame_id: str, child_frame_id: str) -> Any:
    """nav_msgs/Odometry <- RobotState."""
    fill_stamp(msg.header.stamp, t)
    msg.header.frame_id = frame_id
    msg.child_frame_id = child_frame_id
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    p.x, p.y, p.z = float(state.x), float(state.y), 0.0
    q.x, q.y, q.z, q.w = yaw_to_quaternion(float(state.theta))
    fill_twist(msg.twist.twist, Command(v=state.v, w=state.w))
    return msg


def fill_pose(msg: Any, xy: tuple[float, float], t: float, frame_id: str) -> Any:
    """geometry_msgs/PoseStamped <- a goal position (identity orientation)."""
    fill_stamp(msg.header.stamp, t)
    msg.header.frame_id = frame_id
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = float(xy[0]), float(xy[1]), 0.0
    q = msg.pose.orientation
    q.x, q.y, q.z, q.w = 0.0, 0.0, 0.0, 1.0
    return msg


def fill_image(msg: Any, rgb: np.ndarray, t: float, frame_id: str) -> Any:
    """sensor_msgs/Image <- HxWx3 uint8 RGB (encoding rgb8)."""
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f"image must be HxWx3 uint8, got shape {rgb.shape} dtype {rgb.dtype}")
    fill_stamp(msg.header.stamp, t)
    msg.header.frame_id = frame_id
    msg.height, msg.width = int(rgb.shape[0]), int(rgb.shape[1])
    msg.encoding = "rgb8"
    msg.is_bigendian = 0
    msg.step = 3 * msg.width
    msg.data = np.ascontiguousarray(rgb).tobytes()
    return msg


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


def truth_from_json(text: str) -> tuple[SceneDescription | None, list[Detection]]:
    data = json.loads(text)
    scene = None if data.get("scene") is None else _scene_from_dict(data["scene"])
    detections = [Detection.from_dict(d) for d in data.get("detections", [])]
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
    k = traj.shape[0]
    ok = np.ones(k, bool) if admissible is None else np.asarray(admissible, bool)
    shown = np.unique(np.linspace(0, k - 1, min(max_candidates, k)).round().astype(int))
    lines = [
        MarkerLine(
            ns="candidates",
            id=int(i),
            points=traj[i, :, :2],
            rgba=ADMISSIBLE_RGBA if ok[i] else INADMISSIBLE_RGBA,
            width=0.01,
        )
        for i in shown
        if max_candidates > 0
    ]
    if 0 <= best_index < k:
        lines.append(
            MarkerLine(
                ns="chosen", id=0, points=traj[best_index, :, :2], rgba=CHOSEN_RGBA, width=0.04
            )
        )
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
