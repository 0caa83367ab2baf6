"""Path critic: progress along the free-space path to the goal (a navigation function).

C_path = (N(p_T) - N(p_0)) / (max_speed * horizon), about [-1, 1], at the rollout's end pose
p_T (an arc that swings toward a door and away again is no progress), where N is the
cost-to-go of `planner.navigation.NavigationFunction`: the length of the shortest path to the
goal around the obstacle points (inflated by the robot's radius) on a grid of `path_cell`. It is
the goal critic with the straight-line distance replaced by the path distance: equal in open
space, but in front of a wall with a door it rewards moving toward the door, and a side corridor
that ends in a dead end stops looking like progress.

The grid is the expensive part, so it is rebuilt only every `path_refresh` plans, when the goal
moves by more than a cell or when the robot leaves the grid; in between the lidar points of the
last build stand for the static surroundings (the obstacle critic, which sees every scan, keeps
the robot safe). With no free path to the goal (e.g. the door closed at the rebuild), or with
no obstacle points at all, the cost is the straight-line goal critic's, and the heading and
obstacle critics aim straight at the goal. Where nothing is in the way the navigation
function is the straight distance exactly, so the path critic then differs from the goal critic
only in scoring the end pose instead of the closest approach.
"""

from __future__ import annotations

import numpy as np

from vlm_social_nav.planner.critics.base import Critic, PlanContext, register_critic
from vlm_social_nav.planner.critics.goal import straight_progress
from vlm_social_nav.planner.navigation import NavigationFunction
from vlm_social_nav.planner.rollout import Trajectories


@register_critic("path")
class PathCritic(Critic):
    weight_field = "alpha"  # it is C_goal of eq. 1, measured along free space

    def __init__(self, weight: float) -> None:
        super().__init__(weight)
        self.navigation: NavigationFunction | None = None
        self._plans_since_build = 0

    def reset(self) -> None:
        self.navigation = None
        self._plans_since_build = 0

    def prepare(self, context: PlanContext) -> None:
        self.context = context
        nav = self._refresh()
        if nav is not None and nav.reachable:
            context.navigation = nav  # the heading and obstacle critics follow it too

    def _refresh(self) -> NavigationFunction | None:
        ctx = self.context
        cfg = ctx.config
        robot = np.array([ctx.state.x, ctx.state.y])
        nav = self.navigation
        stale = (
            nav is None
            or self._plans_since_build >= cfg.path_refresh
            or float(np.hypot(*(nav.goal - ctx.goal))) > cfg.path_cell
            or not nav.contains(robot)
        )
        if len(ctx.obstacles) == 0:  # nothing to go around: the straight line is the path
            self.navigation = None
            return None
        if stale:
            nav = NavigationFunction(
                ctx.obstacles,
                ctx.goal,
                robot,
                cell=cfg.path_cell,
                inflation=cfg.limits.radius,
                margin=cfg.path_margin,
                max_cells=cfg.path_max_cells,
                min_extent=cfg.path_min_extent,
            )
            self.navigation = nav
            self._plans_since_build = 0
        self._plans_since_build += 1
        return nav

    def score(self, trajectories: Trajectories) -> np.ndarray:
        ctx = self.context
        nav = ctx.navigation
        if nav is None or not nav.reachable:
            return straight_progress(trajectories, ctx)
        cfg = ctx.config
        # the end pose, not the closest approach along the rollout: an arc that swings toward
        # a door and away again (at full speed, in circles) must not count as progress
        end = nav.value(trajectories.x[:, -1], trajectories.y[:, -1])
        here = nav.value(np.array([ctx.state.x]), np.array([ctx.state.y]))[0]
        reach = cfg.limits.max_speed * cfg.steps * cfg.dt
        return (end - here) / reach
