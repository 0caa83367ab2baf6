"""The dynamic window's sampling and its tolerance: the cases that tell its mutants apart
(make mutants MODULE=planner/window.py). Expected values by hand."""

from __future__ import annotations

import numpy as np

from vlm_social_nav.planner.window import DynamicWindow, _axis_samples


def test_one_or_two_samples() -> None:
    assert _axis_samples(0.25, 0.75, 1).tolist() == [0.5]  # the midpoint
    assert _axis_samples(0.5, 1.5, 1).tolist() == [1.0]
    assert _axis_samples(0.25, 0.75, 2).tolist() == [0.25, 0.75]  # both ends
    # a single sample snaps to 0 when 0 is inside, also at either end of the interval
    assert _axis_samples(0.0, 1.0, 1).tolist() == [0.0]
    assert _axis_samples(-1.0, 0.0, 1).tolist() == [0.0]
    assert _axis_samples(-1.0, 3.0, 1).tolist() == [0.0]  # midpoint 1.0, snapped
    np.testing.assert_array_equal(_axis_samples(-0.5, 1.0, 4), [-0.5, 0.0, 0.5, 1.0])


def test_contains_is_inclusive_within_its_tolerance_only() -> None:
    window = DynamicWindow(v_min=0.0, v_max=1.0, w_min=-1.0, w_max=1.0)
    tol = 1e-9
    # the corners and exactly the tolerance beyond each edge
    for v, w in [(0.0, -1.0), (1.0, 1.0), (0.0 - tol, 0.0), (1.0 + tol, 0.0)]:
        assert window.contains(v, w)
    assert window.contains(0.5, -1.0 - tol) and window.contains(0.5, 1.0 + tol)
    # beyond: in one axis is not enough
    for v, w in [(1.5, 0.0), (-0.5, 0.0), (0.5, 1.5), (0.5, -1.5), (5.0, 0.0), (0.5, 5.0)]:
        assert not window.contains(v, w)
    assert not window.contains(1.0 + 1e-6, 0.0)
