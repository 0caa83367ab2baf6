"""Group formations: where the members of a standing or walking group stand, and whether they can.

Pure geometry (numbers in, arrays out), shared by the scenario loader (which refuses a group
that cannot stand where it is put) and by `spawn` (which places the members of an episode):

- a standing group is an F-formation (Kendon 1990): `n` members evenly spaced on a circle of
  `radius` around the o-space centre, member k at angle yaw + 2 pi k / n, each facing the
  centre;
- a walking group walks abreast: member k is shifted by (k - (n - 1) / 2) x spacing along the
  left normal of the walking direction (member 0 on the right), at every point of its path.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

Point = tuple[float, float]


def circle_offsets(members: int, radius: float, yaw: float) -> np.ndarray:
    """Member offsets (n, 2) from an F-formation's centre [m]."""
    angles = yaw + 2 * math.pi * np.arange(members) / members
    return radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)


def lateral_slots(members: int, spacing: float) -> np.ndarray:
    """Each member's sideways offset (n,) from the group's centre line [m], left positive."""
    return (np.arange(members) - (members - 1) / 2) * spacing


def abreast_paths(
    start: Point, waypoints: Sequence[Point], members: int, spacing: float
) -> np.ndarray:
    """Every member's start and waypoints (n, 1 + len(waypoints), 2) [m] walking abreast.

    A point's sideways direction is the left normal of the leg that arrives at it (the first
    leg's for the start), so on a straight path the members walk parallel lines `spacing` apart.
    """
    path = np.array([start, *waypoints], dtype=float)
    legs = np.diff(path, axis=0)
    legs = np.vstack([legs[:1], legs])  # the start takes the first leg's direction
    length = np.maximum(np.hypot(legs[:, 0], legs[:, 1]), 1e-9)
    normal = np.stack([-legs[:, 1], legs[:, 0]], axis=1) / length[:, None]
    slots = lateral_slots(members, spacing)
    return path[None, :, :] + slots[:, None, None] * normal[None, :, :]


def segment_distance(point: np.ndarray, segment: Sequence[float]) -> float:
    """Distance from a point to the segment (x1, y1, x2, y2) [m]."""
    a, b = np.asarray(segment[:2], float), np.asarray(segment[2:], float)
    ab = b - a
    t = np.clip(np.dot(point - a, ab) / max(np.dot(ab, ab), 1e-12), 0.0, 1.0)
    return float(np.hypot(*(point - (a + t * ab))))


def box_distance(point: np.ndarray, center: Point, size: Point, yaw: float) -> float:
    """Distance from a point to an oriented rectangle's footprint (0 inside) [m]."""
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = point[0] - center[0], point[1] - center[1]
    local = np.array([c * dx + s * dy, -s * dx + c * dy])
    outside = np.maximum(np.abs(local) - np.asarray(size, float) / 2, 0.0)
    return float(np.hypot(*outside))


def placement_problem(
    points: np.ndarray,
    body_radius: float,
    walls: Sequence[tuple[Sequence[float], float]],
    boxes: Sequence[tuple[Point, Point, float]],
    bounds: bool = True,
) -> str | None:
    """Why members at `points` (n, 2) cannot stand there, or None.

    `walls`: (segment, thickness) per wall; `boxes`: (center, size, yaw) per box. A member
    must keep its body clear of every wall and box, stay inside the walls' bounding box, and
    not overlap another member (centres >= 2 x body_radius apart). `bounds`: whether the
    walls' bounding box applies (a single pedestrian may start outside it and walk in).
    """
    for k, p in enumerate(points):
        where = f"member {k} at ({p[0]:.2f}, {p[1]:.2f})"
        for j, (segment, thickness) in enumerate(walls):
            gap = segment_distance(p, segment) - thickness / 2
            if gap < body_radius:
                return (
                    f"{where} is inside wall map.walls.{j} ({max(gap, 0.0):.2f} m from its "
                    f"surface, a body needs {body_radius:.2f} m)"
                )
        for j, (center, size, yaw) in enumerate(boxes):
            gap = box_distance(p, center, size, yaw)
            if gap < body_radius:
                return (
                    f"{where} is inside box map.boxes.{j} ({gap:.2f} m from its surface, a "
                    f"body needs {body_radius:.2f} m)"
                )
    if walls and bounds:
        ends = np.array([seg for seg, _ in walls], dtype=float).reshape(-1, 2)
        low, high = ends.min(axis=0), ends.max(axis=0)
        for k, p in enumerate(points):
            if np.any(p < low) or np.any(p > high):
                return (
                    f"member {k} at ({p[0]:.2f}, {p[1]:.2f}) is outside the walls' bounding "
                    f"box x in [{low[0]:.2f}, {high[0]:.2f}], y in [{low[1]:.2f}, {high[1]:.2f}]"
                )
    for i in range(len(points)):
        for k in range(i + 1, len(points)):
            gap = float(np.hypot(*(points[i] - points[k])))
            if gap < 2 * body_radius:
                return (
                    f"members {i} and {k} overlap: centres {gap:.2f} m apart, bodies need "
                    f">= {2 * body_radius:.2f} m"
                )
    return None
