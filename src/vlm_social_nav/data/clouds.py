"""Point clouds flattened to planar scans (a 3D lidar seen as a 2D one).

Pure numpy on sensor_msgs/PointCloud2 messages of ROS 1, ROS 2 or rosbags alike: the ROS nodes
use it on live clouds, bag reading on recorded ones (e.g. SCAND's Velodyne points).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pydantic import ConfigDict, Field

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.types import LaserScan

# sensor_msgs/PointField datatype -> numpy type
POINT_FIELD_DTYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}


class CloudConfig(FiniteModel):
    """Flattening a 3D point cloud to a planar scan (points in the base frame)."""

    model_config = ConfigDict(extra="forbid")

    z_min: float = Field(0.05, description="lowest point kept [m] above the base frame")
    z_max: float = Field(1.5, description="highest point kept [m]")
    beams: int = Field(360, ge=1, description="beams of the flattened scan over 360 degrees")
    range_max: float = Field(10.0, gt=0, description="farthest point kept [m]")


def cloud_points(msg: Any) -> np.ndarray:
    """sensor_msgs/PointCloud2 -> (N, 3) float x, y, z, without NaN points."""
    fields = {f.name: f for f in msg.fields}
    missing = [name for name in ("x", "y", "z") if name not in fields]
    if missing:
        raise ValueError(f"PointCloud2 has no field(s) {missing}; fields are {sorted(fields)}")
    endian = ">" if msg.is_bigendian else "<"
    dtype = np.dtype(
        {
            "names": ["x", "y", "z"],
            "formats": [endian + POINT_FIELD_DTYPES[fields[n].datatype] for n in ("x", "y", "z")],
            "offsets": [fields[n].offset for n in ("x", "y", "z")],
            "itemsize": msg.point_step,
        }
    )
    raw = np.frombuffer(bytes(msg.data), dtype=np.uint8)
    rows = raw.reshape(msg.height, msg.row_step)[:, : msg.width * msg.point_step]
    cloud = np.frombuffer(np.ascontiguousarray(rows).tobytes(), dtype=dtype)
    xyz = np.stack([cloud["x"], cloud["y"], cloud["z"]], axis=1).astype(float)
    return xyz[np.all(np.isfinite(xyz), axis=1)]


def cloud_to_scan(
    points: np.ndarray, z_min: float, z_max: float, beams: int, range_max: float
) -> LaserScan:
    """Flatten (N, 3) base-frame points with z in [z_min, z_max] to a 360-degree planar scan.

    Each beam keeps the nearest point in its angular bin, as a 2D lidar would see it.
    """
    if beams < 1:
        raise ValueError(f"beams must be >= 1, got {beams}")
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    pts = pts[(pts[:, 2] >= z_min) & (pts[:, 2] <= z_max)]
    r = np.hypot(pts[:, 0], pts[:, 1])
    keep = r <= range_max
    pts, r = pts[keep], r[keep]
    increment = 2.0 * math.pi / beams
    index = np.floor((np.arctan2(pts[:, 1], pts[:, 0]) + math.pi) / increment).astype(int)
    index = np.clip(index, 0, beams - 1)
    ranges = np.full(beams, np.inf)
    np.minimum.at(ranges, index, r)
    return LaserScan(
        ranges=ranges, angle_min=-math.pi, angle_increment=increment, range_max=range_max
    )


def cloud_msg_to_scan(msg: Any, config: CloudConfig | None = None) -> LaserScan:
    """A PointCloud2 message, flattened with `config`, as a planar scan."""
    c = config or CloudConfig()
    return cloud_to_scan(cloud_points(msg), c.z_min, c.z_max, c.beams, c.range_max)
