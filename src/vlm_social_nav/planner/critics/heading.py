"""Heading critic: face the goal at the end of the trajectory (the textbook's to-goal cost).

C_heading = |bearing(p_T) - theta_T| / pi in [0, 1], bearing(p_T) the heading from p_T toward
the goal: along the free-space path when `follow_path` and there is one (the descent of the
navigation function; `PlanContext.goal_bearing`), else the straight line to the goal; faded
linearly to 0 when p_T is within `fade` of the goal (where the bearing to the goal stops
meaning anything).
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from vlm_social_nav.planner.critics.base import Critic, CriticConfig, register_critic, weight_field
from vlm_social_nav.planner.rollout import Trajectories


class HeadingConfig(CriticConfig):
    weight: float = weight_field(0.3)
    fade: float = Field(
        0.3, ge=0, description="within this distance of the goal the heading cost fades out [m]"
    )
    follow_path: bool = Field(
        True,
        description="face along the free-space path to the goal (the navigation function), "
        "else along the straight line; whether or not the path critic is listed",
    )


@register_critic("heading")
class HeadingCritic(Critic):
    config_type = HeadingConfig
    config: HeadingConfig

    def score(self, trajectories: Trajectories) -> np.ndarray:
        ctx = self.context
        dx = ctx.goal[0] - trajectories.x[:, -1]
        dy = ctx.goal[1] - trajectories.y[:, -1]
        bearing = ctx.end_goal_bearing(self.config.follow_path)
        error = bearing - trajectories.theta[:, -1]
        cost = np.abs(np.arctan2(np.sin(error), np.cos(error))) / np.pi
        fade = self.config.fade
        if fade > 0:
            cost *= np.minimum(np.hypot(dx, dy) / fade, 1.0)
        return cost
