"""scan_clusters' helpers against brute-force references: the leg pairs and the beam angles."""

from __future__ import annotations

import math
from itertools import combinations

import numpy as np
import pytest

from vlm_social_nav.perception.scan_clusters import (
    PAIRS_BY_MATRIX,
    beam_directions,
    near_pairs,
    scan_points,
)


def brute_pairs(centroid: np.ndarray, distance: float) -> set[tuple[int, int]]:
    """Every pair i < j tested one by one, in plain Python floats."""
    out = set()
    for i, j in combinations(range(len(centroid)), 2):
        dx = float(centroid[i, 0]) - float(centroid[j, 0])
        dy = float(centroid[i, 1]) - float(centroid[j, 1])
        if dx * dx + dy * dy < distance * distance:
            out.add((i, j))
    return out


SIZES = [0, 1, 2, PAIRS_BY_MATRIX - 1, PAIRS_BY_MATRIX, PAIRS_BY_MATRIX + 1, 150]


@pytest.mark.parametrize("n", SIZES)
def test_near_pairs_are_the_brute_force_pairs_by_matrix_and_by_tree(n):
    rng = np.random.default_rng(n)
    # dense enough that about a tenth of the pairs are near (and a few exactly at the distance)
    centroid = rng.uniform(0.0, 0.3 * math.sqrt(max(n, 1)), (n, 2))
    centroid[1::7] = centroid[0::7][: len(centroid[1::7])] + np.array([0.45, 0.0])  # about 0.45
    i, j = near_pairs(centroid, 0.45)
    got = set(zip(i.tolist(), j.tolist(), strict=True))
    assert len(got) == len(i)  # no pair twice
    assert all(a < b for a, b in got)
    assert got == brute_pairs(centroid, 0.45)
    if n >= 14:
        assert got  # the scenes are not empty of pairs


@pytest.mark.parametrize("far", [0, PAIRS_BY_MATRIX])  # by matrix, by tree
def test_near_pairs_at_exactly_the_distance_are_not_near(far):
    # 0-1 exactly 0.5 m apart, 0-2 0.49 m, 1-2 0.70 m; `far` more points 10 m apart from all
    near = np.array([[0.0, 0.0], [0.5, 0.0], [0.0, 0.49]])
    centroid = np.concatenate([near, 10.0 * (1 + np.arange(far))[:, None] * np.ones((1, 2))])
    i, j = near_pairs(centroid, 0.5)
    assert set(zip(i.tolist(), j.tolist(), strict=True)) == {(0, 2)}


def test_beam_directions_are_the_cos_and_sin_of_each_beam_and_read_only():
    cos, sin = beam_directions(-math.pi, 2 * math.pi / 360, 360)
    for k in (0, 1, 90, 180, 359):
        angle = -math.pi + 2 * math.pi / 360 * k
        assert cos[k] == pytest.approx(math.cos(angle), abs=1e-15)
        assert sin[k] == pytest.approx(math.sin(angle), abs=1e-15)
    assert not cos.flags.writeable and not sin.flags.writeable
    assert beam_directions(-math.pi, 2 * math.pi / 360, 360)[0] is cos  # worked out once
    assert len(beam_directions(0.0, 0.01, 7)[0]) == 7


def test_scan_points_are_each_hit_beam_in_the_sensor_frame():
    ranges = np.array([1.0, np.inf, 2.0, 0.0, np.nan, 3.0, 40.0])
    points, index = scan_points(ranges, 0.5, 0.25, 30.0)
    assert index.tolist() == [0, 2, 5]  # inf, 0, NaN and beyond range_max are dropped
    for (x, y), k in zip(points, index, strict=True):
        angle = 0.5 + 0.25 * k
        assert x == pytest.approx(ranges[k] * math.cos(angle), abs=1e-12)
        assert y == pytest.approx(ranges[k] * math.sin(angle), abs=1e-12)
    empty, none = scan_points(np.full(5, np.inf), 0.0, 0.1, 30.0)
    assert empty.shape == (0, 2) and none.shape == (0,)
