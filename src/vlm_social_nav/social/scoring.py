"""VLM-based scoring (paper, section III-C): behaviour -> preferred action -> social cost.

Pure functions on numbers and arrays; imports only `vlm_social_nav.types`.
"""

from __future__ import annotations

import numpy as np


def social_cost(
    v: np.ndarray, w: np.ndarray, v_h: float, w_h: float, w_l: float, w_a: float
) -> np.ndarray:
    """Paper eq. 4: C_social = w_l * |v - v_h| + w_a * |w - w_h|, for arrays of candidates.

    `v`, `w` are the candidate actions [m/s], [rad/s] (any broadcastable shapes), `(v_h, w_h)`
    the preferred action, `w_l`, `w_a` the non-negative weights.
    """
    return w_l * np.abs(np.asarray(v, dtype=float) - v_h) + w_a * np.abs(
        np.asarray(w, dtype=float) - w_h
    )
