"""vlm_social_nav.ros.convert against real ROS 1 (genpy) and ROS 2 (CDR) messages."""

from __future__ import annotations

import json
import math
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ros_messages import (
    Header,
    Image,
    LaserScan,
    Marker,
    Odometry,
    Point,
    PointCloud2,
    PointField,
    Quaternion,
    Twist,
    ros1_wire,
    ros2,
    ros2_wire,
)
from vlm_social_nav.data import clouds
from vlm_social_nav.ros import convert
from vlm_social_nav.types import (
    Advice,
    Behavior,
    Command,
    Detection,
    DoorState,
    PersonState,
    RobotState,
    SceneDescription,
)
from vlm_social_nav.types import LaserScan as Scan

angles = st.floats(-math.pi + 1e-6, math.pi - 1e-6)
times = st.floats(0.0, 2.0e9, allow_nan=False)


def _angle_diff(a: float, b: float) -> float:
    return abs(math.atan2(math.sin(a - b), math.cos(a - b)))


# -- time and angles ---------------------------------------------------------------------------
@given(angles)
def test_yaw_quaternion_round_trip(yaw: float) -> None:
    x, y, z, w = convert.yaw_to_quaternion(yaw)
    assert math.isclose(x * x + y * y + z * z + w * w, 1.0, rel_tol=1e-12)
    q = Quaternion(x=x, y=y, z=z, w=w)
    assert _angle_diff(convert.quaternion_to_yaw(q), yaw) < 1e-9


@given(times)
def test_stamp_round_trip_ros1_and_ros2(t: float) -> None:
    ros1 = convert.fill_stamp(Header().stamp, t)
    ros2_stamp = convert.fill_stamp(ros2("builtin_interfaces/msg/Time"), t)
    assert 0 <= ros1.nsecs < 1_000_000_000 and 0 <= ros2_stamp.nanosec < 1_000_000_000
    for stamp in (ros1, ros2_stamp):
        assert abs(convert.stamp_to_sec(stamp) - t) <= 1e-6 * max(1.0, t * 1e-3)


def test_negative_stamp_is_rejected() -> None:
    with pytest.raises(ValueError, match="stamp"):
        convert.fill_stamp(Header().stamp, -1.0)


# -- scans ---------------------------------------------------------------------------------
@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(0.05, 9.5), min_size=1, max_size=64), st.floats(-3.0, 0.0))
def test_scan_round_trip_over_both_wire_formats(ranges: list[float], angle_min: float) -> None:
    scan = Scan(ranges=np.array(ranges), angle_min=angle_min, angle_increment=0.05, range_max=10.0)
    for msg in (LaserScan(), ros2("sensor_msgs/msg/LaserScan")):
        filled = convert.fill_scan(msg, scan, t=3.5, frame_id="base_link")
        received = ros1_wire(filled) if isinstance(msg, LaserScan) else ros2_wire(filled)
        back = convert.scan_from_msg(received)
        np.testing.assert_allclose(back.ranges, scan.ranges, rtol=1e-6)  # float32 on the wire
        np.testing.assert_allclose(back.points(), scan.points(), atol=1e-5)
        assert received.header.frame_id == "base_link"


def test_scan_invalid_ranges_become_no_return() -> None:
    msg = LaserScan(
        angle_min=0.0, angle_increment=0.1, range_min=0.1, range_max=5.0,
        ranges=[1.0, float("nan"), 0.05, 7.0, float("inf"), 2.0],
    )  # fmt: skip
    scan = convert.scan_from_msg(ros1_wire(msg))
    assert scan.ranges[0] == pytest.approx(1.0) and scan.ranges[5] == pytest.approx(2.0)
    assert np.all(np.isinf(scan.ranges[1:5]))
    assert len(scan.points()) == 2


# -- point clouds ----------------------------------------------------------------------------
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
        [float("nan"), 0.0, 0.5],  # invalid return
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
    hits = scan.points()
    assert len(hits) == 2
    got = sorted(map(tuple, np.round(hits, 1)))
    assert got == [(0.0, 1.0), (2.0, 0.0)]


def test_cloud_without_xyz_is_rejected() -> None:
    msg = _ros1_cloud(CLOUD[:1])
    msg.fields = msg.fields[1:]
    with pytest.raises(ValueError, match="no field"):
        clouds.cloud_points(msg)


# -- odometry, goals, twists -------------------------------------------------------------------
@settings(max_examples=30, deadline=None)
@given(st.floats(-50, 50), st.floats(-50, 50), angles, st.floats(-1, 1), st.floats(-2, 2))
def test_odometry_round_trip(x: float, y: float, theta: float, v: float, w: float) -> None:
    state = RobotState(x=x, y=y, theta=theta, v=v, w=w)
    for msg, wire in ((Odometry(), ros1_wire), (ros2("nav_msgs/msg/Odometry"), ros2_wire)):
        received = wire(convert.fill_odom(msg, state, 1.0, "odom", "base_footprint"))
        back = convert.state_from_odom(received)
        assert (back.x, back.y, back.v, back.w) == pytest.approx((x, y, v, w), abs=1e-9)
        assert _angle_diff(back.theta, theta) < 1e-9
        assert received.child_frame_id == "base_footprint"


def test_goal_from_pose_and_non_finite_goal() -> None:
    msg = ros2("geometry_msgs/msg/PoseStamped")
    received = ros2_wire(convert.fill_pose(msg, (4.0, -1.5), 2.0, "odom"))
    assert convert.goal_from_pose(received) == (4.0, -1.5)
    received.pose.position.x = float("nan")
    with pytest.raises(ValueError, match="finite"):
        convert.goal_from_pose(received)


def test_twist_carries_command_and_zeroes_non_finite() -> None:
    msg = ros1_wire(convert.fill_twist(Twist(), Command(v=0.4, w=-0.3)))
    assert (msg.linear.x, msg.angular.z, msg.linear.y, msg.angular.x) == (0.4, -0.3, 0.0, 0.0)
    msg = convert.fill_twist(Twist(), Command(v=float("nan"), w=0.2))
    assert (msg.linear.x, msg.angular.z) == (0.0, 0.0)


# -- images -------------------------------------------------------------------------------
def test_image_round_trip_rgb8_both_wire_formats() -> None:
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 256, size=(6, 5, 3), dtype=np.uint8)
    for msg, wire in ((Image(), ros1_wire), (ros2("sensor_msgs/msg/Image"), ros2_wire)):
        filled = convert.fill_image(msg, rgb, 1.0, "camera")
        np.testing.assert_array_equal(convert.image_from_msg(wire(filled)), rgb)


@pytest.mark.parametrize("encoding", ["bgr8", "bgra8", "rgba8", "mono8"])
def test_image_decodes_channel_order_and_row_padding(encoding: str) -> None:
    rng = np.random.default_rng(1)
    rgb = rng.integers(0, 256, size=(4, 3, 3), dtype=np.uint8)
    if encoding == "mono8":
        rgb[:] = rgb[:, :, :1]
        pixels = rgb[:, :, :1]
    else:
        pixels = rgb[:, :, ::-1] if encoding.startswith("bgr") else rgb
        if encoding.endswith("a8"):
            pixels = np.concatenate([pixels, np.full((4, 3, 1), 255, np.uint8)], axis=2)
    channels = pixels.shape[2]
    step = 3 * channels + 2  # two padding bytes per row
    rows = np.zeros((4, step), np.uint8)
    rows[:, : 3 * channels] = pixels.reshape(4, -1)
    msg = Image(height=4, width=3, encoding=encoding, step=step, data=rows.tobytes())
    np.testing.assert_array_equal(convert.image_from_msg(ros1_wire(msg)), rgb)


def test_unsupported_image_encoding_names_the_allowed_ones() -> None:
    msg = Image(height=1, width=1, encoding="16UC1", step=2, data=b"\0\0")
    with pytest.raises(ValueError, match=r"16UC1.*bgr8"):
        convert.image_from_msg(msg)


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
