"""Robot logs as ROS bags, with the `rosbags` library (no ROS installation needed).

Writing: rosbag2 (sqlite3 or mcap storage, ROS 2 Humble message definitions), or ROS 1 bags
(`version="ros1"`, Noetic definitions). Reading: either kind, through `rosbags.highlevel.
AnyReader`, converted to the package's own types by `data.messages`, the conversion the
live ROS nodes use too (so a bag replays what the robot saw):

    /scan     sensor_msgs/LaserScan      -> types.LaserScan (range_min/range_max applied)
              (or sensor_msgs/PointCloud2, flattened to a planar scan: data.clouds)
    /cmd_vel  geometry_msgs/Twist        -> types.Command
    /odom     nav_msgs/Odometry          -> types.RobotState (pose + body-frame twist)
    /goal     geometry_msgs/PoseStamped  -> (x, y) goal in the world (odom) frame
    images    sensor_msgs/Image          -> HxWx3 uint8 RGB (messages.IMAGE_ENCODINGS)
              (or sensor_msgs/CompressedImage, JPEG or PNG)
    text      std_msgs/String            -> str

Topic names are a `TopicMap`; other datasets (e.g. SCAND, whose Jackal bags carry odometry on
/jackal_velocity_controller/odom) are read by mapping their names, for example
`TopicMap.parse("odom=/jackal_velocity_controller/odom,cmd_vel=/navigation/cmd_vel")`.
Times are the bag's receive timestamps in seconds.

A bag being written lives in a temporary sibling path (`io.partial_path`) and is renamed on
`close()`, so an interrupted recording never leaves a half-written bag under the final name.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import ConfigDict, Field
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Nodetype

from vlm_social_nav.data import messages
from vlm_social_nav.data.clouds import CloudConfig, cloud_msg_to_scan
from vlm_social_nav.data.msgdefs import ros1_typestore, ros2_typestore
from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.io import InputError, one_line, partial_path
from vlm_social_nav.types import Command, LaserScan, RobotState

BagVersion = Literal["ros2", "ros1"]
Storage = Literal["sqlite3", "mcap"]

MSGTYPES = {
    "scan": "sensor_msgs/msg/LaserScan",
    "cmd_vel": "geometry_msgs/msg/Twist",
    "odom": "nav_msgs/msg/Odometry",
    "goal": "geometry_msgs/msg/PoseStamped",
    "image": "sensor_msgs/msg/Image",
    "text": "std_msgs/msg/String",
    "cloud": "sensor_msgs/msg/PointCloud2",
}
CLOUD_MSGTYPE = MSGTYPES["cloud"]
COMPRESSED_IMAGE_MSGTYPE = "sensor_msgs/msg/CompressedImage"


class TopicMap(FiniteModel):
    """Topic name of each stream kind in a bag."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    scan: str = Field("/scan", description="sensor_msgs/LaserScan topic")
    cmd_vel: str = Field("/cmd_vel", description="geometry_msgs/Twist topic (the action)")
    odom: str = Field("/odom", description="nav_msgs/Odometry topic")
    goal: str = Field("/goal", description="geometry_msgs/PoseStamped topic")
    image: str = Field("/camera/image_raw", description="sensor_msgs/Image topic")
    text: str = Field("/vlm/answer", description="std_msgs/String topic")

    @classmethod
    def parse(cls, spec: str | None) -> TopicMap:
        """Build from "kind=/topic,kind=/topic" (unnamed kinds keep their defaults)."""
        if not spec:
            return cls()
        values: dict[str, str] = {}
        for part in spec.split(","):
            kind, sep, topic = part.strip().partition("=")
            if not sep or kind not in cls.model_fields or not topic.startswith("/"):
                raise ValueError(
                    f"topic map entry {part!r}: expected KIND=/topic with KIND one of "
                    f"{sorted(cls.model_fields)}"
                )
            values[kind] = topic
        return cls(**values)

    def kind_of(self, topic: str) -> str | None:
        for kind, name in self.model_dump().items():
            if name == topic:
                return kind
        return None


# -- writing: rosbags messages built with data.messages' layout -------------------------------


def _stamp(store: Any, t: float) -> Any:
    sec, nanosec = messages.stamp_parts(t)
    return store.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


class _Builder:
    """Message constructors for one type store (ROS 2 Humble's definitions or ROS 1 Noetic).

    rosbags messages are built whole (its dataclasses take every field), not filled in place
    as the nodes' are; the numbers in them come from data.messages, as the nodes' do.
    """

    def __init__(self, version: BagVersion):
        self.version = version
        self.store = ros1_typestore() if version == "ros1" else ros2_typestore()
        self.T = self.store.types

    def header(self, t: float, frame_id: str) -> Any:
        if self.version == "ros1":
            return self.T["std_msgs/msg/Header"](
                seq=0, stamp=_stamp(self.store, t), frame_id=frame_id
            )
        return self.T["std_msgs/msg/Header"](stamp=_stamp(self.store, t), frame_id=frame_id)

    def vec3(self, x: float = 0.0, y: float = 0.0, z: float = 0.0) -> Any:
        return self.T["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))

    def pose(self, x: float, y: float, yaw: float) -> Any:
        qx, qy, qz, qw = messages.yaw_to_quaternion(yaw)
        return self.T["geometry_msgs/msg/Pose"](
            position=self.T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0),
            orientation=self.T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        )

    def scan(self, t: float, scan: LaserScan, frame_id: str, range_min: float) -> Any:
        return self.T["sensor_msgs/msg/LaserScan"](
            header=self.header(t, frame_id),
            angle_min=float(scan.angle_min),
            angle_max=messages.scan_angle_max(scan),
            angle_increment=float(scan.angle_increment),
            time_increment=0.0,
            scan_time=0.0,
            range_min=float(range_min),
            range_max=float(scan.range_max),
            ranges=np.asarray(scan.ranges, dtype=np.float32),
            intensities=np.zeros(0, dtype=np.float32),
        )

    def twist(self, cmd: Command) -> Any:
        twist = self.T["geometry_msgs/msg/Twist"]
        return twist(linear=self.vec3(cmd.v), angular=self.vec3(z=cmd.w))

    def odom(self, t: float, state: RobotState, frame_id: str, child_frame_id: str) -> Any:
        cov = np.zeros(36, dtype=np.float64)
        return self.T["nav_msgs/msg/Odometry"](
            header=self.header(t, frame_id),
            child_frame_id=child_frame_id,
            pose=self.T["geometry_msgs/msg/PoseWithCovariance"](
                pose=self.pose(state.x, state.y, state.theta), covariance=cov
            ),
            twist=self.T["geometry_msgs/msg/TwistWithCovariance"](
                twist=self.twist(Command(state.v, state.w)), covariance=cov.copy()
            ),
        )

    def goal(self, t: float, goal: tuple[float, float], frame_id: str) -> Any:
        return self.T["geometry_msgs/msg/PoseStamped"](
            header=self.header(t, frame_id), pose=self.pose(goal[0], goal[1], 0.0)
        )

    def image(self, t: float, image: np.ndarray, frame_id: str) -> Any:
        img = messages.rgb8_pixels(image)
        h, w, _ = img.shape
        return self.T["sensor_msgs/msg/Image"](
            header=self.header(t, frame_id),
            height=h,
            width=w,
            encoding="rgb8",
            is_bigendian=0,
            step=3 * w,
            data=img.reshape(-1),
        )

    def cloud(self, t: float, points: np.ndarray, frame_id: str) -> Any:
        xyz = np.ascontiguousarray(points, dtype="<f4")
        if xyz.ndim != 2 or xyz.shape[1] != 3:
            raise ValueError(f"cloud points must be (N, 3), got shape {xyz.shape}")
        field = self.T["sensor_msgs/msg/PointField"]
        float32 = 7  # sensor_msgs/PointField FLOAT32
        fields = [
            field(name=n, offset=4 * i, datatype=float32, count=1) for i, n in enumerate("xyz")
        ]
        return self.T["sensor_msgs/msg/PointCloud2"](
            header=self.header(t, frame_id),
            height=1,
            width=len(xyz),
            fields=fields,
            is_bigendian=False,
            point_step=12,
            row_step=12 * len(xyz),
            data=xyz.reshape(-1).view(np.uint8),
            is_dense=True,
        )

    def string(self, text: str) -> Any:
        return self.T["std_msgs/msg/String"](data=str(text))

    def serialize(self, msg: Any, msgtype: str) -> bytes:
        if self.version == "ros1":
            return self.store.serialize_ros1(msg, msgtype)
        return self.store.serialize_cdr(msg, msgtype)


def _remove(path: Path) -> None:
    """Remove a file or a directory tree, if it exists."""
    if path.is_dir():
        shutil.rmtree(path, ignore_errors=True)
    elif path.exists():
        path.unlink()


class BagWriter:
    """Write a robot log as a bag. Use as a context manager, or call `close()`.

    `path` is the final bag path (a directory for rosbag2, a .bag file for ROS 1); it must not
    exist. Each `write_*` takes the time `t` [s] used as both receive and header stamp.
    """

    def __init__(
        self,
        path: str | Path,
        topics: TopicMap | None = None,
        version: BagVersion = "ros2",
        storage: Storage = "sqlite3",
        frame_id: str = "odom",
        base_frame_id: str = "base_link",
    ):
        from rosbags import rosbag1, rosbag2

        if version not in ("ros2", "ros1"):
            raise ValueError(f"bag version {version!r}: allowed are 'ros2', 'ros1'")
        if storage not in ("sqlite3", "mcap"):
            raise ValueError(f"bag storage {storage!r}: allowed are 'sqlite3', 'mcap'")
        self.path = Path(path)
        if self.path.exists():
            raise ValueError(f"bag {self.path} already exists; choose a new path")
        self.topics = topics or TopicMap()
        self.frame_id = frame_id
        self.base_frame_id = base_frame_id
        self._build = _Builder(version)
        # A ROS 1 bag is one file, written as its partial path (`.NAME.partial.bag`). A rosbag2
        # is a directory whose database file is named after it, so it is written as
        # `.NAME.partial/NAME` (the final name inside: `NAME/NAME.db3`, as `ros2 bag record`
        # names it), and that inner directory is renamed.
        self._staging = partial_path(self.path)
        _remove(self._staging)
        if version == "ros1":
            self._tmp = self._staging
            self._writer = rosbag1.Writer(self._tmp)
        else:
            self._staging.mkdir(parents=True)
            self._tmp = self._staging / self.path.name
            plugin = {"sqlite3": rosbag2.StoragePlugin.SQLITE3, "mcap": rosbag2.StoragePlugin.MCAP}[
                storage
            ]
            self._writer = rosbag2.Writer(self._tmp, version=9, storage_plugin=plugin)
        self._writer.open()
        self._connections: dict[str, Any] = {}
        self._closed = False

    def _write(self, topic: str, msgtype: str, t: float, msg: Any) -> None:
        if self._closed:
            raise ValueError(f"bag {self.path} is closed")
        if topic not in self._connections:
            self._connections[topic] = self._writer.add_connection(
                topic, msgtype, typestore=self._build.store
            )
        stamp = round(t * 1e9)
        self._writer.write(self._connections[topic], stamp, self._build.serialize(msg, msgtype))

    def write_scan(
        self, t: float, scan: LaserScan, frame_id: str = "base_scan", range_min: float = 0.0
    ) -> None:
        """`range_min` [m] is the sensor's nearest valid range, written as the message's (the
        package's LaserScan has inf where nothing was hit and needs none; a robot's driver
        reports one, and readers drop ranges below it)."""
        msg = self._build.scan(t, scan, frame_id, range_min)
        self._write(self.topics.scan, MSGTYPES["scan"], t, msg)

    def write_cmd(self, t: float, cmd: Command) -> None:
        self._write(self.topics.cmd_vel, MSGTYPES["cmd_vel"], t, self._build.twist(cmd))

    def write_odom(self, t: float, state: RobotState) -> None:
        msg = self._build.odom(t, state, self.frame_id, self.base_frame_id)
        self._write(self.topics.odom, MSGTYPES["odom"], t, msg)

    def write_goal(self, t: float, goal: tuple[float, float]) -> None:
        self._write(self.topics.goal, MSGTYPES["goal"], t, self._build.goal(t, goal, self.frame_id))

    def write_image(
        self, t: float, image: np.ndarray, topic: str | None = None, frame_id: str = "camera"
    ) -> None:
        self._write(
            topic or self.topics.image, MSGTYPES["image"], t, self._build.image(t, image, frame_id)
        )

    def write_cloud(
        self, t: float, points: np.ndarray, topic: str | None = None, frame_id: str = "base_link"
    ) -> None:
        """A 3D lidar's points (N, 3) [m] as sensor_msgs/PointCloud2 (float32 x, y, z)."""
        msg = self._build.cloud(t, points, frame_id)
        self._write(topic or self.topics.scan, MSGTYPES["cloud"], t, msg)

    def write_string(self, t: float, text: str, topic: str | None = None) -> None:
        self._write(topic or self.topics.text, MSGTYPES["text"], t, self._build.string(text))

    def close(self) -> None:
        """Finish the bag and move it to its final path."""
        if self._closed:
            return
        self._closed = True
        self._writer.close()
        self._tmp.replace(self.path)
        _remove(self._staging)

    def abort(self) -> None:
        """Drop the partial bag (nothing is left under the final path)."""
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.close()
        finally:
            _remove(self._staging)

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


# -- reading ----------------------------------------------------------------------------------


_CONVERT: dict[str, Callable[[Any], Any]] = {
    "scan": messages.scan_from_msg,
    "cmd_vel": messages.command_from_twist,
    "odom": messages.state_from_odom,
    "goal": messages.goal_from_pose,
    "image": messages.image_from_msg,
    "text": messages.text_from_string,
}


def _convert(kind: str, msgtype: str, msg: Any, cloud: CloudConfig | None, lazy: bool) -> Any:
    """One deserialised message of stream `kind` as the package's value (see the module doc)."""
    if kind == "scan" and msgtype == CLOUD_MSGTYPE:
        return cloud_msg_to_scan(msg, cloud)
    if kind == "image" and lazy:
        return messages.image_decoder(msg)
    if kind == "image" and msgtype == COMPRESSED_IMAGE_MSGTYPE:
        return messages.image_from_compressed(msg)
    return _CONVERT[kind](msg)


@dataclass(frozen=True)
class BagMessage:
    """One message of a bag, converted: `kind` is a TopicMap field name."""

    t: float  # receive time [s]
    topic: str
    kind: str
    data: Any  # LaserScan | Command | RobotState | (x, y) | ndarray (or its decoder) | str


def list_topics(paths: str | Path | Sequence[str | Path]) -> dict[str, tuple[str, int]]:
    """Topic -> (message type, message count) of one or more bags (rosbag2 or ROS 1)."""
    paths = [paths] if isinstance(paths, (str, Path)) else paths
    out: dict[str, tuple[str, int]] = {}
    with AnyReader([Path(p) for p in paths]) as reader:
        for conn in reader.connections:
            _, count = out.get(conn.topic, (conn.msgtype, 0))
            out[conn.topic] = (conn.msgtype, count + conn.msgcount)
    return out


def read_bag(
    paths: str | Path | Sequence[str | Path],
    topics: TopicMap | None = None,
    kinds: Sequence[str] | None = None,
    cloud: CloudConfig | None = None,
    lazy_images: bool = False,
) -> Iterator[BagMessage]:
    """Yield the mapped topics' messages in time order, converted to the package's types.

    `kinds` restricts to some TopicMap fields (e.g. ("scan", "cmd_vel")). A scan topic that
    holds sensor_msgs/PointCloud2 (a 3D lidar, e.g. SCAND's Velodyne) is flattened to a planar
    LaserScan with `cloud` (points taken to be in the base frame). With `lazy_images` an
    image is a function that decodes it when called (`messages.image_decoder`: a replay
    decodes only the frames its policy looks at). A bag that does not exist or is not a bag
    raises ValueError naming it.
    """
    topics = topics or TopicMap()
    wanted = set(kinds or _CONVERT)
    unknown = wanted - set(_CONVERT)
    if unknown:
        raise ValueError(f"unknown stream kinds {sorted(unknown)}: allowed are {sorted(_CONVERT)}")
    paths = [paths] if isinstance(paths, (str, Path)) else paths
    bag_paths = [Path(p) for p in paths]
    for p in bag_paths:
        if not p.exists():
            raise ValueError(f"bag {p} does not exist")
    try:
        reader = AnyReader(bag_paths, default_typestore=ros2_typestore())
        reader.open()
    except Exception as exc:  # rosbags raises its own error types for unreadable bags
        where = [str(p) for p in bag_paths]
        raise InputError(f"cannot read bag(s) {where}: {one_line(str(exc))}") from exc
    try:
        kinds_of = {conn.topic: topics.kind_of(conn.topic) for conn in reader.connections}
        selected = [conn for conn in reader.connections if kinds_of[conn.topic] in wanted]
        if not selected:  # rosbags reads every connection when given none
            return
        reference = ros2_typestore()
        for conn in selected:
            check_definition(reader.typestore, reference, conn.msgtype, _bag_of(conn, bag_paths))
        messages_in = reader.messages(connections=selected)
        counts: dict[str, int] = {}
        while True:
            try:  # a file cut short: an InputError naming the bag
                item = next(messages_in, None)
            except Exception as exc:  # rosbags raises its own error types
                read = sum(counts.values())
                raise InputError(
                    f"cannot read bag(s) {[str(p) for p in bag_paths]} after {read} message(s): "
                    f"{one_line(str(exc))}"
                ) from exc
            if item is None:
                return
            conn, stamp, raw = item
            kind = kinds_of[conn.topic]
            index = counts.get(conn.topic, 0)
            counts[conn.topic] = index + 1
            try:  # a message that does not decode or holds NaN: an InputError naming it
                msg = reader.deserialize(raw, conn.msgtype)
                data = _convert(kind, conn.msgtype, msg, cloud, lazy_images)
            except Exception as exc:  # rosbags and the decoders raise their own error types
                raise InputError(
                    f"bag {_bag_of(conn, bag_paths)}: topic {conn.topic} message {index} "
                    f"(counted from 0, t={stamp * 1e-9:.3f} s): {one_line(str(exc))}"
                ) from exc
            yield BagMessage(t=stamp * 1e-9, topic=conn.topic, kind=kind, data=data)
    finally:
        reader.close()


def _bag_of(conn: Any, paths: Sequence[Path]) -> str:
    """The bag file or directory a connection comes from (rosbags' reader of it has a path)."""
    path = getattr(conn.owner, "path", None)
    return str(path) if path is not None else str([str(p) for p in paths])


def _field_names(store: Any, msgtype: str) -> dict[str, Any]:
    return dict(store.fielddefs[msgtype][1])


def check_definition(theirs: Any, reference: Any, msgtype: str, bag: str) -> None:
    """A bag carries its own message definitions (rosbags decodes with them). One whose
    message lacks a field the conversions read (another ROS distribution's, or a custom type
    under a standard name) raises ValueError naming the bag, the type and the fields, before
    any message is read. Nested message types are checked too; extra fields are fine (a ROS 1
    Header's `seq`)."""
    if msgtype not in reference.fielddefs:
        return
    missing = sorted(set(_field_names(reference, msgtype)) - set(_field_names(theirs, msgtype)))
    if missing:
        raise ValueError(
            f"bag {bag}: its {msgtype} has no field(s) {missing}: a definition of another ROS "
            "distribution (or a custom type under that name), not ROS 2 Humble's or newer, "
            "nor ROS 1 Noetic's"
        )
    for name, (nodetype, spec) in reference.fielddefs[msgtype][1]:
        if nodetype != Nodetype.NAME:
            continue
        their_node, their_spec = _field_names(theirs, msgtype)[name]
        if (their_node, their_spec) != (nodetype, spec):
            raise ValueError(
                f"bag {bag}: field {name!r} of its {msgtype} is not a {spec}: a definition of "
                "another ROS distribution (or a custom type under that name)"
            )
        check_definition(theirs, reference, spec, bag)


@dataclass
class BagStreams:
    """A bag's mapped streams as time-ordered lists (times [s] and converted values)."""

    times: dict[str, list[float]]
    values: dict[str, list[Any]]

    def get(self, kind: str) -> tuple[np.ndarray, list[Any]]:
        return np.asarray(self.times.get(kind, []), dtype=float), self.values.get(kind, [])


def read_streams(
    paths: str | Path | Sequence[str | Path],
    topics: TopicMap | None = None,
    kinds: Sequence[str] | None = None,
    cloud: CloudConfig | None = None,
) -> BagStreams:
    """All mapped messages of `read_bag`, grouped by kind."""
    times: dict[str, list[float]] = {}
    values: dict[str, list[Any]] = {}
    for m in read_bag(paths, topics, kinds, cloud):
        times.setdefault(m.kind, []).append(m.t)
        values.setdefault(m.kind, []).append(m.data)
    return BagStreams(times, values)
