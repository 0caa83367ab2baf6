"""A navigation function: free-space path distance to the goal on a coarse occupancy grid.

DWA alone scores progress by the straight-line distance to the goal, so a wall between robot
and goal is a local minimum (the robot stops in front of it, or drives along it, or follows a
side corridor into a dead end). Brock and Khatib's global dynamic window replaces that distance
by a navigation function: the length of the shortest free path to the goal. Built here, top to
bottom:

1. the box: robot and goal with `margin` around them, clipped to the obstacle points' extent
   and, when that has more than `max_cells` cells, to a square around the robot (a goal outside
   the box is then reached through the box point nearest to it, and straight from there);
2. occupancy: every obstacle point marks its cell; clusters of marked cells (joined across
   one empty cell) smaller than `min_extent` in both directions are dropped: people and
   pillars are the local critics' business (a person in the way must not decide on which side
   the path passes: that is the social advice's job), walls and furniture rows, which make
   the local minima, stay; a cell closer than `inflation` (the robot's radius) to a marked
   cell is blocked (`scipy.ndimage.distance_transform_edt`);
3. cost-to-go: Dijkstra from the goal's cell over the free cells, 8-connected, edge length
   h or h*sqrt(2) (`scipy.sparse.csgraph.dijkstra`);
4. fill: a blocked cell gets the value of its nearest reachable cell plus the distance to it,
   so the field is finite and continuous wherever the robot can be (cells cut off from the goal
   get the same treatment from the reachable set); `reachable` is False when the robot's
   footprint touches no cell connected to the goal (the critic then uses the straight line);
5. detour: the grid path length minus the octile distance (the same 8-connected grid's path
   length with nothing in the way), >= 0, and 0 wherever nothing is in the way. The grid's
   own metric is anisotropic (diagonals up to 8% long, descent in 22-degree steps); keeping
   only its excess removes that: the cost-to-go is `|p - goal| + detour(p)`, exactly the
   straight distance in open space (so the planner behaves as with the goal critic there);
6. lookup: bilinear interpolation of the detour between cell centres (clamped to the box's
   border outside it); the descent bearing (for the heading and obstacle critics) is the
   straight bearing bent by the detour's gradient.

Costs: for about 12 000 cells one build takes a few milliseconds, so `NavigationCache` (the
planner's, shared by every critic that follows the path) rebuilds it only every `path_refresh`
plans (or when the goal moves, or the robot leaves the box); a lookup of the 21 525 rollout
poses of one plan is a few hundred microseconds.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from vlm_social_nav.planner.clouds import grid_cells
from vlm_social_nav.types import RobotState

if TYPE_CHECKING:
    from vlm_social_nav.planner.config import DWAConfig

# 8-connected, each edge once: from cell (i, j) to (i + di, j + dj) for these (di, dj), in the
# order of the neighbour's flat index i * ny + j; grid paths are at most about 8% longer than
# straight ones
_NEIGHBOURS = ((0, 1), (1, -1), (1, 0), (1, 1))


class NavigationFunction:
    """Cost-to-go [m] from any point to `goal` through free space, on a grid of cell `cell`."""

    def __init__(
        self,
        points: np.ndarray,
        goal: np.ndarray,
        robot: np.ndarray,
        cell: float,
        inflation: float,
        margin: float,
        max_cells: int,
        min_extent: float = 0.0,
    ) -> None:
        goal = np.asarray(goal, dtype=float)
        robot = np.asarray(robot, dtype=float)
        self.goal = goal.copy()
        self.cell = float(cell)
        lo = np.minimum(goal, robot) - margin
        hi = np.maximum(goal, robot) + margin
        if len(points):  # beyond the last obstacle point there is nothing to go around
            # per column: an (N, 2) reduction over axis 0 is 30x slower in numpy
            low = np.array([points[:, 0].min(), points[:, 1].min()])
            high = np.array([points[:, 0].max(), points[:, 1].max()])
            lo = np.maximum(lo, np.minimum(low, np.minimum(goal, robot)) - 2 * cell)
            hi = np.minimum(hi, np.maximum(high, np.maximum(goal, robot)) + 2 * cell)
        if np.prod(np.ceil((hi - lo) / cell)) > max_cells:  # too large: a square around the robot
            half = 0.5 * cell * math.floor(math.sqrt(max_cells))
            lo = np.maximum(lo, robot - half)
            hi = np.minimum(hi, robot + half)
        self.lo = lo
        shape = np.maximum(np.ceil((hi - lo) / cell).astype(int), 2)
        self.shape = (int(shape[0]), int(shape[1]))  # (nx, ny)
        self.hi = lo + shape * cell
        # a goal outside the box: the path is priced to its nearest box point, then straight
        self.target = np.clip(goal, self.lo, self.hi)
        grid = self._build(points, inflation, robot, min_extent)  # 8-connected path lengths
        # the detour: the grid path minus the same grid's path with nothing in the way (the
        # octile distance); 0 wherever nothing is in the way, whatever the direction
        nx, ny = self.shape
        t_ij = self._cell_of(self.target)[0]
        dx = np.abs(np.arange(nx) - t_ij[0])[:, None] * self.cell
        dy = np.abs(np.arange(ny) - t_ij[1])[None, :] * self.cell
        octile = np.maximum(dx, dy) + (math.sqrt(2.0) - 1.0) * np.minimum(dx, dy)
        self.detour = np.maximum(grid - octile, 0.0) if self.reachable else np.zeros(self.shape)
        self.detour_gx, self.detour_gy = np.gradient(self.detour, self.cell)

    def _cell_of(self, xy: np.ndarray) -> np.ndarray:
        ij = np.floor((np.atleast_2d(xy) - self.lo) / self.cell).astype(int)
        return np.clip(ij, 0, np.array(self.shape) - 1)

    def _build(
        self, points: np.ndarray, inflation: float, robot: np.ndarray, min_extent: float
    ) -> np.ndarray:
        ny = self.shape[1]
        marked = np.zeros(self.shape, dtype=bool)
        if len(points):
            _, cells = grid_cells(points, self.lo, self.cell, self.shape)
            marked.ravel()[cells] = True
        marked = _large_structures(marked, min_extent, self.cell)
        if marked.any():
            clearance = ndimage.distance_transform_edt(~marked) * self.cell
        else:
            clearance = np.full(self.shape, np.inf)
        blocked = clearance < inflation
        self.clearance = clearance  # per cell: distance to the nearest kept obstacle cell [m]
        goal_ij = self._cell_of(self.target)[0]
        blocked[goal_ij[0], goal_ij[1]] = False  # the goal itself is always a target

        # Dijkstra over the free cells, from the goal
        graph = free_cell_graph(~blocked, self.cell)
        dist = dijkstra(graph, directed=False, indices=int(goal_ij[0] * ny + goal_ij[1]))
        dist = dist.reshape(self.shape)

        reachable = np.isfinite(dist)
        # fill: nearest reachable cell's value plus the distance to it
        gap, (ii, jj) = ndimage.distance_transform_edt(~reachable, return_indices=True)
        # the robot reaches the goal when a reachable cell is within its footprint (its own
        # cell may count as blocked by the coarse inflation)
        robot_ij = self._cell_of(robot)[0]
        self.reachable = bool(gap[robot_ij[0], robot_ij[1]] * self.cell <= inflation + self.cell)
        if not self.reachable:
            return np.zeros(self.shape)
        return dist[ii, jj] + gap * self.cell

    def structure_clearance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Distance [m] from (x, y) to the nearest obstacle the grid kept (walls, not people),
        a cell coarse (the cell's value); inf outside the box."""
        nx, ny = self.shape
        fx = x - self.lo[0]
        fx /= self.cell
        fy = y - self.lo[1]
        fy /= self.cell
        if fx.min() >= 0 and fy.min() >= 0 and fx.max() < nx and fy.max() < ny:
            # every point in the box (the usual case): the cells as they are, no clipping
            flat = fx.astype(np.intp)
            flat *= ny
            flat += fy.astype(np.intp)
            return self.clearance.ravel()[flat]
        i = np.clip(fx, 0, nx - 1).astype(np.intp)
        j = np.clip(fy, 0, ny - 1).astype(np.intp)
        outside = (fx < 0) | (fy < 0) | (fx >= nx) | (fy >= ny)
        return np.where(outside, np.inf, self.clearance.ravel()[i * ny + j])

    def contains(self, xy: np.ndarray) -> bool:
        """True when the point lies inside the grid's box."""
        return bool(np.all(xy >= self.lo) and np.all(xy <= self.hi))

    def value(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Cost-to-go [m] at the points (x, y) (any equal shapes): the straight distance to
        the goal plus the detour, bilinear between cell centres (clamped outside the box)."""
        nx, ny = self.shape
        h = self.cell
        # cell centres sit at lo + (i + 0.5) h; clipped so that (i0 + 1, j0 + 1) is a cell
        fx = (x - self.lo[0]) / h - 0.5
        fy = (y - self.lo[1]) / h - 0.5
        np.clip(fx, 0.0, nx - 1.000001, out=fx)
        np.clip(fy, 0.0, ny - 1.000001, out=fy)
        i0 = fx.astype(np.intp)
        j0 = fy.astype(np.intp)
        fx -= i0  # now the fractions within the cell
        fy -= j0
        flat = i0 * ny
        flat += j0
        v = self.detour.ravel()
        v00, v01, v10, v11 = v[flat], v[flat + 1], v[flat + ny], v[flat + ny + 1]
        out = v00 + (v10 - v00) * fx
        out += ((v01 - v00) + (v11 - v10 - v01 + v00) * fx) * fy
        out += np.hypot(x - self.goal[0], y - self.goal[1])
        return out

    def descent_bearing(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Heading [rad] of steepest descent of the cost-to-go at (x, y): the way along the path.

        The straight bearing to the goal, bent by the detour's gradient (central differences,
        looked up in the cell): exactly the straight bearing where nothing is in the way.
        """
        nx, ny = self.shape
        i = np.clip(((x - self.lo[0]) / self.cell).astype(np.intp), 0, nx - 1)
        j = np.clip(((y - self.lo[1]) / self.cell).astype(np.intp), 0, ny - 1)
        ex, ey = x - self.goal[0], y - self.goal[1]
        d = np.maximum(np.hypot(ex, ey), 1e-9)
        gx = ex / d + self.detour_gx[i, j]
        gy = ey / d + self.detour_gy[i, j]
        return np.arctan2(-gy, -gx)


def free_cell_graph(free: np.ndarray, cell: float) -> csr_matrix:
    """The 8-connected graph of the `free` cells (nx, ny) as an upper-triangular CSR matrix
    (each edge once, `dijkstra(directed=False)` reads both ways), edge length cell or
    cell * sqrt(2), built row by row in CSR order (what coo_matrix(...).tocsr() gives, without
    its sort, which cost about as much as Dijkstra itself)."""
    nx, ny = free.shape
    ok = np.zeros((nx, ny, len(_NEIGHBOURS)), dtype=bool)  # edge (i, j) -> neighbour k exists
    offsets, lengths = [], []
    for k, (di, dj) in enumerate(_NEIGHBOURS):
        # cell a = (i, j) and its neighbour b = (i + di, j + dj), both inside the grid
        i_a, j_a = slice(0, nx - di), slice(max(0, -dj), ny - max(0, dj))
        i_b, j_b = slice(di, nx), slice(max(0, dj), ny - max(0, -dj))
        ok[i_a, j_a, k] = free[i_a, j_a] & free[i_b, j_b]
        offsets.append(di * ny + dj)
        lengths.append(math.hypot(di, dj) * cell)
    edges = ok.reshape(nx * ny, len(_NEIGHBOURS))
    indices = (np.arange(nx * ny)[:, None] + np.array(offsets))[edges]
    data = np.broadcast_to(np.array(lengths), edges.shape)[edges]
    indptr = np.zeros(nx * ny + 1, dtype=np.intp)
    np.cumsum(edges.sum(axis=1), out=indptr[1:])
    return csr_matrix((data, indices, indptr), shape=(nx * ny, nx * ny))


def _large_structures(marked: np.ndarray, min_extent: float, cell: float) -> np.ndarray:
    """`marked` without the clusters whose bounding box is under `min_extent` both ways."""
    if min_extent <= 0 or not marked.any():
        return marked
    joined = ndimage.binary_dilation(marked, structure=np.ones((3, 3), dtype=bool))
    labels, count = ndimage.label(joined, structure=np.ones((3, 3), dtype=bool))
    keep = np.zeros(count + 1, dtype=bool)
    for label, box in enumerate(ndimage.find_objects(labels), start=1):
        # the dilation adds a cell on each side
        extent = (max(box[0].stop - box[0].start, box[1].stop - box[1].start) - 2) * cell
        keep[label] = extent >= min_extent
    return marked & keep[labels]


class NavigationCache:
    """The planner's navigation function across plans, rebuilt only when it is stale.

    Stale: `path_refresh` plans old, the goal moved by more than a cell, or the robot left the
    grid; in between, the obstacle points of the last build stand for the static surroundings
    (the obstacle critic, which sees every scan, keeps the robot safe). A plan without
    obstacle points drops it: with nothing to go around, the straight line is the path.
    The planner calls `next_plan` once per plan; `PlanContext.navigation` calls `get`.
    """

    def __init__(self, config: DWAConfig) -> None:
        self.config = config
        self.function: NavigationFunction | None = None
        self._plans_since_build = 0

    def reset(self) -> None:
        """Forget the function (a new episode)."""
        self.function = None
        self._plans_since_build = 0

    def next_plan(self, has_obstacles: bool) -> None:
        """Count one more plan (before any `get` in it); no obstacle points: drop the function."""
        self._plans_since_build += 1
        if not has_obstacles:
            self.function = None

    def get(
        self, state: RobotState, goal: np.ndarray, obstacles: Callable[[], np.ndarray]
    ) -> NavigationFunction | None:
        """The function for this plan, rebuilt from `obstacles()` (asked only then: a big
        cloud's people filter costs) when stale; None without points."""
        cfg = self.config
        robot = np.array([state.x, state.y])
        nav = self.function
        stale = (
            nav is None
            or self._plans_since_build >= cfg.path_refresh
            or float(np.hypot(*(nav.goal - goal))) > cfg.path_cell
            or not nav.contains(robot)
        )
        if stale:
            points = obstacles()
            if len(points) == 0:
                self.function = None
                return None
            self.function = NavigationFunction(
                points,
                goal,
                robot,
                cell=cfg.path_cell,
                inflation=cfg.limits.radius,
                margin=cfg.path_margin,
                max_cells=cfg.path_max_cells,
                min_extent=cfg.path_min_extent,
            )
            self._plans_since_build = 0
        return self.function
