"""social_cost on integer candidates: the cases that tell its mutants apart
(make mutants MODULE=social/scoring.py)."""

from __future__ import annotations

import numpy as np

from vlm_social_nav.social.scoring import social_cost


def test_integer_candidates_are_read_as_reals_without_wrap_around() -> None:
    # uint8 candidates and an integer preferred action: 0 - 1 must be -1 (|.| = 1), not 255.
    v = np.array([0, 3], dtype=np.uint8)
    w = np.array([0, 1], dtype=np.uint8)
    cost = social_cost(v, w, v_h=1, w_h=2, w_l=2.0, w_a=3.0)
    # by hand: 2*|0-1| + 3*|0-2| = 8; 2*|3-1| + 3*|1-2| = 7
    np.testing.assert_array_equal(cost, [8.0, 7.0])
