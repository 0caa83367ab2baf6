"""Write small bags (rosbag2 and ROS 1) and read them back through AnyReader."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vlm_social_nav.data.bags import (
    COMPRESSED_IMAGE_MSGTYPE,
    BagWriter,
    TopicMap,
    list_topics,
    read_bag,
    read_streams,
)
from vlm_social_nav.data.clouds import CloudConfig
from vlm_social_nav.types import Command, LaserScan, RobotState


def _scan(k: int) -> LaserScan:
    ranges = np.full(36, np.inf)
    ranges[k % 36] = 1.5 + 0.1 * k
    return LaserScan(
        ranges=ranges, angle_min=-math.pi, angle_increment=2 * math.pi / 36, range_max=10.0
    )


def _write_episode(writer: BagWriter, n: int = 5) -> None:
    writer.write_goal(0.0, (4.0, -2.0))
    for k in range(n):
        t = 0.1 * k
        writer.write_scan(t, _scan(k))
        writer.write_odom(t, RobotState(0.1 * k, 0.0, 0.3 * k - 0.5, v=0.2 * k, w=-0.1))
        writer.write_cmd(t, Command(0.25 * k, 0.05 * k))


@pytest.mark.parametrize(
    ("version", "storage", "name"),
    [
        ("ros2", "sqlite3", "ep_sqlite"),
        ("ros2", "mcap", "ep_mcap"),
        ("ros1", "sqlite3", "ep.bag"),
    ],
)
def test_round_trip(tmp_path, version, storage, name):
    path = tmp_path / name
    with BagWriter(path, version=version, storage=storage) as w:
        _write_episode(w)
        w.write_image(0.05, np.arange(4 * 5 * 3, dtype=np.uint8).reshape(4, 5, 3))
        w.write_string(0.07, "Move right with slow down")
    assert path.exists()
    assert not list(tmp_path.glob(".*partial*"))  # io.partial_path: .NAME.partial[.SUFFIX]
    if version == "ros2":  # files named like `ros2 bag record` names them, none hidden
        assert not list(path.glob(".*"))
        assert {f.name for f in path.iterdir()} >= {"metadata.yaml"}
        assert any(f.name.startswith(name) for f in path.iterdir())
    s = read_streams(path)
    t_scan, scans = s.get("scan")
    assert np.allclose(t_scan, [0.0, 0.1, 0.2, 0.3, 0.4])
    assert scans[3].ranges[3] == pytest.approx(1.8)
    assert np.isinf(scans[3].ranges[0])
    assert scans[3].angle_increment == pytest.approx(2 * math.pi / 36)
    _, odoms = s.get("odom")
    assert odoms[4].theta == pytest.approx(0.7)
    assert odoms[4].v == pytest.approx(0.8) and odoms[4].w == pytest.approx(-0.1)
    _, cmds = s.get("cmd_vel")
    assert cmds[2] == Command(0.5, pytest.approx(0.1))
    assert s.get("goal")[1] == [(4.0, -2.0)]
    img = s.get("image")[1][0]
    assert img.shape == (4, 5, 3) and img[1, 2, 1] == 1 * 15 + 2 * 3 + 1
    assert s.get("text")[1] == ["Move right with slow down"]
    topics = list_topics(path)
    assert topics["/scan"] == ("sensor_msgs/msg/LaserScan", 5)


@pytest.mark.parametrize("version", ["ros2", "ros1"])
def test_scan_ranges_outside_the_sensor_limits_are_no_return(tmp_path, version):
    # as the live node reads them (data.messages): below range_min, above range_max, NaN, 0
    path = tmp_path / ("limits.bag" if version == "ros1" else "limits")
    raw = np.array([0.05, 1.0, 6.0, np.nan, 0.0, 5.0])
    with BagWriter(path, version=version) as w:
        w.write_scan(0.0, LaserScan(raw, angle_min=0.0, angle_increment=0.1, range_max=5.0),
                     range_min=0.1)  # fmt: skip
    (scan,) = read_streams(path).get("scan")[1]
    np.testing.assert_allclose(scan.ranges, [np.inf, 1.0, np.inf, np.inf, np.inf, 5.0])


@pytest.mark.parametrize("lazy", [False, True])
def test_compressed_image_topic_is_decoded(tmp_path, lazy):
    import imageio.v3 as iio

    rgb = np.array([[[10, 20, 30], [40, 50, 60]], [[70, 80, 90], [100, 110, 120]]], np.uint8)
    path = tmp_path / "compressed"
    png = np.frombuffer(iio.imwrite("<bytes>", rgb, extension=".png"), np.uint8)
    with BagWriter(path) as w:  # CompressedImage is read, not written: built from the store
        header = w._build.header(0.5, "camera")
        msg = w._build.T[COMPRESSED_IMAGE_MSGTYPE](header=header, format="png", data=png)
        w._write(w.topics.image, COMPRESSED_IMAGE_MSGTYPE, 0.5, msg)
    (m,) = read_bag(path, kinds=["image"], lazy_images=lazy)
    assert m.t == 0.5
    np.testing.assert_array_equal(m.data() if lazy else m.data, rgb)


def test_messages_come_in_time_order(tmp_path):
    path = tmp_path / "bag"
    with BagWriter(path) as w:
        w.write_cmd(0.2, Command(2, 0))
        w.write_cmd(0.1, Command(1, 0))
        w.write_scan(0.15, _scan(0))
    kinds = [(m.kind, m.t) for m in read_bag(path)]
    assert [t for _, t in kinds] == sorted(t for _, t in kinds)
    assert [m.kind for m in read_bag(path, kinds=["cmd_vel"])] == ["cmd_vel", "cmd_vel"]


def test_topic_map_reads_other_names(tmp_path):
    scand = TopicMap.parse("odom=/jackal_velocity_controller/odom,cmd_vel=/nav/cmd_vel")
    path = tmp_path / "scand_like.bag"
    with BagWriter(path, topics=scand, version="ros1") as w:
        _write_episode(w, n=3)
    assert "/jackal_velocity_controller/odom" in list_topics(path)
    assert len(read_streams(path, scand).get("odom")[1]) == 3
    assert read_streams(path).get("odom")[1] == []  # default names do not match


def test_errors_are_clear(tmp_path):
    with pytest.raises(ValueError, match="KIND=/topic"):
        TopicMap.parse("odometry=/odom")
    with pytest.raises(ValueError, match="does not exist"):
        list(read_bag(tmp_path / "missing"))
    with pytest.raises(ValueError, match="bag version"):
        BagWriter(tmp_path / "x", version="ros3")
    (tmp_path / "junk.bag").write_text("not a bag")
    with pytest.raises(ValueError, match="cannot read"):
        list(read_bag(tmp_path / "junk.bag"))
    path = tmp_path / "done"
    with BagWriter(path) as w:
        w.write_cmd(0.0, Command(0, 0))
    with pytest.raises(ValueError, match="already exists"):
        BagWriter(path)


def test_interrupted_recording_leaves_nothing(tmp_path):
    path = tmp_path / "aborted"
    with pytest.raises(RuntimeError), BagWriter(path) as w:
        w.write_cmd(0.0, Command(0, 0))
        raise RuntimeError("robot unplugged")
    assert not path.exists()
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("version", ["ros1", "ros2"])
def test_point_cloud_scan_topic_is_flattened(tmp_path, version):
    # SCAND-style: a 3D lidar on its own topic, read as the planar scan
    topics = TopicMap(scan="/velodyne_points")
    path = tmp_path / ("cloud.bag" if version == "ros1" else "cloud")
    wall = [[2.0, y, z] for y in (-0.5, 0.0, 0.5) for z in (0.0, 0.3, 2.5)]
    ceiling_only = [[0.0, 1.0, 2.5]]  # above z_max: not an obstacle
    with BagWriter(path, topics=topics, version=version) as w:
        w.write_cloud(0.0, np.array(wall + ceiling_only))
        w.write_cmd(0.0, Command(0.1, 0.0))
    cloud = CloudConfig(z_min=0.05, z_max=1.5, beams=360, range_max=10.0)
    (t,), (scan,) = read_streams(path, topics, kinds=["scan"], cloud=cloud).get("scan")
    assert t == 0.0 and len(scan.ranges) == 360
    hits = scan.points()
    assert len(hits) == 3  # the three wall columns at z = 0.3; z = 0 and 2.5 dropped
    # each beam is its 1-degree bin: lateral positions within one bin width (0.036 m at 2 m)
    assert np.allclose(sorted(hits[:, 1]), [-0.5, 0.0, 0.5], atol=0.04)
    assert np.allclose(np.hypot(*hits.T), np.hypot(2.0, [0.5, 0.0, 0.5]), atol=1e-3)


# -- the CLI on each bag format, and on bad bags -----------------------------------------------
def _write_demo(path, version: str, storage: str) -> None:
    """40 ticks of a robot driving straight towards (4, 0) at 0.25 m/s (10 Hz)."""
    with BagWriter(path, version=version, storage=storage) as w:
        w.write_goal(0.0, (4.0, 0.0))
        for k in range(40):
            t = 0.1 * k
            w.write_scan(t, _scan(k))
            w.write_odom(t, RobotState(0.025 * k, 0.0, 0.0, v=0.25))
            w.write_cmd(t, Command(0.25, 0.0))


@pytest.mark.parametrize(
    ("version", "storage", "name"),
    [("ros2", "mcap", "demo_mcap"), ("ros2", "sqlite3", "demo_db3"), ("ros1", "", "demo.bag")],
)
def test_bc_train_and_topics_read_each_bag_format(tmp_path, version, storage, name):
    import json

    from typer.testing import CliRunner

    from vlm_social_nav.cli import app

    _write_demo(tmp_path / name, version, storage or "sqlite3")
    runner = CliRunner()
    listing = runner.invoke(app, ["bc", "topics", str(tmp_path / name)])
    assert listing.exit_code == 0, listing.output
    assert "/cmd_vel" in listing.output and "40" in listing.output
    out = tmp_path / "bc.npz"
    trained = runner.invoke(
        app, ["bc", "train", str(tmp_path), "--out", str(out), "--epochs", "1"]
    )  # fmt: skip  (a directory of one bag)
    assert trained.exit_code == 0, trained.output
    summary = json.loads(trained.output.strip().splitlines()[-1])
    assert summary["bags"] == 1 and summary["samples"] > 0 and out.exists()


def _cut_short_mcap(folder):
    """An MCAP rosbag2 whose .mcap file lost its second half (a recorder killed mid-write)."""
    _write_demo(folder / "cut", "ros2", "mcap")
    (mcap,) = (folder / "cut").glob("*.mcap")
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    return folder / "cut"


def _other_distribution_bag(folder):
    """An MCAP rosbag2 whose geometry_msgs/msg/Twist is not ROS 2's (flat linear_x, angular_z)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.EMPTY)
    twist = "geometry_msgs/msg/Twist"
    store.register(get_types_from_msg("float64 linear_x\nfloat64 angular_z", twist))
    path = folder / "other"
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/cmd_vel", twist, typestore=store)
        for k in range(3):
            msg = store.types[twist](linear_x=0.1, angular_z=0.2)
            w.write(conn, k * 100_000_000, store.serialize_cdr(msg, twist))
    return path


@pytest.mark.parametrize("make_bag", [_cut_short_mcap, _other_distribution_bag],
                         ids=["mcap_cut_short", "other_distribution"])  # fmt: skip
@pytest.mark.parametrize("command", ["bc train", "replay-bag --list", "bc topics"])
def test_bad_bags_give_one_line_and_exit_2(tmp_path, make_bag, command):
    from typer.testing import CliRunner

    from vlm_social_nav.cli import app

    bag = make_bag(tmp_path)
    out = tmp_path / "out" / "bc.npz"
    args = {
        "bc train": ["bc", "train", str(bag), "--out", str(out), "--epochs", "1"],
        "replay-bag --list": ["replay-bag", str(bag), "--list"],
        "bc topics": ["bc", "topics", str(bag)],
    }[command]
    result = CliRunner().invoke(app, args)
    if make_bag is _other_distribution_bag and command != "bc train":
        # listing reads no message: the bag's own definitions are listed as they are
        assert result.exit_code == 0 and "geometry_msgs/msg/Twist" in result.output
        return
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and str(bag) in lines[0]
    assert not (tmp_path / "out").exists()  # nothing half-written


def test_the_slim_type_store_is_humbles_for_every_type_it_holds(tmp_path):
    """data.msgdefs builds its store from 16 .msg texts instead of importing rosbags' Humble
    store (0.3 s): the field definitions, the message definitions written into a bag and the
    ROS 2 type hashes must be Humble's, type by type."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    from vlm_social_nav.data.msgdefs import ROS2_MSG_DEFINITIONS, ros2_typestore

    humble, slim = get_typestore(Stores.ROS2_HUMBLE), ros2_typestore()
    assert len(ROS2_MSG_DEFINITIONS) == 16
    for msgtype in ROS2_MSG_DEFINITIONS:
        assert slim.fielddefs[msgtype] == humble.fielddefs[msgtype], msgtype
        assert slim.generate_msgdef(msgtype, ros_version=2) == humble.generate_msgdef(
            msgtype, ros_version=2
        )
        assert slim.hash_rihs01(msgtype) == humble.hash_rihs01(msgtype)
    path = tmp_path / "ep_mcap"
    with BagWriter(path, storage="mcap") as w:
        _write_episode(w, n=2)
        w.write_image(0.0, np.zeros((2, 2, 3), np.uint8))
    with AnyReader([path]) as reader:
        for conn in reader.connections:
            assert conn.msgdef.data == humble.generate_msgdef(conn.msgtype, ros_version=2)[0]
            assert conn.digest == humble.hash_rihs01(conn.msgtype)
