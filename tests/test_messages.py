"""vlm_social_nav.data.messages: hand-computed conversions, real ROS 1 (genpy) and ROS 2 (CDR)
messages, and the cross-path check: a bag replay and the live node see the same observation."""

from __future__ import annotations

import math
import struct
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ros_messages import (
    Header,
    Image,
    LaserScan,
    Odometry,
    Point,
    PointCloud2,
    PointField,
    PoseStamped,
    Quaternion,
    Twist,
    ros1_wire,
    ros2,
    ros2_wire,
)
from vlm_social_nav.data import clouds, messages
from vlm_social_nav.data.bags import BagWriter
from vlm_social_nav.replay.bag import BagReplayConfig, replay_bag
from vlm_social_nav.ros.adapter import PolicyAdapter
from vlm_social_nav.ros.callbacks import SensorCallbacks
from vlm_social_nav.ros.params import RosNodeConfig
from vlm_social_nav.types import Command, Observation, RobotState, StepInfo
from vlm_social_nav.types import LaserScan as Scan

INF, NAN = float("inf"), float("nan")
SQRT_HALF = math.sqrt(0.5)  # sin(pi/4) = cos(pi/4)
angles = st.floats(-math.pi + 1e-6, math.pi - 1e-6)
times = st.floats(0.0, 2.0e9, allow_nan=False)


def _angle_diff(a: float, b: float) -> float:
    return abs(math.atan2(math.sin(a - b), math.cos(a - b)))


def _wire(msg: Any) -> Any:
    """What a subscriber of the message's ROS version receives."""
    return ros1_wire(msg) if hasattr(msg, "serialize") else ros2_wire(msg)


# -- scans: hand-computed ------------------------------------------------------------------
# Eight beams 45 degrees apart from angle 0; the sensor measures 0.1 m to 5 m.
SCAN_RANGES = [0.05, 1.0, 6.0, INF, NAN, 2.0, 0.0, 4.0]
# below range_min, hit, above range_max, nothing, invalid, hit, a driver's "no return", hit
SCAN_EXPECTED = [INF, 1.0, INF, INF, INF, 2.0, INF, 4.0]
# the hits in the robot frame: r (cos a, sin a) at a = pi/4, 5 pi/4, 7 pi/4
SCAN_POINTS = [
    (SQRT_HALF, SQRT_HALF),
    (-2 * SQRT_HALF, -2 * SQRT_HALF),
    (4 * SQRT_HALF, -4 * SQRT_HALF),
]


def _scan_msg(version: str) -> Any:
    msg = LaserScan() if version == "ros1" else ros2("sensor_msgs/msg/LaserScan")
    msg.angle_min, msg.angle_increment, msg.angle_max = 0.0, math.pi / 4, 7 * math.pi / 4
    msg.range_min, msg.range_max = 0.1, 5.0
    msg.ranges = SCAN_RANGES
    msg.header.frame_id = "base_footprint"
    return msg


@pytest.mark.parametrize("version", ["ros1", "ros2"])
def test_scan_drops_ranges_outside_the_sensor_limits(version: str) -> None:
    scan = messages.scan_from_msg(_wire(_scan_msg(version)))
    np.testing.assert_allclose(scan.ranges, SCAN_EXPECTED)
    np.testing.assert_allclose(scan.points(), SCAN_POINTS, atol=1e-6)
    assert (scan.angle_min, scan.range_max) == (0.0, 5.0)
    assert scan.angle_increment == pytest.approx(math.pi / 4)


def test_scan_limits_themselves_are_measurements() -> None:
    msg = LaserScan(angle_min=0.0, angle_increment=0.5, range_min=0.1, range_max=5.0,
                    ranges=[0.1, 5.0, -INF])  # fmt: skip
    scan = messages.scan_from_msg(ros1_wire(msg))  # float32 on the wire, limits too: equal
    np.testing.assert_allclose(scan.ranges, [0.1, 5.0, INF], rtol=1e-6)
    assert len(scan.points()) == 1  # a range at range_max is kept, but is no obstacle point


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(0.05, 9.5), min_size=1, max_size=64), st.floats(-3.0, 0.0))
def test_scan_round_trip_over_both_wire_formats(ranges: list[float], angle_min: float) -> None:
    scan = Scan(ranges=np.array(ranges), angle_min=angle_min, angle_increment=0.05, range_max=10.0)
    for msg in (LaserScan(), ros2("sensor_msgs/msg/LaserScan")):
        received = _wire(messages.fill_scan(msg, scan, t=3.5, frame_id="base_link"))
        back = messages.scan_from_msg(received)
        np.testing.assert_allclose(back.ranges, scan.ranges, rtol=1e-6)  # float32 on the wire
        np.testing.assert_allclose(back.points(), scan.points(), atol=1e-5)
        assert received.header.frame_id == "base_link"
        assert received.angle_max == pytest.approx(angle_min + 0.05 * (len(ranges) - 1))


# -- time and angles -----------------------------------------------------------------------
def test_quaternion_of_a_known_yaw() -> None:
    assert messages.yaw_to_quaternion(math.pi / 2) == pytest.approx((0, 0, SQRT_HALF, SQRT_HALF))
    assert messages.yaw_to_quaternion(math.pi) == pytest.approx((0, 0, 1, 0), abs=1e-15)
    q = Quaternion(x=0.0, y=0.0, z=-SQRT_HALF, w=SQRT_HALF)  # -90 degrees about z
    assert messages.quaternion_to_yaw(q) == pytest.approx(-math.pi / 2)
    # a half turn about the axis (1, 1, 0) / sqrt(2) also points the robot's x axis along +y:
    # yaw 90 degrees (upside down; roll and pitch are ignored)
    assert messages.quaternion_to_yaw(Quaternion(x=SQRT_HALF, y=SQRT_HALF, z=0.0, w=0.0)) == (
        pytest.approx(math.pi / 2)
    )


@given(angles)
def test_yaw_quaternion_round_trip(yaw: float) -> None:
    x, y, z, w = messages.yaw_to_quaternion(yaw)
    assert math.isclose(x * x + y * y + z * z + w * w, 1.0, rel_tol=1e-12)
    assert _angle_diff(messages.quaternion_to_yaw(Quaternion(x=x, y=y, z=z, w=w)), yaw) < 1e-9


def test_stamp_parts_by_hand() -> None:
    assert messages.stamp_parts(2.3) == (2, 300_000_000)  # int() would give 299999999
    assert messages.stamp_parts(1.9999999999) == (2, 0)  # rounds up into the next second
    assert messages.stamp_parts(0.0) == (0, 0)
    for bad in (-1.0, INF, NAN):
        with pytest.raises(ValueError, match="stamp"):
            messages.stamp_parts(bad)


@given(times)
def test_stamp_round_trip_ros1_and_ros2(t: float) -> None:
    ros1 = messages.fill_stamp(Header().stamp, t)
    ros2_stamp = messages.fill_stamp(ros2("builtin_interfaces/msg/Time"), t)
    assert 0 <= ros1.nsecs < 1_000_000_000 and 0 <= ros2_stamp.nanosec < 1_000_000_000
    for stamp in (ros1, ros2_stamp):
        assert abs(messages.stamp_to_sec(stamp) - t) <= 1e-6 * max(1.0, t * 1e-3)


# -- odometry, goals, twists -------------------------------------------------------------------
@pytest.mark.parametrize("version", ["ros1", "ros2"])
def test_odometry_to_state_by_hand(version: str) -> None:
    msg = Odometry() if version == "ros1" else ros2("nav_msgs/msg/Odometry")
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    p.x, p.y = 1.5, -2.0
    q.x, q.y, q.z, q.w = 0.0, 0.0, SQRT_HALF, SQRT_HALF  # facing +y
    msg.twist.twist.linear.x, msg.twist.twist.angular.z = 0.4, -0.2
    msg.twist.twist.linear.y = 9.0  # a differential drive has none: ignored
    state = messages.state_from_odom(_wire(msg))
    assert (state.x, state.y, state.v, state.w) == (1.5, -2.0, 0.4, -0.2)
    assert state.theta == pytest.approx(math.pi / 2)


@settings(max_examples=30, deadline=None)
@given(st.floats(-50, 50), st.floats(-50, 50), angles, st.floats(-1, 1), st.floats(-2, 2))
def test_odometry_round_trip(x: float, y: float, theta: float, v: float, w: float) -> None:
    state = RobotState(x=x, y=y, theta=theta, v=v, w=w)
    for msg in (Odometry(), ros2("nav_msgs/msg/Odometry")):
        received = _wire(messages.fill_odom(msg, state, 1.0, "odom", "base_footprint"))
        back = messages.state_from_odom(received)
        assert (back.x, back.y, back.v, back.w) == pytest.approx((x, y, v, w), abs=1e-9)
        assert _angle_diff(back.theta, theta) < 1e-9
        assert received.child_frame_id == "base_footprint"


def test_goal_from_pose_stamped_pose_or_point_and_non_finite_goal() -> None:
    msg = ros2("geometry_msgs/msg/PoseStamped")
    received = ros2_wire(messages.fill_pose(msg, (4.0, -1.5), 2.0, "odom"))
    assert messages.goal_from_pose(received) == (4.0, -1.5)
    assert messages.goal_from_pose(received.pose) == (4.0, -1.5)
    assert messages.goal_from_pose(Point(x=1.0, y=2.0, z=3.0)) == (1.0, 2.0)
    received.pose.position.x = NAN
    with pytest.raises(ValueError, match="finite"):
        messages.goal_from_pose(received)


def test_twist_both_ways() -> None:
    msg = ros1_wire(messages.fill_twist(Twist(), Command(v=0.4, w=-0.3)))
    assert (msg.linear.x, msg.angular.z, msg.linear.y, msg.angular.x) == (0.4, -0.3, 0.0, 0.0)
    assert messages.command_from_twist(msg) == Command(0.4, -0.3)
    msg = messages.fill_twist(Twist(), Command(v=NAN, w=0.2))  # never publish a NaN command
    assert (msg.linear.x, msg.angular.z) == (0.0, 0.0)


# -- images: a 2x2 frame with known pixels -----------------------------------------------------
RGB = np.array([[[10, 20, 30], [40, 50, 60]], [[70, 80, 90], [100, 110, 120]]], np.uint8)
GREY = [[5, 200], [0, 255]]
# each encoding's bytes, row by row, written out by hand (one padding byte, 0, ends each row)
IMAGE_ROWS = {
    "rgb8": [[10, 20, 30, 40, 50, 60, 0], [70, 80, 90, 100, 110, 120, 0]],
    "bgr8": [[30, 20, 10, 60, 50, 40, 0], [90, 80, 70, 120, 110, 100, 0]],
    "rgba8": [[10, 20, 30, 255, 40, 50, 60, 255, 0], [70, 80, 90, 255, 100, 110, 120, 255, 0]],
    "bgra8": [[30, 20, 10, 255, 60, 50, 40, 255, 0], [90, 80, 70, 255, 120, 110, 100, 255, 0]],
    "mono8": [[5, 200, 0], [0, 255, 0]],
}


@pytest.mark.parametrize("encoding", sorted(IMAGE_ROWS))
@pytest.mark.parametrize("version", ["ros1", "ros2"])
def test_each_image_encoding_on_a_2x2_frame(encoding: str, version: str) -> None:
    rows = IMAGE_ROWS[encoding]
    msg = Image() if version == "ros1" else ros2("sensor_msgs/msg/Image")
    msg.height, msg.width, msg.encoding, msg.step = 2, 2, encoding, len(rows[0])
    msg.data = bytes(b for row in rows for b in row)
    grey_as_rgb = np.repeat(np.array(GREY, np.uint8)[:, :, None], 3, axis=2)
    want = grey_as_rgb if encoding == "mono8" else RGB
    got = messages.image_from_msg(_wire(msg))
    assert got.dtype == np.uint8 and got.shape == (2, 2, 3)
    np.testing.assert_array_equal(got, want)
    # a frame of its own, C-ordered and writable, whatever the message's buffer was
    assert got.flags.c_contiguous and got.flags.writeable and got.flags.owndata


def test_image_round_trip_rgb8_both_wire_formats() -> None:
    for msg in (Image(), ros2("sensor_msgs/msg/Image")):
        filled = messages.fill_image(msg, RGB, 1.0, "camera")
        assert (filled.encoding, filled.step) == ("rgb8", 6)
        np.testing.assert_array_equal(messages.image_from_msg(_wire(filled)), RGB)
    with pytest.raises(ValueError, match="uint8"):
        messages.fill_image(Image(), RGB.astype(float), 1.0, "camera")


def test_unsupported_image_encoding_is_one_line_naming_the_allowed_ones() -> None:
    msg = Image(height=1, width=1, encoding="16UC1", step=2, data=b"\0\0")
    with pytest.raises(ValueError) as error:
        messages.image_from_msg(msg)
    text = str(error.value)
    assert "\n" not in text
    assert text == (
        "image encoding '16UC1' not supported; "
        "allowed are ['bgr8', 'bgra8', 'mono8', 'rgb8', 'rgba8']"
    )
    with pytest.raises(ValueError, match="16UC1"):  # the lazy decoder refuses it at once
        messages.image_decoder(msg)


def test_short_image_data_is_a_clear_error() -> None:
    msg = Image(height=2, width=2, encoding="rgb8", step=6, data=bytes(7))
    with pytest.raises(ValueError, match=r"rgb8 image 2x2 with step 6 .* = 12 data bytes, got 7"):
        messages.image_from_msg(msg)


def _png(pixels: np.ndarray) -> bytes:
    import imageio.v3 as iio

    return iio.imwrite("<bytes>", pixels, extension=".png")


def test_compressed_images_decode_to_rgb() -> None:
    msg = ros2("sensor_msgs/msg/CompressedImage")
    msg.format, msg.data = "png", np.frombuffer(_png(RGB), np.uint8)
    np.testing.assert_array_equal(messages.image_from_compressed(ros2_wire(msg)), RGB)
    grey = messages.decode_compressed(_png(np.array(GREY, np.uint8)), "png")
    np.testing.assert_array_equal(grey[:, :, 2], GREY)
    np.testing.assert_array_equal(grey[:, :, 0], grey[:, :, 1])
    decode = messages.image_decoder(msg)  # a CompressedImage has `format`, no `encoding`
    np.testing.assert_array_equal(decode(), RGB)
    with pytest.raises(ValueError, match=r"format 'jpeg'\) cannot be decoded: supported are"):
        messages.decode_compressed(b"not an image", "jpeg")


def test_image_decoder_decodes_only_when_called() -> None:
    data = bytes(b for row in IMAGE_ROWS["bgr8"] for b in row)
    msg = Image(height=2, width=2, encoding="bgr8", step=7, data=data)
    decode = messages.image_decoder(msg)
    msg.encoding = "rgb8"  # the decoder reads the message when called, not before
    np.testing.assert_array_equal(decode()[0, 0], [30, 20, 10])


# -- point clouds (data.clouds) --------------------------------------------------------------
def _cloud_bytes(points: np.ndarray, point_step: int, big_endian: bool) -> bytes:
    fmt = (">" if big_endian else "<") + "ffff"
    pad = b"\0" * (point_step - 16)
    return b"".join(struct.pack(fmt, x, y, z, 7.0) + pad for x, y, z in points)


def _ros1_cloud(points: np.ndarray, big_endian: bool = False) -> PointCloud2:
    step = 20  # x, y, z, intensity + 4 padding bytes, as drivers often do
    fields = [
        PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1)
        for i, n in enumerate(["x", "y", "z", "intensity"])
    ]
    return PointCloud2(
        height=1, width=len(points), fields=fields, is_bigendian=big_endian, point_step=step,
        row_step=step * len(points), data=_cloud_bytes(points, step, big_endian), is_dense=False,
    )  # fmt: skip


def _ros2_cloud(points: np.ndarray) -> object:
    msg = ros2("sensor_msgs/msg/PointCloud2")
    step = 20
    msg.fields = []
    for i, n in enumerate(["x", "y", "z", "intensity"]):
        field = ros2("sensor_msgs/msg/PointField")
        field.name, field.offset, field.datatype, field.count = n, 4 * i, 7, 1
        msg.fields.append(field)
    msg.height, msg.width, msg.point_step, msg.row_step = 1, len(points), step, step * len(points)
    msg.data = np.frombuffer(_cloud_bytes(points, step, False), dtype=np.uint8)
    return msg


CLOUD = np.array(
    [
        [2.0, 0.0, 0.5],  # ahead, kept
        [3.0, 0.0, 0.5],  # behind the first in the same beam: hidden
        [0.0, 1.0, 0.2],  # left, kept
        [-1.5, 0.0, 0.02],  # below z_min: the floor
        [0.0, -2.0, 2.5],  # above z_max: the ceiling
        [NAN, 0.0, 0.5],  # invalid return
    ]
)


@pytest.mark.parametrize("make", ["ros1", "ros1_big_endian", "ros2"])
def test_cloud_flattens_to_nearest_point_per_beam(make: str) -> None:
    if make == "ros2":
        msg = ros2_wire(_ros2_cloud(CLOUD))
    else:
        msg = ros1_wire(_ros1_cloud(CLOUD, big_endian=make.endswith("endian")))
    points = clouds.cloud_points(msg)
    assert points.shape == (5, 3)
    scan = clouds.cloud_to_scan(points, z_min=0.05, z_max=1.5, beams=360, range_max=10.0)
    got = sorted(map(tuple, np.round(scan.points(), 1)))
    assert got == [(0.0, 1.0), (2.0, 0.0)]


def test_cloud_without_xyz_is_rejected() -> None:
    msg = _ros1_cloud(CLOUD[:1])
    msg.fields = msg.fields[1:]
    with pytest.raises(ValueError, match="no field"):
        clouds.cloud_points(msg)


# -- the cross-path check: bag replay and live node, one observation ---------------------------
# The robot at (1, 2) facing +y (yaw 90 degrees), driving 0.4 m/s, turning -0.2 rad/s; the
# goal at (4, 6). A hit at robot-frame (px, py) is at world (1 - py, 2 + px).
STATE = RobotState(x=1.0, y=2.0, theta=math.pi / 2, v=0.4, w=-0.2)
GOAL = (4.0, 6.0)
WORLD_OBSTACLES = [(1.0 - py, 2.0 + px) for px, py in SCAN_POINTS]
# = (0.2929, 2.7071), (2.4142, 0.5858), (3.8284, 4.8284)


class Recorder:
    """A policy that stops and keeps the observations it was given."""

    name = "recorder"
    planner_config = None

    def __init__(self) -> None:
        self.seen: list[Observation] = []

    def reset(self, seed: int | None = None) -> None:
        pass

    def act(self, obs: Observation) -> Command:
        self.seen.append(obs)
        return Command(0.0, 0.0)

    def step_info(self) -> StepInfo:
        return StepInfo()

    def stats(self) -> dict[str, Any]:
        return {}

    def close(self) -> None:
        pass


class LiveNode(SensorCallbacks):
    """The nodes' subscriber callbacks and control tick, without ROS (a hand-driven clock)."""

    def __init__(self, policy: Recorder) -> None:
        self.config = RosNodeConfig()
        self.adapter = PolicyAdapter(policy, self.config)
        self.warnings: list[str] = []

    def _now(self) -> float:
        return 0.0

    def _warn(self, text: str, throttle_s: float | None = None) -> None:
        self.warnings.append(text)


def _bag_observation(tmp_path: Any, version: str) -> Observation:
    """The tick-0 observation of a bag replay: scan, odometry, frame and command at t = 0,
    the robot's pose at the goal 2 s later (the replay's goal is where the robot went)."""
    path = tmp_path / ("live.bag" if version == "ros1" else "live")
    scan = Scan(ranges=np.array(SCAN_RANGES), angle_min=0.0, angle_increment=math.pi / 4,
                range_max=5.0)  # fmt: skip
    with BagWriter(path, version=version) as bag:
        bag.write_odom(0.0, STATE)
        bag.write_scan(0.0, scan, range_min=0.1)
        bag.write_image(0.0, RGB)
        bag.write_cmd(0.0, Command(0.4, -0.2))
        bag.write_odom(2.0, RobotState(x=GOAL[0], y=GOAL[1], theta=0.0))
    policy = Recorder()
    replay_bag(path, policy, config=BagReplayConfig(goal_lookahead_s=3.0), max_ticks=1)
    (obs,) = policy.seen
    return obs


def _live_observation(version: str) -> Observation:
    """The same content as messages of a live ROS 1 or ROS 2 robot, through the callbacks."""
    ros1 = version == "ros1"
    odom = messages.fill_odom(Odometry() if ros1 else ros2("nav_msgs/msg/Odometry"), STATE, 0.0,
                              "odom", "base_footprint")  # fmt: skip
    image = Image() if ros1 else ros2("sensor_msgs/msg/Image")
    image.height, image.width, image.encoding, image.step = 2, 2, "rgb8", 6
    image.data = RGB.tobytes()
    goal = messages.fill_pose(PoseStamped() if ros1 else ros2("geometry_msgs/msg/PoseStamped"),
                              GOAL, 0.0, "odom")  # fmt: skip
    policy = Recorder()
    node = LiveNode(policy)
    node._on_odom(_wire(odom))
    node._on_scan(_wire(_scan_msg(version)))
    node._on_image(_wire(image))
    node._on_goal(_wire(goal))
    assert node.adapter.tick(0.0).reason == "policy" and not node.warnings
    (obs,) = policy.seen
    return obs


@pytest.mark.parametrize("live_version", ["ros1", "ros2"])
@pytest.mark.parametrize("bag_version", ["ros2", "ros1"])
def test_a_bag_and_the_live_node_see_the_same_observation(tmp_path, bag_version, live_version):
    bag = _bag_observation(tmp_path, bag_version)
    live = _live_observation(live_version)
    for obs in (bag, live):
        assert (obs.state.x, obs.state.y, obs.state.v, obs.state.w) == (1.0, 2.0, 0.4, -0.2)
        assert obs.state.theta == pytest.approx(math.pi / 2)
        assert obs.goal == GOAL
        np.testing.assert_allclose(obs.scan.ranges, SCAN_EXPECTED)
        np.testing.assert_allclose(obs.obstacles, WORLD_OBSTACLES, atol=1e-6)
        np.testing.assert_array_equal(obs.image(), RGB)
    # not only close to the hand values: the same numbers from both paths
    assert bag.state == live.state
    np.testing.assert_array_equal(bag.scan.ranges, live.scan.ranges)
    np.testing.assert_array_equal(bag.obstacles, live.obstacles)
