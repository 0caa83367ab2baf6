"""Goal critic (C_goal, paper eq. 1): progress toward the goal along the trajectory.

C_goal = (min_t |p_t - g| - |p_0 - g|) / (max_speed * horizon), about [-1, 1]: the closest
approach to the goal, relative to where the robot is now, normalised by the farthest the robot
can travel in the horizon. The closest approach (not the end point) lets a trajectory that
passes through the goal win instead of one that circles near it. Its weight is the paper's
alpha (eq. 1; `DWAConfig(alpha=...)` sets it).
"""

from __future__ import annotations

import numpy as np

from vlm_social_nav.planner.critics.base import Critic, CriticConfig, PlanContext, register_critic
from vlm_social_nav.planner.rollout import Trajectories


def straight_progress(trajectories: Trajectories, context: PlanContext) -> np.ndarray:
    """(K,) C_goal with the straight-line distance (see the module docstring)."""
    gx, gy = context.goal
    # in place: fewer large temporaries (their allocation costs as much as the arithmetic)
    dx = trajectories.x - gx
    dx *= dx
    dy = trajectories.y - gy
    dy *= dy
    dx += dy
    closest = np.sqrt(dx.min(axis=1))  # (K,)
    d0 = np.hypot(context.state.x - gx, context.state.y - gy)
    reach = context.config.limits.max_speed * context.config.steps * context.config.dt
    return (closest - d0) / reach


class GoalConfig(CriticConfig):
    """Only the weight."""


@register_critic("goal")
class GoalCritic(Critic):
    config_type = GoalConfig

    def score(self, trajectories: Trajectories) -> np.ndarray:
        return straight_progress(trajectories, self.context)
