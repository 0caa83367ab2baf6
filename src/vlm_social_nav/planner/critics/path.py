"""Path critic: progress along the free-space path to the goal (a navigation function).

C_path = (N(p_T) - N(p_0)) / (max_speed * horizon), about [-1, 1], at the rollout's end pose
p_T (an arc that swings toward a door and away again is no progress), where N is the
cost-to-go of `planner.navigation.NavigationFunction`: the length of the shortest path to the
goal around the obstacle points (inflated by the robot's radius) on a grid of `path_cell`. It is
the goal critic with the straight-line distance replaced by the path distance: equal in open
space, but in front of a wall with a door it rewards moving toward the door, and a side corridor
that ends in a dead end stops looking like progress. Its weight is the paper's alpha (eq. 1).

The navigation function is shared planning context (`PlanContext.navigation`, kept across plans
by the planner's `NavigationCache`, rebuilt every `path_refresh` plans, when the goal moves by
more than a cell or when the robot leaves the grid): this critic only reads it, as the heading
and obstacle critics do when they `follow_path`. With no free path to the goal (e.g. the door
closed at the rebuild), or with no obstacle points at all, the cost is the straight-line goal
critic's. Where nothing is in the way the navigation function is the straight distance
exactly, so the path critic then differs from the goal critic only in scoring the end pose
instead of the closest approach.
"""

from __future__ import annotations

import numpy as np

from vlm_social_nav.planner.critics.base import Critic, CriticConfig, register_critic
from vlm_social_nav.planner.critics.goal import straight_progress
from vlm_social_nav.planner.rollout import Trajectories


class PathConfig(CriticConfig):
    """Only the weight; the navigation grid's settings (`DWAConfig.path_*`) are shared."""


@register_critic("path")
class PathCritic(Critic):
    config_type = PathConfig

    def score(self, trajectories: Trajectories) -> np.ndarray:
        ctx = self.context
        nav = ctx.navigation()
        if nav is None:
            return straight_progress(trajectories, ctx)
        cfg = ctx.config
        # the end pose, not the closest approach along the rollout: an arc that swings toward
        # a door and away again (at full speed, in circles) must not count as progress
        end = nav.value(trajectories.x[:, -1], trajectories.y[:, -1])
        here = nav.value(np.array([ctx.state.x]), np.array([ctx.state.y]))[0]
        reach = cfg.limits.max_speed * cfg.steps * cfg.dt
        return (end - here) / reach
