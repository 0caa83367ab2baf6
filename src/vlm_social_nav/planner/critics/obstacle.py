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

        # samples: the rollout (K, T), then the straight continuation (K, extra)
        s = step_c[:, None] * np.arange(1, extra + 1)
        heading = trajectories.theta[:, -1:]
        x = np.concatenate([trajectories.x, trajectories.x[:, -1:] + s * np.cos(heading)], axis=1)
        y = np.concatenate([trajectories.y, trajectories.y[:, -1:] + s * np.sin(heading)], axis=1)
        spacing = np.concatenate(
            [np.repeat(step[:, None], steps, axis=1), np.repeat(step_c[:, None], extra, axis=1)],
            axis=1,
        )
        distance = ctx.obstacle_field.distance_xy(x, y)
        clearance = distance - (cfg.limits.radius + cfg.safety_margin) - 0.5 * spacing
        self.clearance = clearance.min(axis=1)
        cost = np.clip(1.0 - self.clearance / cfg.obstacle_influence, 0.0, 1.0)

        hit = clearance < 0.0
        inadmissible = np.any(hit[:, :steps], axis=1)
        if cfg.braking_check:
            stop_distance = step + speed**2 / (2.0 * cfg.limits.max_accel)
            length = np.cumsum(spacing, axis=1)  # path length at each sample [m]
            first = np.argmax(hit, axis=1)
            rows = np.arange(len(hit))
            free = np.where(hit.any(axis=1), length[rows, first] - spacing[rows, first], np.inf)
            inadmissible |= stop_distance > free
        return np.where(inadmissible, np.inf, cost)
