"""Nearest-obstacle distances for many query points: a local distance grid, exact where it matters.

Three ways were measured for 360 obstacle points and the 21 x 41 x 25 rollout poses of the
default configuration (numbers in docs/planner.md): brute force (every pose against every
point), scipy's cKDTree, and a Euclidean distance transform of a local occupancy grid. The
grid is about 20 times faster than the tree, but approximate: a grid value g and the true
distance d differ by at most h*sqrt(2) (h = cell size; the query and the obstacle point each
snap to their cell centre). `ObstacleField` therefore answers from the grid and asks the tree
only for the few queries whose grid value is within that error of the collision threshold, so
every collision decision is exact.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree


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
    """Distances to the nearest obstacle point around `center`, capped at `cap`.

    Answers are exact below `exact_below` and within `error` (= h*sqrt(2)) above it. Queries
    farther than `reach` from the centre (infinity norm) fall back to the exact tree.
    """

    def __init__(
        self,
        points: np.ndarray,
        center: tuple[float, float],
        reach: float,
        cap: float,
        resolution: float,
        exact_below: float,
    ) -> None:
        self.points = points
        self.center = np.asarray(center, dtype=float)
        self.reach = reach
        self.cap = cap
        self.resolution = resolution
        self.exact_below = exact_below
        self.error = resolution * math.sqrt(2.0)
        self._tree: cKDTree | None = None
        self.exact_queries = 0  # how many queries went to the tree (for benchmarks)

        half = reach + cap + resolution
        self.origin = self.center - half
        self.cells = int(math.ceil(2.0 * half / resolution)) + 1
        # the queries the grid answers: within `reach` of the centre, in cell units
        self.inner_lo = (half - reach) / resolution
        self.inner_hi = (half + reach) / resolution
        self.grid = self._distance_grid()

    def _distance_grid(self) -> np.ndarray | None:
        """EDT of the occupancy grid [m], capped, flattened; None when no point lies inside it."""
        if len(self.points) == 0:
            return None
        ij = np.floor((self.points - self.origin) / self.resolution).astype(np.int64)
        inside = np.all((ij >= 0) & (ij < self.cells), axis=1)
        if not np.any(inside):
            return None
        free = np.ones((self.cells, self.cells), dtype=bool)
        free[ij[inside, 0], ij[inside, 1]] = False
        edt = ndimage.distance_transform_edt(free, sampling=self.resolution)
        return np.minimum(edt, self.cap).ravel()

    def _exact(self, queries: np.ndarray) -> np.ndarray:
        self.exact_queries += len(queries)
        if len(self.points) == 0:
            return np.full(len(queries), self.cap)
        if self._tree is None:
            self._tree = cKDTree(self.points)
        distance, _ = self._tree.query(queries, distance_upper_bound=self.cap)
        return np.minimum(distance, self.cap)

    def distance(self, queries: np.ndarray) -> np.ndarray:
        """Distance [m] from each query (..., 2) to the nearest obstacle point, capped at cap."""
        return self.distance_xy(queries[..., 0], queries[..., 1])

    def distance_xy(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """`distance` for queries given as two same-shaped coordinate arrays [m]."""
        shape = np.shape(x)
        x = np.ravel(x)
        y = np.ravel(y)
        if len(self.points) == 0:
            return np.full(shape, self.cap)
        inv = 1.0 / self.resolution
        u = (x - self.origin[0]) * inv
        w = (y - self.origin[1]) * inv
        lo, hi = self.inner_lo, self.inner_hi
        all_inner = u.min() >= lo and u.max() < hi and w.min() >= lo and w.max() < hi
        inner = None if all_inner else (u >= lo) & (u < hi) & (w >= lo) & (w < hi)
        if self.grid is None:
            out = np.full(len(x), self.cap)
        elif inner is None:
            out = self.grid[u.astype(np.intp) * self.cells + w.astype(np.intp)]
        else:
            out = np.full(len(x), self.cap)
            out[inner] = self.grid[u[inner].astype(np.intp) * self.cells + w[inner].astype(np.intp)]
        refine = out < self.exact_below + self.error
        if inner is not None:
            refine |= ~inner
        if np.any(refine):
            out[refine] = self._exact(np.stack([x[refine], y[refine]], axis=1))
        return out.reshape(shape)
