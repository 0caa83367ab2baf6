"""Real ROS message classes for the ROS tests: ROS 1 (genpy, Debian) and ROS 2 (rosbags).

ROS 1 messages come from Debian's python3-*-msgs packages; ROS 2 messages are the `rosbags`
typestore's dataclasses (Humble definitions), which serialize to the real CDR wire format.
"""

from __future__ import annotations

import dataclasses
from io import BytesIO
from typing import Any

import numpy as np
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Nodetype

from vlm_social_nav.ros.ros1_node import import_rospy

import_rospy()

ROS2 = get_typestore(Stores.ROS2_HUMBLE)
_NUMPY = {
    "bool": np.bool_,
    "int8": np.int8,
    "uint8": np.uint8,
    "byte": np.uint8,
    "char": np.uint8,
    "int16": np.int16,
    "uint16": np.uint16,
    "int32": np.int32,
    "uint32": np.uint32,
    "int64": np.int64,
    "uint64": np.uint64,
    "float32": np.float32,
    "float64": np.float64,
}


def _zero(base: str) -> Any:
    if base == "string":
        return ""
    if base == "bool":
        return False
    return 0.0 if base.startswith("float") else 0


def _value(node: tuple) -> Any:
    kind, detail = node
    if kind == Nodetype.BASE:
        return _zero(detail[0])
    if kind == Nodetype.NAME:
        return ros2(detail)
    inner, size = detail
    if inner[0] == Nodetype.BASE and inner[1][0] in _NUMPY:
        return np.zeros(size if kind == Nodetype.ARRAY else 0, dtype=_NUMPY[inner[1][0]])
    return [_value(inner) for _ in range(size if kind == Nodetype.ARRAY else 0)]


def ros2(name: str) -> Any:
    """A ROS 2 message of type `name` (e.g. 'sensor_msgs/msg/LaserScan') with all fields zero."""
    _, fields = ROS2.fielddefs[name]
    cls = ROS2.types[name]
    return cls(**{field: _value(node) for field, node in fields})


def as_numpy_arrays(msg: Any) -> Any:
    """Numeric lists and bytes -> numpy arrays, as rosbags' CDR serializer wants them (rclpy
    accepts lists, which is what the `convert.fill_*` functions write)."""
    _, fields = ROS2.fielddefs[msg.__msgtype__]
    for name, (kind, detail) in fields:
        value = getattr(msg, name)
        if kind == Nodetype.NAME:
            as_numpy_arrays(value)
        elif kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            inner = detail[0]
            if inner[0] == Nodetype.BASE and inner[1][0] in _NUMPY:
                dtype = _NUMPY[inner[1][0]]
                array = (
                    np.frombuffer(value, dtype)
                    if isinstance(value, bytes)
                    else np.asarray(value, dtype)
                )
                setattr(msg, name, array)
            elif inner[0] == Nodetype.NAME:
                for item in value:
                    as_numpy_arrays(item)
    return msg


def ros2_wire(msg: Any) -> Any:
    """Serialize to CDR and back: what a ROS 2 subscriber would receive."""
    msg = as_numpy_arrays(msg)
    data = ROS2.serialize_cdr(msg, msg.__msgtype__)
    return ROS2.deserialize_cdr(data, msg.__msgtype__)


def ros1_wire(msg: Any) -> Any:
    """Serialize with genpy and back: what a ROS 1 subscriber would receive."""
    buf = BytesIO()
    msg.serialize(buf)
    out = type(msg)()
    out.deserialize(buf.getvalue())
    return out


def is_ros2(msg: Any) -> bool:
    return dataclasses.is_dataclass(msg)


# ROS 1 message classes, importable only after import_rospy() put the ROS path on sys.path.
from geometry_msgs.msg import Point, PoseStamped, Quaternion, Twist  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from sensor_msgs.msg import Image, LaserScan, PointCloud2, PointField  # noqa: E402
from std_msgs.msg import Header, String  # noqa: E402
from visualization_msgs.msg import Marker, MarkerArray  # noqa: E402

__all__ = [
    "ROS2",
    "Header",
    "Image",
    "LaserScan",
    "Marker",
    "MarkerArray",
    "Odometry",
    "Point",
    "PointCloud2",
    "PointField",
    "PoseStamped",
    "Quaternion",
    "String",
    "Twist",
    "is_ros2",
    "ros1_wire",
    "ros2",
    "ros2_wire",
]
