"""Vectorised unicycle rollout: every candidate over the whole horizon, no Python loop.

Constant-velocity arcs separate: the heading theta_t = theta_0 + w t depends on w only, and
the position is x_t = x_0 + v dt sum_k cos(theta_k). For the v x w candidate grid the cosines
and their running sums are computed once per w sample and scaled by each v (`rollout_grid`),
which is what makes a 21 x 41 x 25 rollout cost about as much as 41 x 25 trigonometric calls.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vlm_social_nav.types import RobotState


@dataclass
class Trajectories:
    """K constant-velocity candidates rolled out over T steps of dt (world frame)."""

    candidates: np.ndarray  # (K, 2) [v, w] in [m/s], [rad/s]
    x: np.ndarray  # (K, T) [m] at t = dt, 2 dt, ..., T dt
    y: np.ndarray  # (K, T) [m]
    theta: np.ndarray  # (K, T) [rad]
    dt: float  # [s]
    _poses: np.ndarray | None = field(default=None, repr=False)

    @property
    def v(self) -> np.ndarray:
        return self.candidates[:, 0]

    @property
    def w(self) -> np.ndarray:
        return self.candidates[:, 1]

    @property
    def steps(self) -> int:
        return self.x.shape[1]

    @property
    def poses(self) -> np.ndarray:
        """(K, T, 3) [x, y, theta], built on first use (drawing, tests)."""
        if self._poses is None:
            self._poses = np.stack([self.x, self.y, self.theta], axis=2)
        return self._poses

    def __len__(self) -> int:
        return len(self.candidates)

    def subset(self, rows: np.ndarray) -> Trajectories:
        """The candidates `rows` (indices or a mask) and their rollouts."""
        return Trajectories(
            candidates=self.candidates[rows],
            x=self.x[rows],
            y=self.y[rows],
            theta=self.theta[rows],
            dt=self.dt,
        )


def rollout(state: RobotState, candidates: np.ndarray, dt: float, steps: int) -> Trajectories:
    """Integrate x' = v cos(theta), y' = v sin(theta), theta' = w for any (K, 2) candidates.

    Same discretisation as the textbook DWA (heading first, then position, per step of dt).
    """
    v = candidates[:, 0:1]  # (K, 1)
    w = candidates[:, 1:2]
    k = np.arange(1, steps + 1, dtype=float)  # (T,)
    theta = state.theta + w * (dt * k)  # (K, T)
    x = state.x + np.cumsum(v * dt * np.cos(theta), axis=1)
    y = state.y + np.cumsum(v * dt * np.sin(theta), axis=1)
    return Trajectories(candidates=candidates, x=x, y=y, theta=theta, dt=dt)


def rollout_grid(
    state: RobotState, v_values: np.ndarray, w_values: np.ndarray, dt: float, steps: int
) -> Trajectories:
    """`rollout` of the v-major grid of every v in `v_values` with every w in `w_values`."""
    n_v, n_w = len(v_values), len(w_values)
    k = np.arange(1, steps + 1, dtype=float)
    theta_w = state.theta + w_values[:, None] * (dt * k)  # (W, T)
    cos_sum = np.cumsum(np.cos(theta_w), axis=1).T  # (T, W)
    sin_sum = np.cumsum(np.sin(theta_w), axis=1).T
    scale = (v_values * dt)[None, :, None]  # (1, V, 1)
    # computed time-major, (T, V, W), and handed out transposed: (K, T) arrays in Fortran
    # order, so the critics' reductions over the horizon (min, any along axis 1) run over
    # contiguous candidate vectors (about 6x faster than over rows of 25 samples)
    x = scale * cos_sum[:, None, :]
    x += state.x
    y = scale * sin_sum[:, None, :]
    y += state.y
    x = x.reshape(steps, n_v * n_w).T
    y = y.reshape(steps, n_v * n_w).T
    theta = np.broadcast_to(theta_w.T[:, None, :], (steps, n_v, n_w)).reshape(steps, -1).T
    candidates = np.empty((n_v * n_w, 2))  # v-major: every w at the first v, then the next
    candidates[:, 0] = np.repeat(v_values, n_w)
    candidates[:, 1] = np.tile(w_values, n_v)
    return Trajectories(candidates=candidates, x=x, y=y, theta=theta, dt=dt)


def slowest(v: np.ndarray) -> np.ndarray:
    """Indices of the candidates whose speed is nearest 0: the hardest braking the window
    allows (the firm stop's, the safe stop's and the people veto's reference row)."""
    return np.flatnonzero(v == v[np.argmin(np.abs(v))])
