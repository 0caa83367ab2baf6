"""Big obstacle clouds stay cheap: a plan's distance queries see only the points near the robot.

Every distance the planner asks of its obstacle points goes through the shared distance field
(planner.distance: the grid and its exact tree) and is capped at

    cap = radius + obstacle_influence + safety_margin   [m]

and every query lies within `query_reach` of the robot's position, in x and in y: the rollout
(|v| dt per step), the obstacle critic's continuations from its end (together at most the
longer of the rollout and the look-ahead), the safe stop's probe `free_space_probe` ahead of
the end of the slowest rollout, the robot's own position. A point farther than

    reach + cap + 2 h   (h = grid_resolution)

from the robot in x or in y is farther than cap from every query, and its grid cell's centre
is farther than cap + h*sqrt(2) from every query's cell centre. So it changes no exact
distance (capped at cap) and no grid value (the distance between cell centres, capped at cap):
`crop_square` drops it and every distance, collision decision, cost and command stays what it
is with the whole cloud, to the last bit (tests/test_planner_clouds.py compares the cut cloud's
plans with the whole cloud's and with brute-force distances). The grid itself already reduces
the kept points to one occupied cell each; the exact tree is asked for the few samples the grid
cannot decide and is built from the points near them only (`ObstacleField.exact_xy`).

The navigation grid (the free-space path to the goal) spans robot and goal and gets the whole
cloud, rebuilt every `path_refresh` plans.

A cloud of at most `CROP_MIN_POINTS` points is used as it is: the cut would cost more than it
saves (and changes nothing either way).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from vlm_social_nav.planner.config import DWAConfig

CROP_MIN_POINTS = 4096  # clouds up to this size are not cut [-]
CROP_CHUNK = 16384  # rows per step of the cut (256 kB of points: stays in the cache) [-]


def distance_cap(config: DWAConfig) -> float:
    """The distance field's cap: radius + obstacle_influence + safety_margin [m]."""
    return config.limits.radius + config.obstacle_influence + config.safety_margin


def query_reach(config: DWAConfig, v_values: np.ndarray) -> float:
    """Farthest [m] from the robot's position, in x and in y, that a plan's distance query can
    lie, for the window's speed samples `v_values` (module docstring).

    The rollout at speed v stays within |v| T dt (path length); the obstacle critic's
    continuations add at most max(lookahead - |v| T dt, 0); the safe stop's probe starts at the
    end of the slowest rollout. A small relative slack covers the rounding of the sums.
    """
    duration = config.steps * config.dt
    speeds = np.abs(v_values)
    rollout = float(speeds.max()) * duration
    probe = float(speeds.min()) * duration + config.free_space_probe
    lookahead = 0.0
    # the obstacle critic's settings, by their method: importing its class here would close an
    # import cycle (critics -> distance -> clouds)
    obstacle = config.critics.get("obstacle")
    length = getattr(obstacle, "lookahead_length", None)
    if callable(length):
        lookahead = float(length(config))
    reach = max(rollout, lookahead, probe)
    return reach * (1.0 + 1e-9) + 1e-9


def crop_radius(config: DWAConfig, v_values: np.ndarray) -> float:
    """Half-side [m] of the square around the robot that holds every point a plan can see."""
    return query_reach(config, v_values) + distance_cap(config) + 2.0 * config.grid_resolution


def crop_square(points: np.ndarray, centre: tuple[float, float], half: float) -> np.ndarray:
    """The rows of `points` (N, 2) with |x - cx| <= half and |y - cy| <= half, in order.

    Each row read as one complex number (x + iy), in chunks of `CROP_CHUNK` rows that stay in
    the cache: about 2-3 ms for 10^6 points here, where an (N, 2) comparison against a (2,)
    bound takes 10-15 ms in numpy. Rows with NaN never pass; the planner rejects them before.
    """
    points = np.ascontiguousarray(points, dtype=float)
    rows = points.view(np.complex128).reshape(-1)  # row k = x_k + i y_k
    shift = complex(centre[0], centre[1])
    size = min(CROP_CHUNK, len(rows))
    offset = np.empty(size, dtype=np.complex128)
    coords = offset.view(np.float64)  # |x - cx|, |y - cy| interleaved
    within = np.empty(2 * size, dtype=bool)
    both = within.view(np.uint16)  # a row's two flags as one number: inside when both hold
    inside = np.frombuffer(b"\x01\x01", dtype=np.uint16)[0]
    keep = []
    for start in range(0, len(rows), CROP_CHUNK):
        n = min(CROP_CHUNK, len(rows) - start)
        np.subtract(rows[start : start + n], shift, out=offset[:n])
        np.abs(coords[: 2 * n], out=coords[: 2 * n])
        np.less_equal(coords[: 2 * n], half, out=within[: 2 * n])
        keep.append(np.flatnonzero(both[:n] == inside) + start)
    index = np.concatenate(keep) if keep else np.zeros(0, dtype=np.intp)
    return np.take(points, index, axis=0)


def obstacles_near(
    points: np.ndarray, centre: tuple[float, float], config: DWAConfig, v_values: np.ndarray
) -> np.ndarray:
    """`points` cut to the square a plan can see (`crop_radius`); small clouds as they are."""
    if len(points) <= CROP_MIN_POINTS:
        return points
    return crop_square(points, centre, crop_radius(config, v_values))


def grid_cells(
    points: np.ndarray, origin: np.ndarray, cell: float, shape: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray]:
    """The points (N, 2) inside a grid of `shape` cells of size `cell` [m] from `origin`, and
    their cells: (their row indices (M,), their flat cells i * shape[1] + j (M,)), with
    i = floor((x - origin_x) / cell) and j likewise: the arithmetic of
    np.floor((points - origin) / cell), chunked like `crop_square` (the (N, 2) form takes
    about 50 ms for 10^6 points here, this about 5); up to `CROP_MIN_POINTS` points in that
    (N, 2) form, whose few numpy calls cost less there (a scan: 20 us instead of 60)."""
    if len(points) <= CROP_MIN_POINTS:
        u = np.asarray(points, dtype=float) - np.asarray(origin, dtype=float)
        u /= cell
        np.floor(u, out=u)
        inside = (u[:, 0] >= 0.0) & (u[:, 0] < shape[0]) & (u[:, 1] >= 0.0) & (u[:, 1] < shape[1])
        index = np.flatnonzero(inside)
        ij = u[index].astype(np.intp)
        return index, ij[:, 0] * shape[1] + ij[:, 1]
    return _grid_cells_chunked(points, origin, cell, shape)


def _grid_cells_chunked(
    points: np.ndarray, origin: np.ndarray, cell: float, shape: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray]:
    """`grid_cells` of a big cloud, in chunks of `CROP_CHUNK` rows (see there)."""
    points = np.ascontiguousarray(points, dtype=float)
    rows = points.view(np.complex128).reshape(-1)
    shift = complex(float(origin[0]), float(origin[1]))
    size = min(CROP_CHUNK, len(rows))
    offset = np.empty(size, dtype=np.complex128)
    coords = offset.view(np.float64)  # (x - ox) / cell, (y - oy) / cell interleaved
    limits = np.tile(np.array(shape, dtype=float), size)
    within = np.empty(2 * size, dtype=bool)
    below = np.empty(2 * size, dtype=bool)
    both = within.view(np.uint16)
    inside = np.frombuffer(b"\x01\x01", dtype=np.uint16)[0]
    index, flat = [], []
    for start in range(0, len(rows), CROP_CHUNK):
        n = min(CROP_CHUNK, len(rows) - start)
        u = coords[: 2 * n]
        np.subtract(rows[start : start + n], shift, out=offset[:n])
        np.divide(u, cell, out=u)
        np.floor(u, out=u)
        np.greater_equal(u, 0.0, out=within[: 2 * n])
        np.less(u, limits[: 2 * n], out=below[: 2 * n])
        within[: 2 * n] &= below[: 2 * n]
        keep = np.flatnonzero(both[:n] == inside)
        ij = u.reshape(n, 2)[keep].astype(np.intp)
        index.append(keep + start)
        flat.append(ij[:, 0] * shape[1] + ij[:, 1])
    if not index:
        return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    return np.concatenate(index), np.concatenate(flat)
