"""Speed critic: prefer progress, and arrive at the goal at a speed the robot can stop from.

C_speed = |v_target - v| / max_speed in [0, ~1], with
v_target = min(max_speed, sqrt(2 * max_accel * d_goal)) (d_goal: distance to the goal now),
so the robot drives at full speed and brakes in time to stop at the goal.
"""

from __future__ import annotations

import math

import numpy as np

from vlm_social_nav.planner.critics.base import Critic, CriticConfig, register_critic, weight_field
from vlm_social_nav.planner.rollout import Trajectories


class SpeedConfig(CriticConfig):
    weight: float = weight_field(0.3)


@register_critic("speed")
class SpeedCritic(Critic):
    config_type = SpeedConfig

    def score(self, trajectories: Trajectories) -> np.ndarray:
        ctx = self.context
        limits = ctx.config.limits
        d_goal = math.hypot(ctx.goal[0] - ctx.state.x, ctx.goal[1] - ctx.state.y)
        v_target = min(limits.max_speed, math.sqrt(2.0 * limits.max_accel * d_goal))
        return np.abs(v_target - trajectories.v) / limits.max_speed
