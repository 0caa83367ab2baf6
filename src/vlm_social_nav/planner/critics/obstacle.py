"""Obstacle critic (C_obst, paper eq. 1): clearance of the footprint along the candidate's path.

The path scored is the candidate's rollout over the horizon, continued straight along its end
heading until it is `lookahead_length` long (the continuation of a fast candidate is empty),
but never farther than the goal, where the robot will stop.
Like Fox et al.'s dist(v, w) this looks as far whatever the speed, so creeping slowly toward
an obstacle, or turning on the spot, never looks cheaper than turning away from it.

clearance_j = distance(p_j, nearest point) - radius - safety_margin - step_j / 2   [m]
    (step_j: path length between samples; the path between two samples stays within
    step / 2 of one of them, so a positive clearance holds for the continuous path)
C_obst = clip(1 - min_j clearance_j / obstacle_influence, 0, 1)

Inadmissible (inf):
- colliding: a sample of the horizon's rollout has clearance_j < 0;
- braking (classic DWA admissibility, `braking_check`): the distance needed to stop, one
  control period at v then full braking, |v| dt + v^2 / (2 max_accel), exceeds the free path
  length (up to the first colliding sample, the straight continuation included). With the
  default horizon the stop always fits inside the rollout, so this binds only for short
  horizons or strong robots; there the straight continuation stands in for the arc.
"""

from __future__ import annotations

import numpy as np

from vlm_social_nav.planner.critics.base import Critic, register_critic
from vlm_social_nav.planner.distance import ObstacleField
from vlm_social_nav.planner.rollout import Trajectories


@register_critic("obstacle")
class ObstacleCritic(Critic):
    weight_field = "beta"

    def __init__(self, weight: float) -> None:
        super().__init__(weight)
        self.clearance = np.zeros(0)  # (K,) min clearance along the last scored paths [m]

    def score(self, trajectories: Trajectories) -> np.ndarray:
        ctx = self.context
        cfg = ctx.config
        steps, extra = trajectories.steps, cfg.lookahead_samples
        speed = np.abs(trajectories.v)
        step = speed * cfg.dt  # (K,) path length between rollout samples [m]
        horizon_length = step * steps
        # never look past the goal: the robot stops there
        to_goal = np.hypot(ctx.goal[0] - trajectories.x[:, -1], ctx.goal[1] - trajectories.y[:, -1])
        continuation = np.clip(cfg.lookahead_length - horizon_length, 0.0, to_goal)  # (K,) [m]
        step_c = continuation / extra

        # samples: the rollout (K, T) and its straight continuation (K, extra)
        s = step_c[:, None] * np.arange(1, extra + 1)
        heading = trajectories.theta[:, -1:]
        x_c = trajectories.x[:, -1:] + s * np.cos(heading)
        y_c = trajectories.y[:, -1:] + s * np.sin(heading)
        field = ctx.obstacle_field(
            np.array([trajectories.x.min(), trajectories.x.max(), x_c.min(), x_c.max()]),
            np.array([trajectories.y.min(), trajectories.y.max(), y_c.min(), y_c.max()]),
        )
        base = cfg.limits.radius + cfg.safety_margin
        threshold = base + 0.5 * step  # (K,) collision threshold of each rollout sample [m]
        # clearances, within field.error of the truth until `_colliding` makes them exact
        clearance = field.distance_xy(trajectories.x, trajectories.y, in_box=True)
        clearance -= threshold[:, None]
        clearance_c = field.distance_xy(x_c, y_c, in_box=True)
        clearance_c -= (base + 0.5 * step_c)[:, None]
        inadmissible = _colliding(clearance, trajectories.x, trajectories.y, threshold, field)
        self.clearance = np.minimum(clearance.min(axis=1), clearance_c.min(axis=1))
        cost = np.clip(1.0 - self.clearance / cfg.obstacle_influence, 0.0, 1.0)

        if cfg.braking_check:
            # Within the rollout the collision veto already implies the braking rule; only
            # a stop longer than the rollout needs the continuation.
            stop_distance = step + speed**2 / (2.0 * cfg.limits.max_accel)
            long_stop = np.flatnonzero(stop_distance > horizon_length + 1e-12)
            if len(long_stop):
                free = _free_length(clearance[long_stop], step[long_stop], step_c[long_stop], steps)
                inadmissible[long_stop] |= stop_distance[long_stop] > free
        return np.where(inadmissible, np.inf, cost)


def _free_length(
    clearance: np.ndarray, step: np.ndarray, step_c: np.ndarray, steps: int
) -> np.ndarray:
    """(k,) path length before the first sample with clearance < 0 (inf if none) [m].

    Sample j < steps lies at (j + 1) * step on the rollout, sample j >= steps at
    steps * step + (j - steps + 1) * step_c on the continuation.
    """
    hit = clearance < 0.0  # exact on the rollout, within field.error on the continuation
    first = np.argmax(hit, axis=1)
    on_rollout = first < steps
    before = np.where(on_rollout, first * step, steps * step + (first - steps) * step_c)
    return np.where(hit.any(axis=1), before, np.inf)


def _colliding(
    clearance: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    threshold: np.ndarray,
    field: ObstacleField,
) -> np.ndarray:
    """(K,) True where a rollout sample has a negative exact clearance.

    The grid decides where it can; the tree answers only the undecided samples of candidates
    that are not surely colliding already. Refined clearances are written back in place.
    """
    sure = np.any(clearance < -field.error, axis=1)
    undecided = clearance <= field.error
    undecided &= clearance >= -field.error
    undecided[sure] = False
    colliding = sure
    if np.any(undecided):
        rows, cols = np.nonzero(undecided)
        exact = field.exact_xy(x[rows, cols], y[rows, cols]) - threshold[rows]
        clearance[rows, cols] = exact
        colliding[rows[exact < 0.0]] = True
    return colliding
