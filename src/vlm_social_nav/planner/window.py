"""The dynamic window: velocities reachable within one control period (Fox et al. 1997)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vlm_social_nav.types import RobotLimits, RobotState


@dataclass(frozen=True)
class DynamicWindow:
    """Reachable velocities for the next control period: [v_min, v_max] x [w_min, w_max]."""

    v_min: float  # [m/s]
    v_max: float  # [m/s]
    w_min: float  # [rad/s]
    w_max: float  # [rad/s]

    def contains(self, v: float, w: float, tol: float = 1e-9) -> bool:
        return (self.v_min - tol <= v <= self.v_max + tol) and (
            self.w_min - tol <= w <= self.w_max + tol
        )


def dynamic_window(state: RobotState, limits: RobotLimits, dt: float) -> DynamicWindow:
    """V_s ∩ V_d: the robot's velocity limits intersected with what the accelerations reach in dt.

    A state already outside the limits (an odometry spike) is treated as if at the nearest
    limit, so the window is never empty and never leaves the limits.
    """
    dv = limits.max_accel * dt
    dw = limits.max_yaw_accel * dt
    v_lo, v_hi = limits.min_speed, limits.max_speed
    w_lim = limits.max_yaw_rate
    return DynamicWindow(
        v_min=_clamp(state.v - dv, v_lo, v_hi),
        v_max=_clamp(state.v + dv, v_lo, v_hi),
        w_min=_clamp(state.w - dw, -w_lim, w_lim),
        w_max=_clamp(state.w + dw, -w_lim, w_lim),
    )


def _clamp(value: float, lo: float, hi: float) -> float:
    return float(min(max(value, lo), hi))


def _axis_samples(lo: float, hi: float, n: int) -> np.ndarray:
    """n evenly spaced values over [lo, hi]; the one nearest 0 snaps to 0 when 0 is inside.

    The snap keeps "stop" and "drive straight" exact candidates.
    """
    values = np.linspace(lo, hi, n) if n > 1 else np.array([0.5 * (lo + hi)])
    if lo <= 0.0 <= hi:
        values[np.argmin(np.abs(values))] = 0.0
    return values


def window_samples(
    window: DynamicWindow, v_samples: int, w_samples: int
) -> tuple[np.ndarray, np.ndarray]:
    """The grid axes: (v_samples,) linear and (w_samples,) angular velocities."""
    v = _axis_samples(window.v_min, window.v_max, v_samples)
    w = _axis_samples(window.w_min, window.w_max, w_samples)
    return v, w


def sample_window(window: DynamicWindow, v_samples: int, w_samples: int) -> np.ndarray:
    """The candidate grid, (v_samples * w_samples, 2) of [v, w], v-major."""
    v, w = window_samples(window, v_samples, w_samples)
    vv, ww = np.meshgrid(v, w, indexing="ij")
    return np.stack([vv.ravel(), ww.ravel()], axis=1)
