"""The critic protocol and registry (the Nav2 DWB design, with numpy).

A critic scores all candidate trajectories at once: `prepare(context)` runs once per plan
(build what is shared), `score(trajectories)` returns one cost per candidate, `inf` where the
candidate is inadmissible. The planner sums `weight * cost` over the critics; a candidate with
any infinite cost is inadmissible whatever the weights.

Adding a critic: one file in this package with a class decorated `@register_critic("name")`,
then list "name" in `DWAConfig.critics` (and give its weight in `DWAConfig.extra_weights`
unless the class names a DWAConfig field in `weight_field`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from vlm_social_nav.planner.config import DWAConfig
from vlm_social_nav.planner.distance import ObstacleField
from vlm_social_nav.planner.navigation import NavigationFunction
from vlm_social_nav.planner.rollout import Trajectories
from vlm_social_nav.planner.window import DynamicWindow
from vlm_social_nav.types import Advice, RobotState


@dataclass
class PlanContext:
    """What one planning cycle knows; critics read it in `prepare`."""

    state: RobotState
    goal: np.ndarray  # (2,) world frame [m]
    obstacles: np.ndarray  # (N, 2) world frame [m]
    advice: Advice | None
    config: DWAConfig
    window: DynamicWindow
    trajectories: Trajectories
    _field: ObstacleField | None = field(default=None, repr=False)
    # set by the path critic in `prepare`: the free-space cost-to-go to the goal (None: none)
    navigation: NavigationFunction | None = field(default=None, repr=False)

    _end_bearing: np.ndarray | None = field(default=None, repr=False)

    def end_goal_bearing(self) -> np.ndarray:
        """(K,) `goal_bearing` at the trajectories' end poses, computed once per plan."""
        if self._end_bearing is None:
            x, y = self.trajectories.x[:, -1], self.trajectories.y[:, -1]
            self._end_bearing = self.goal_bearing(x, y)
        return self._end_bearing

    def goal_bearing(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Heading [rad] from (x, y) toward the goal: along the free-space path when the path
        critic has a navigation function with a path to the goal, else the straight line."""
        if self.navigation is not None and self.navigation.reachable:
            return self.navigation.descent_bearing(x, y)
        return np.arctan2(self.goal[1] - y, self.goal[0] - x)

    def obstacle_field(self, x: np.ndarray, y: np.ndarray) -> ObstacleField:
        """The distance field, built on first use to cover the queries (x, y), then shared.

        Later queries outside that box still get exact answers (from the tree).
        """
        if self._field is None:
            cfg = self.config
            self._field = ObstacleField.covering(
                self.obstacles,
                x,
                y,
                cap=cfg.limits.radius + cfg.obstacle_influence + cfg.safety_margin,
                resolution=cfg.grid_resolution,
            )
        return self._field


class Critic:
    """Base class: a named cost over trajectories. Subclasses override `score`."""

    name: ClassVar[str] = ""
    weight_field: ClassVar[str | None] = None  # the DWAConfig field holding the weight

    def __init__(self, weight: float) -> None:
        self.weight = weight
        self.context: PlanContext | None = None

    def prepare(self, context: PlanContext) -> None:
        """Once per plan, before `score`."""
        self.context = context

    def reset(self) -> None:
        """Forget what earlier plans left behind (a new episode); stateless critics: nothing."""

    def score(self, trajectories: Trajectories) -> np.ndarray:
        """(K,) costs, about [0, 1], inf where inadmissible."""
        raise NotImplementedError


CRITICS: dict[str, type[Critic]] = {}


def register_critic(name: str) -> Callable[[type[Critic]], type[Critic]]:
    """Class decorator: make the critic available under `name` in `DWAConfig.critics`."""

    def decorate(cls: type[Critic]) -> type[Critic]:
        cls.name = name
        CRITICS[name] = cls
        return cls

    return decorate


def make_critic(name: str, config: DWAConfig) -> Critic:
    """Build the critic `name` with its weight read from `config`."""
    if name not in CRITICS:
        raise ValueError(
            f"DWAConfig.critics: unknown critic {name!r}; registered: {sorted(CRITICS)}"
        )
    cls = CRITICS[name]
    if cls.weight_field is not None:
        weight = float(getattr(config, cls.weight_field))
    else:
        weight = float(config.extra_weights.get(name, 1.0))
    return cls(weight)
