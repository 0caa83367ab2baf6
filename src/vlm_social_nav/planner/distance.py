"""Nearest-obstacle distances for many query points: a local distance grid, exact where it matters.

Three ways were measured for 360 obstacle points and the 21 x 41 x 25 rollout poses of the
default configuration (numbers in docs/planner.md): brute force (every pose against every
point), scipy's cKDTree, and a Euclidean distance transform of a local occupancy grid. The
grid is about 20 times faster than the tree, but approximate: a grid value g and the true
distance d differ by at most h*sqrt(2) (h = cell size; the query and the obstacle point each
snap to their cell centre). The obstacle critic therefore takes the grid's answer and asks
the tree (`ObstacleField.exact_xy`) only where the grid cannot decide: a sample within that
error of the collision threshold, on a candidate not already surely colliding elsewhere. A
grid value below the threshold minus the error is a collision for sure, one above the
threshold plus the error is free for sure, so every collision decision is exact.

A big cloud (more than `LOCAL_TREE_POINTS` points) gets no tree of all its points: each exact
query batch builds one from the points in the grid cells whose centre lies within
cap + h*sqrt(2) of a query's cell centre, which holds every point within cap of a query, so
the answers are the whole tree's (a query whose cap disc leaves the grid: the points in the
square around the queries widened by cap).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from vlm_social_nav.planner.clouds import crop_square, grid_cells

LOCAL_TREE_POINTS = 4096  # above this many points, exact queries use a tree of the near ones [-]


def nearest_distance_brute(points: np.ndarray, queries: np.ndarray) -> np.ndarray:
    """Exact distance from each query (M, 2) to the nearest of `points` (N, 2); inf if N == 0."""
    if len(points) == 0:
        return np.full(len(queries), np.inf)
    dx = queries[:, 0:1] - points[:, 0]
    dy = queries[:, 1:2] - points[:, 1]
    return np.sqrt(np.min(dx * dx + dy * dy, axis=1))


def nearest_distance_kdtree(points: np.ndarray, queries: np.ndarray) -> np.ndarray:
    """Same as `nearest_distance_brute`, through scipy's cKDTree (built here)."""
    if len(points) == 0:
        return np.full(len(queries), np.inf)
    distance, _ = cKDTree(points).query(queries)
    return distance


class ObstacleField:
    """Distances to the nearest obstacle point for queries in a box, capped at `cap`.

    `distance_xy` answers from a grid over the box [lo, hi] (widened by cap), within `error`
    (= h*sqrt(2)) of the true distance; queries outside the box go to the exact tree.
    `exact_xy` always asks the tree: callers use it for the few queries whose grid answer is
    too close to a threshold to decide.
    """

    def __init__(
        self,
        points: np.ndarray,
        lo: tuple[float, float],
        hi: tuple[float, float],
        cap: float,
        resolution: float,
    ) -> None:
        self.points = points
        self.lo = np.asarray(lo, dtype=float)
        self.hi = np.asarray(hi, dtype=float)
        self.cap = cap
        self.resolution = resolution
        self.error = resolution * math.sqrt(2.0)
        self._tree: cKDTree | None = None
        self.exact_queries = 0  # how many queries went to the tree (for benchmarks)
        # the points inside the grid: their flat cells and their rows (clouds.grid_cells)
        self._by_cell: tuple[np.ndarray, np.ndarray] | None = None

        margin = cap + resolution
        self.origin = self.lo - margin
        self.shape = tuple(
            int(n) for n in np.ceil((self.hi + margin - self.origin) / resolution) + 1
        )
        # the queries the grid answers, in cell units: the box itself
        self.inner_lo = margin / resolution
        self.inner_hi = (self.hi - self.origin) / resolution
        self.grid = self._distance_grid()

    @classmethod
    def covering(
        cls, points: np.ndarray, x: np.ndarray, y: np.ndarray, cap: float, resolution: float
    ) -> ObstacleField:
        """A field whose box is the bounding box of the queries (x, y)."""
        return cls(points, (x.min(), y.min()), (x.max(), y.max()), cap, resolution)

    def _distance_grid(self) -> np.ndarray | None:
        """EDT of the occupancy grid [m], capped, flattened; None when no point lies inside it."""
        if len(self.points) == 0:
            return None
        index, cells = grid_cells(self.points, self.origin, self.resolution, self.shape)
        self._by_cell = (cells, index)
        if len(index) == 0:
            return None
        free = np.ones(self.shape, dtype=bool)
        free.ravel()[cells] = False
        edt = ndimage.distance_transform_edt(free, sampling=self.resolution)
        return np.minimum(edt, self.cap).ravel()

    def exact_xy(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Exact distance [m], capped at cap, for 1-D coordinate arrays."""
        return self.exact_batch(x, y)(np.arange(len(x)))

    def exact_point(self, x: float, y: float) -> float:
        """`exact_xy` of one point. A cloud of at most `LOCAL_TREE_POINTS` points without a
        tree yet is searched by brute force (about 10 us for 360 points, where building the
        tree costs about 0.2 ms); the distances are the tree's, bit for bit (tested)."""
        if len(self.points) == 0:
            return self.cap
        if self._tree is None and len(self.points) <= LOCAL_TREE_POINTS:
            self.exact_queries += 1
            nearest = nearest_distance_brute(self.points, np.array([[x, y]]))[0]
            return float(min(nearest, self.cap))
        return float(self.exact_xy(np.array([x]), np.array([y]))[0])

    def grid_covers(self, x: float, y: float) -> bool:
        """True when `distance_xy` answers (x, y) from the grid (it lies in the box)."""
        inv = 1.0 / self.resolution
        u = (x - self.origin[0]) * inv
        w = (y - self.origin[1]) * inv
        return bool(
            self.inner_lo <= u <= self.inner_hi[0] and self.inner_lo <= w <= self.inner_hi[1]
        )

    def exact_batch(self, x: np.ndarray, y: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
        """For the queries (x, y), 1-D: a function of an index array that returns
        `exact_xy(x[index], y[index])`, with one tree for the whole batch however often it is
        asked (a big cloud's tree of the near points is built once, from all the queries)."""
        if len(self.points) == 0 or len(x) == 0:
            tree = None
        elif len(self.points) > LOCAL_TREE_POINTS:
            near = self._points_near(x, y)
            tree = cKDTree(near) if len(near) else None
        else:
            if self._tree is None:
                self._tree = cKDTree(self.points)
            tree = self._tree

        def answer(index: np.ndarray) -> np.ndarray:
            self.exact_queries += len(index)
            if tree is None or len(index) == 0:
                return np.full(len(index), self.cap)
            queries = np.stack([x[index], y[index]], axis=1)
            distance, _ = tree.query(queries, distance_upper_bound=self.cap)
            return np.minimum(distance, self.cap)

        return answer

    def _points_near(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The points within cap of some query (x, y), and a few more: those of the cells whose
        centre lies within cap + h*sqrt(2) of a query's cell centre (a point p within cap of a
        query q has |cell centre(p) - cell centre(q)| <= |p - q| + h*sqrt(2)); when a query's
        cap disc leaves the grid (the grid's points are not all there is), those in the
        square around the queries' bounding box widened by cap."""
        h = self.resolution
        u = (x - self.origin[0]) / h
        w = (y - self.origin[1]) / h
        lo, (hi_u, hi_w) = self.cap / h, (np.array(self.shape) - self.cap / h)
        if u.min() < lo or w.min() < lo or u.max() >= hi_u or w.max() >= hi_w:
            centre = (0.5 * (x.min() + x.max()), 0.5 * (y.min() + y.max()))
            half = 0.5 * max(x.max() - x.min(), y.max() - y.min()) + self.cap
            return crop_square(self.points, centre, half * (1.0 + 1e-9) + 1e-9)
        assert self._by_cell is not None  # built with the grid
        flat_cells, index = self._by_cell
        empty = np.ones(self.shape, dtype=bool)
        empty[u.astype(np.intp), w.astype(np.intp)] = False  # the queries' cells
        reach = ndimage.distance_transform_edt(empty, sampling=h)
        near_cells = reach.ravel() <= self.cap + h * math.sqrt(2.0) + 1e-9
        return self.points[index[near_cells[flat_cells]]]

    def distance(self, queries: np.ndarray) -> np.ndarray:
        """`distance_xy` for queries (..., 2)."""
        return self.distance_xy(queries[..., 0], queries[..., 1])

    def distance_xy(self, x: np.ndarray, y: np.ndarray, in_box: bool = False) -> np.ndarray:
        """Distance [m] to the nearest obstacle point, within `error`, capped at cap.

        `in_box=True`: the caller guarantees every query lies in the box (skips the check).
        """
        shape = np.shape(x)
        if len(self.points) == 0 or (in_box and self.grid is None):
            return np.full(shape, self.cap)
        inv = 1.0 / self.resolution
        columns = self.shape[1]
        if in_box:  # in place, int32, in the queries' own memory order: fewer temporaries
            u = x - self.origin[0]
            u *= inv
            i = u.astype(np.int32)
            i *= columns
            np.subtract(y, self.origin[1], out=u)
            u *= inv
            i += u.astype(np.int32)
            return self.grid[i]
        x = np.ravel(x)
        y = np.ravel(y)
        u = (x - self.origin[0]) * inv
        w = (y - self.origin[1]) * inv
        lo, (hi_u, hi_w) = self.inner_lo, self.inner_hi
        if u.min() >= lo and u.max() <= hi_u and w.min() >= lo and w.max() <= hi_w:
            if self.grid is None:
                return np.full(shape, self.cap)
            out = self.grid[u.astype(np.intp) * columns + w.astype(np.intp)]
            return out.reshape(shape)
        inner = (u >= lo) & (u <= hi_u) & (w >= lo) & (w <= hi_w)
        out = np.full(len(x), self.cap)
        if self.grid is not None:
            out[inner] = self.grid[u[inner].astype(np.intp) * columns + w[inner].astype(np.intp)]
        outer = ~inner
        out[outer] = self.exact_xy(x[outer], y[outer])
        return out.reshape(shape)
