"""ROS message contents <-> the package's value types: the one conversion, for every path.

The live nodes (ROS 1 genpy and ROS 2 rclpy messages), the bag reader and the bag replay
(`rosbags` dataclasses) all convert here, so a replayed bag and the robot see the same
obstacles, pose and camera frame from the same message. Nothing here imports a ROS library:
messages are read by attribute (the three kinds have the same field names) and outgoing ones
are filled in place (`fill_*`), so each caller builds its own message classes.

Incoming, and what each conversion decides:

    sensor_msgs/LaserScan      scan_from_msg       a range is a hit when finite, > 0 and within
                                                   [range_min, range_max]; any other -> inf
    sensor_msgs/PointCloud2    data.clouds.cloud_msg_to_scan (flattened to a planar scan)
    nav_msgs/Odometry          state_from_odom     pose (odometry frame), yaw from the quaternion,
                                                   twist (base frame: linear.x, angular.z)
    geometry_msgs/Twist        command_from_twist  linear.x, angular.z
    geometry_msgs/PoseStamped  goal_from_pose      (x, y) [m]; also Pose or Point
    sensor_msgs/Image          image_from_msg      HxWx3 uint8 RGB from IMAGE_ENCODINGS
    sensor_msgs/CompressedImage image_from_compressed  JPEG or PNG -> HxWx3 uint8 RGB
    std_msgs/String            text_from_string

Scan ranges follow REP 117: below `range_min` or above `range_max` is not a measurement,
-inf ("too close to measure"), +inf ("nothing in range") and NaN ("invalid") neither, and a
range of 0 is what many drivers write for "no return". All of these become inf, the package's
"nothing hit", so they place no obstacle; -inf is dropped too because no position can be
given to it.

Every number a conversion reads must be finite (scan ranges excepted, see above), a scan must
have ranges and a raw image's data must be `height * step` bytes: otherwise an InputError
names the message field; the bag reader adds the bag, topic and message index, the live nodes
drop the message with a throttled warning naming the topic.

Frames: odometry and goals are in the world frame (usually `odom`); scans and clouds are in
the robot's base frame (x forward, y left), as the planner expects.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from vlm_social_nav.io import InputError
from vlm_social_nav.types import Command, LaserScan, RobotState

# sensor_msgs/Image encodings decoded -> (bytes per pixel, channel indices giving R, G, B).
IMAGE_ENCODINGS: dict[str, tuple[int, tuple[int, int, int]]] = {
    "rgb8": (3, (0, 1, 2)),
    "bgr8": (3, (2, 1, 0)),
    "rgba8": (4, (0, 1, 2)),
    "bgra8": (4, (2, 1, 0)),
    "mono8": (1, (0, 0, 0)),
}
COMPRESSED_FORMATS = ("jpeg", "png")  # what image_from_compressed decodes (by content)
NSEC_PER_SEC = 1_000_000_000


# -- time and angles ---------------------------------------------------------------------------
def stamp_parts(t: float) -> tuple[int, int]:
    """`t` [s] as the (sec, nanosec) of a ROS time, to the nearest nanosecond (t >= 0)."""
    if t < 0 or not math.isfinite(t):
        raise ValueError(f"stamp time must be finite and >= 0, got {t!r}")
    sec = math.floor(t)
    nsec = round((t - sec) * 1e9)  # from the fraction: t * 1e9 would lose nanoseconds
    if nsec == NSEC_PER_SEC:  # 1.9999999999 s is 2 s 0 ns, not 1 s 1000000000 ns
        return int(sec) + 1, 0
    return int(sec), nsec


def stamp_to_sec(stamp: Any) -> float:
    """A header stamp in seconds: ROS 1 (`secs`, `nsecs`) or ROS 2 (`sec`, `nanosec`)."""
    if hasattr(stamp, "secs"):
        return float(stamp.secs) + 1e-9 * float(stamp.nsecs)
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def quaternion_to_yaw(q: Any) -> float:
    """Heading [rad] of a geometry_msgs/Quaternion (rotation about z; roll and pitch ignored)."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def yaw_to_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the rotation by `yaw` [rad] about z."""
    return 0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)


# -- incoming messages -------------------------------------------------------------------------
def _finite(value: Any, field: str) -> float:
    """`value` as a float; InputError naming the message field when it is not finite."""
    number = float(value)
    if not math.isfinite(number):
        raise InputError(f"field '{field}': expected a finite number, got {number}")
    return number


def scan_from_msg(msg: Any) -> LaserScan:
    """sensor_msgs/LaserScan -> LaserScan; ranges that are not a measurement -> inf (see above).

    InputError naming the field for a scan without ranges or with a non-finite angle_min,
    angle_increment or range_max (NaN and inf ranges are legal, REP 117)."""
    angle_min = _finite(msg.angle_min, "angle_min")
    angle_increment = _finite(msg.angle_increment, "angle_increment")
    range_max = _finite(msg.range_max, "range_max")
    ranges = np.asarray(msg.ranges, dtype=float).copy()
    if ranges.size == 0:
        raise InputError("field 'ranges': the scan has no ranges")
    with np.errstate(invalid="ignore"):  # NaN compares False: it is caught by isfinite
        hit = (
            np.isfinite(ranges)
            & (ranges > 0.0)
            & (ranges >= float(msg.range_min))
            & (ranges <= float(msg.range_max))
        )
    ranges[~hit] = np.inf
    return LaserScan(
        ranges=ranges,
        angle_min=angle_min,
        angle_increment=angle_increment,
        range_max=range_max,
    )


def state_from_odom(msg: Any) -> RobotState:
    """nav_msgs/Odometry -> RobotState (pose in the odometry frame, twist in the base frame);
    InputError naming the field when a value it reads is not finite."""
    p, q, twist = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist
    for name in ("x", "y", "z", "w"):
        _finite(getattr(q, name), f"pose.pose.orientation.{name}")
    return RobotState(
        x=_finite(p.x, "pose.pose.position.x"),
        y=_finite(p.y, "pose.pose.position.y"),
        theta=quaternion_to_yaw(q),
        v=_finite(twist.linear.x, "twist.twist.linear.x"),
        w=_finite(twist.angular.z, "twist.twist.angular.z"),
    )


def command_from_twist(msg: Any) -> Command:
    """geometry_msgs/Twist -> Command (a differential drive uses linear.x and angular.z);
    InputError naming the field when one is not finite."""
    return Command(v=_finite(msg.linear.x, "linear.x"), w=_finite(msg.angular.z, "angular.z"))


def goal_from_pose(msg: Any) -> tuple[float, float]:
    """geometry_msgs/PoseStamped (or Pose, or Point) -> (x, y) [m]; InputError naming the
    field when one is not finite."""
    pose = getattr(msg, "pose", msg)
    position = getattr(pose, "position", pose)
    prefix = ("pose." if pose is not msg else "") + ("position." if position is not pose else "")
    return _finite(position.x, f"{prefix}x"), _finite(position.y, f"{prefix}y")


def text_from_string(msg: Any) -> str:
    """std_msgs/String -> str."""
    return str(msg.data)


def check_image_encoding(encoding: str) -> None:
    """ValueError naming `encoding` and the allowed ones, unless image_from_msg decodes it."""
    if encoding not in IMAGE_ENCODINGS:
        raise ValueError(
            f"image encoding {encoding!r} not supported; allowed are {sorted(IMAGE_ENCODINGS)}"
        )


def check_image_size(msg: Any) -> None:
    """InputError naming the fields unless a raw image's `data` holds `height` rows of `step`
    bytes (sensor_msgs/Image: size is step * rows) and a row holds `width` pixels."""
    check_image_encoding(msg.encoding)
    channels = IMAGE_ENCODINGS[msg.encoding][0]
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    size = len(msg.data)
    if height <= 0 or width <= 0 or step < width * channels or size != height * step:
        raise InputError(
            f"fields 'height', 'width', 'step', 'data': a {msg.encoding} image {width}x{height} "
            f"with step {step} needs step >= {width * channels} and height * step = "
            f"{height * step} data bytes, "
            f"got {size}"
        )


def image_from_msg(msg: Any) -> np.ndarray:
    """sensor_msgs/Image (8-bit, rows padded to `step`) -> HxWx3 uint8 RGB."""
    check_image_size(msg)
    channels, order = IMAGE_ENCODINGS[msg.encoding]
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    raw = np.frombuffer(bytes(msg.data), dtype=np.uint8)
    rows = raw[: height * step].reshape(height, step)[:, : width * channels]
    pixels = rows.reshape(height, width, channels)
    if order == (0, 1, 2) and channels == 3:  # rgb8: the bytes are the frame, one copy
        return pixels.copy()
    # One channel at a time into a C-ordered frame: indexing with `order` gives a strided
    # array whose copy to C order costs ten times as much (ms per VGA frame).
    rgb = np.empty((height, width, 3), dtype=np.uint8)
    for out_channel, in_channel in enumerate(order):
        rgb[:, :, out_channel] = pixels[:, :, in_channel]
    return rgb


def decode_compressed(data: bytes | np.ndarray, image_format: str = "") -> np.ndarray:
    """A sensor_msgs/CompressedImage payload (JPEG, PNG; recognised by content) -> HxWx3 RGB.

    Grey and RGBA images become RGB (grey repeated, alpha dropped), as Pillow converts them.
    """
    import imageio.v3 as iio

    payload = bytes(data)  # bytes, a numpy uint8 array (rosbags), array.array (rclpy)
    try:
        rgb = iio.imread(payload, plugin="pillow", mode="RGB")
    except Exception as exc:  # Pillow and imageio raise several kinds for undecodable data
        raise ValueError(
            f"compressed image (format {image_format!r}) cannot be decoded: supported are "
            f"{', '.join(COMPRESSED_FORMATS)} ({exc})"
        ) from exc
    return np.ascontiguousarray(rgb, dtype=np.uint8)


def image_from_compressed(msg: Any) -> np.ndarray:
    """sensor_msgs/CompressedImage -> HxWx3 uint8 RGB."""
    return decode_compressed(msg.data, str(msg.format))


def is_compressed_image(msg: Any) -> bool:
    """True for a sensor_msgs/CompressedImage (a `format` and no `encoding` field)."""
    return hasattr(msg, "format") and not hasattr(msg, "encoding")


def image_decoder(msg: Any) -> Callable[[], np.ndarray]:
    """A function decoding `msg` (Image or CompressedImage) to HxWx3 RGB when it is called.

    Decoding costs milliseconds and most ticks never look at the camera, so frames are stored
    undecoded (`Observation.render`). A raw image's encoding and size are checked now: a bad
    one raises ValueError here, not later inside a control tick.
    """
    if is_compressed_image(msg):
        payload, image_format = bytes(msg.data), str(msg.format)
        return lambda: decode_compressed(payload, image_format)
    check_image_size(msg)
    return lambda: image_from_msg(msg)


# -- outgoing messages: shared layout, filled in place -----------------------------------------
def scan_angle_max(scan: LaserScan) -> float:
    """The angle [rad] of a scan's last beam (sensor_msgs/LaserScan.angle_max)."""
    return float(scan.angle_min + scan.angle_increment * max(len(scan.ranges) - 1, 0))


def rgb8_pixels(image: np.ndarray) -> np.ndarray:
    """An HxWx3 uint8 RGB frame as the C-contiguous array an rgb8 Image's data is made from."""
    rgb = np.asarray(image)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f"image must be HxWx3 uint8 RGB, got shape {rgb.shape} dtype {rgb.dtype}")
    return np.ascontiguousarray(rgb)


def fill_stamp(stamp: Any, t: float) -> Any:
    """Set a ROS 1 or ROS 2 time object to `t` seconds (t >= 0)."""
    sec, nsec = stamp_parts(t)
    if hasattr(stamp, "secs"):
        stamp.secs, stamp.nsecs = sec, nsec
    else:
        stamp.sec, stamp.nanosec = sec, nsec
    return stamp


def fill_twist(msg: Any, command: Command) -> Any:
    """geometry_msgs/Twist <- Command (linear.x, angular.z; all else zero; non-finite -> stop)."""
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
    msg.angle_max = scan_angle_max(scan)
    msg.range_min = 0.0
    msg.range_max = float(scan.range_max)
    msg.ranges = np.asarray(scan.ranges, dtype=float).tolist()  # rclpy takes lists, not arrays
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
    q.x, q.y, q.z, q.w = yaw_to_quaternion(0.0)
    return msg


def fill_image(msg: Any, image: np.ndarray, t: float, frame_id: str) -> Any:
    """sensor_msgs/Image <- HxWx3 uint8 RGB (encoding rgb8)."""
    rgb = rgb8_pixels(image)
    fill_stamp(msg.header.stamp, t)
    msg.header.frame_id = frame_id
    msg.height, msg.width = int(rgb.shape[0]), int(rgb.shape[1])
    msg.encoding = "rgb8"
    msg.is_bigendian = 0
    msg.step = 3 * msg.width
    msg.data = rgb.tobytes()
    return msg
