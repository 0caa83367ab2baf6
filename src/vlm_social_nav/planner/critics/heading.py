"""Heading critic: face the goal at the end of the trajectory (the textbook's to-goal cost).

C_heading = |bearing(p_T) - theta_T| / pi in [0, 1], bearing(p_T) the heading from p_T toward
the goal along the free-space path when the path critic is listed (the descent of its
navigation function; `PlanContext.goal_bearing`), else the straight line to the goal; faded
linearly to 0 when p_T is within `heading_fade` of the goal (where the bearing to the goal
stops meaning anything).
"""

from __future__ import annotations

import numpy as np

from vlm_social_nav.planner.critics.base import Critic, register_critic
from vlm_social_nav.planner.rollout import Trajectories


@register_critic("heading")
class HeadingCritic(Critic):
    weight_field = "heading_weight"

    def score(self, trajectories: Trajectories) -> np.ndarray:
        ctx = self.context
        dx = ctx.goal[0] - trajectories.x[:, -1]
        dy = ctx.goal[1] - trajectories.y[:, -1]
        bearing = ctx.end_goal_bearing()
        error = bearing - trajectories.theta[:, -1]
        cost = np.abs(np.arctan2(np.sin(error), np.cos(error))) / np.pi
        fade = ctx.config.heading_fade
        if fade > 0:
            cost *= np.minimum(np.hypot(dx, dy) / fade, 1.0)
        return cost
