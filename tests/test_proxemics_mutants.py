"""The proxemics critic's helpers, by hand: the grid detection, the row interpolation and the
segment distance (make mutants MODULE=planner/critics/proxemics.py)."""

from __future__ import annotations

import numpy as np

from vlm_social_nav.planner.critics.proxemics import (
    _grid_levels,
    _interpolate_rows,
    _segment_distance,
)


def grid(vs, ws) -> np.ndarray:
    return np.array([(v, w) for v in vs for w in ws], dtype=float)


def test_grid_levels_of_a_v_major_grid() -> None:
    levels, n_w = _grid_levels(grid([0.0, 0.25, 0.5], [-1.0, 0.0, 1.0]))
    assert levels.tolist() == [0.0, 0.25, 0.5] and n_w == 3
    levels, n_w = _grid_levels(grid([0.5], [-1.0, 0.0, 1.0]))  # one level
    assert levels.tolist() == [0.5] and n_w == 3
    levels, n_w = _grid_levels(grid([0.0, 0.5], [0.25]))  # one w per level
    assert levels.tolist() == [0.0, 0.5] and n_w == 1


def test_not_a_grid_is_none() -> None:
    assert _grid_levels(grid([0.5, 0.0], [-1.0, 1.0])) is None  # v decreasing
    assert _grid_levels(grid([0.0, 0.5, 0.0], [-1.0, 1.0])) is None  # a level twice
    assert _grid_levels(grid([0.0, 0.5, 0.5], [-1.0, 1.0])) is None  # not strictly increasing
    # the w column differs between levels
    assert _grid_levels(np.array([[0.0, -1.0], [0.0, 1.0], [0.5, -1.0], [0.5, 0.5]])) is None
    # v varies inside a row: rows of 2 by the first change, but the 2nd row is (0.5, 0.75)
    assert _grid_levels(np.array([[0.0, 0.0], [0.0, 1.0], [0.5, 0.0], [0.75, 1.0]])) is None
    # 5 candidates, rows of 2: not a whole grid
    assert _grid_levels(np.array([[0.0, 0], [0.0, 1], [0.5, 0], [0.5, 1], [1.0, 0]])) is None


def test_interpolate_rows_linear_between_known_levels() -> None:
    values = np.array([[0.0, 10.0], [1.0, 20.0], [3.0, 40.0]])  # known at v = 0, 1, 2
    at = np.array([0.0, 1.0, 2.0])
    out = _interpolate_rows(values, at, np.array([0.0, 0.5, 1.0, 1.5, 2.0]))
    # exact at 0, 1, 2; halfway: (0 + 1) / 2, (10 + 20) / 2; (1 + 3) / 2, (20 + 40) / 2
    np.testing.assert_allclose(out, [0, 10, 0.5, 15, 1, 20, 2, 30, 3, 40])


def test_segment_distance_by_hand() -> None:
    a = np.array([[1.0, 1.0]])
    b = np.array([[3.0, 1.0]])  # a segment along y = 1 from x = 1 to 3
    x = np.array([[2.0], [0.0], [5.0], [2.0]])
    y = np.array([[2.0], [1.0], [1.0], [1.0]])
    # above its middle: 1; before a: 1; past b: 2; on it: 0
    np.testing.assert_allclose(_segment_distance(x, y, a, b), [[1.0], [1.0], [2.0], [0.0]])
    short = np.array([[1.0, 1.0]])  # a and b the same point: the distance to it
    np.testing.assert_allclose(
        _segment_distance(np.array([[4.0]]), np.array([[5.0]]), a, short), [[5.0]]
    )
