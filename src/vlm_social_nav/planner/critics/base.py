"""The critic protocol, its settings and its registry (the Nav2 DWB design, with numpy).

A critic scores all candidate trajectories at once: `prepare(context)` runs once per plan,
`score(trajectories)` returns one cost per candidate, `inf` where the candidate is
inadmissible. The planner sums `weight * cost` over the critics; a candidate with any infinite
cost is inadmissible whatever the weights.

Each critic owns its settings: a `CriticConfig` subclass (the uniform `weight`, DWB's `scale`,
plus the critic's own parameters with units) named by the class's `config_type`; the planner
builds every critic from `DWAConfig.critics[name]`. What several critics read (the distance
field, the navigation function, the bearing to the goal) is built lazily by `PlanContext` from
the shared planning inputs, never by one critic for another, so no critic changes what another
does, and the critics' order changes nothing but the order of the summation.

Adding a critic: one file in this package with a config class and a critic class decorated
`@register_critic("name")`, then list "name" in `DWAConfig.critics`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from pydantic import ConfigDict, Field

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.planner.clouds import distance_cap, query_reach
from vlm_social_nav.planner.distance import ObstacleField
from vlm_social_nav.planner.groups import Group, GroupConfig, detect_groups
from vlm_social_nav.planner.navigation import NavigationCache, NavigationFunction
from vlm_social_nav.planner.prediction import people_array, predict_people
from vlm_social_nav.planner.rollout import Trajectories
from vlm_social_nav.planner.window import DynamicWindow
from vlm_social_nav.registry import Registry
from vlm_social_nav.types import Advice, RobotState, TrackedPerson

if TYPE_CHECKING:
    from vlm_social_nav.planner.config import DWAConfig


def weight_field(default: float) -> Any:
    """The uniform `weight` field of a critic's config, with the critic's default."""
    return Field(
        default,
        ge=0,
        allow_inf_nan=False,
        description="weight of the critic's cost in the planner's total (Nav2 DWB's scale) [-]",
    )


class CriticConfig(FiniteModel):
    """A critic's settings. Subclass it beside the critic; unknown fields are an error."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    weight: float = weight_field(1.0)


@dataclass
class PlanContext:
    """What one planning cycle knows; critics read it in `prepare` and `score`.

    The shared pieces are built on first use and then reused by every critic in this plan:
    the distance field (`obstacle_field`), the navigation function (`navigation`, from the
    planner's `NavigationCache`, which keeps it across plans) and the bearings to the goal.
    """

    state: RobotState
    goal: np.ndarray  # (2,) world frame [m]
    obstacles: np.ndarray  # (N, 2) world frame [m]
    advice: Advice | None
    config: DWAConfig
    window: DynamicWindow
    trajectories: Trajectories
    # the planner's cache (None: a private one, for a context built outside a planner)
    navigation_cache: NavigationCache | None = None
    # the tracked people (world frame), empty when the policy tracks none
    people: tuple[TrackedPerson, ...] = ()
    # the whole cloud (people's points left out), worked out on first use (`cloud`), when
    # `obstacles` is its cut to what the distance field can see (planner.clouds); None:
    # `obstacles` is the whole cloud
    whole_cloud: Callable[[], np.ndarray] | None = None
    # what the navigation grid gets besides the cloud: with people, the standing groups'
    # walls (planner.groups.standing_group_walls); None: nothing
    navigation_walls: np.ndarray | None = None
    _field: ObstacleField | None = field(default=None, repr=False)
    _cloud: np.ndarray | None = field(default=None, repr=False)
    _navigation: NavigationFunction | None = field(default=None, repr=False)
    _navigation_known: bool = field(default=False, repr=False)
    _end_bearing: dict[bool, np.ndarray] = field(default_factory=dict, repr=False)
    _tracks: np.ndarray | None = field(default=None, repr=False)
    _centres: np.ndarray | None = field(default=None, repr=False)
    _least_gap: np.ndarray | None = field(default=None, repr=False)
    _relative: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)
    _groups: tuple[GroupConfig, tuple[Group, ...]] | None = field(default=None, repr=False)

    def people_tracks(self) -> np.ndarray:
        """(P, 5) [x, y, vx, vy, radius] of the tracked people."""
        if self._tracks is None:
            self._tracks = people_array(self.people)
        return self._tracks

    def people_centres(self) -> np.ndarray:
        """(P, T, 2) the people's centres predicted at the rollout's times t = dt ... T dt
        (`DWAConfig.prediction`), held after `prediction_horizon`, computed once per plan."""
        if self._centres is None:
            times = self.trajectories.dt * np.arange(1, self.trajectories.steps + 1)
            times = np.minimum(times, self.config.prediction_horizon)  # then held there
            self._centres = predict_people(self.config.prediction, self.people, times)
        return self._centres

    def people_least_gap(self) -> np.ndarray:
        """(P,) a lower bound of the gap [m] between the robot's footprint and each person's
        predicted body over the horizon (every rollout pose lies within max |v| * horizon
        of the start), so the critics skip the people out of their reach."""
        if self._least_gap is None:
            centres = self.people_centres()
            reach = float(np.max(np.abs(self.trajectories.v))) * self.trajectories.dt
            reach *= self.trajectories.steps
            distance = np.hypot(centres[..., 0] - self.state.x, centres[..., 1] - self.state.y)
            least = distance.min(axis=1) - reach - self.people_tracks()[:, 4]
            self._least_gap = least - self.config.limits.radius
        return self._least_gap

    def relative_rollout(self) -> tuple[np.ndarray, np.ndarray]:
        """The rollout's (x, y) relative to the robot's position, float32, (K, T) each:
        compact and exact enough (about 1e-6 m) for distances to people."""
        if self._relative is None:
            x = (self.trajectories.x - self.state.x).astype(np.float32, order="K")
            y = (self.trajectories.y - self.state.y).astype(np.float32, order="K")
            self._relative = (x, y)
        return self._relative

    def groups(self, config: GroupConfig) -> tuple[Group, ...]:
        """The groups among the people (planner.groups), detected once per plan."""
        if self._groups is None or self._groups[0] != config:
            self._groups = (config, detect_groups(self.people, config))
        return self._groups[1]

    def navigation(self) -> NavigationFunction | None:
        """The free-space cost-to-go to the goal, or None when there is no free path to follow
        (no obstacle points, or the goal cut off at the last rebuild): then the straight line."""
        if not self._navigation_known:
            if self.navigation_cache is None:
                self.navigation_cache = NavigationCache(self.config)
                self.navigation_cache.next_plan(
                    self.has_obstacles() or self.navigation_walls is not None
                )
            self._navigation = self.navigation_cache.get(
                self.state, self.goal, self.navigation_points
            )
            self._navigation_known = True
        nav = self._navigation
        return nav if nav is not None and nav.reachable else None

    def end_goal_bearing(self, follow_path: bool) -> np.ndarray:
        """(K,) `goal_bearing` at the trajectories' end poses, computed once per plan."""
        if follow_path not in self._end_bearing:
            x, y = self.trajectories.x[:, -1], self.trajectories.y[:, -1]
            self._end_bearing[follow_path] = self.goal_bearing(x, y, follow_path)
        return self._end_bearing[follow_path]

    def goal_bearing(self, x: np.ndarray, y: np.ndarray, follow_path: bool) -> np.ndarray:
        """Heading [rad] from (x, y) toward the goal: along the free-space path when
        `follow_path` and there is one (`navigation`), else the straight line."""
        nav = self.navigation() if follow_path else None
        if nav is not None:
            return nav.descent_bearing(x, y)
        return np.arctan2(self.goal[1] - y, self.goal[0] - x)

    def cloud(self) -> np.ndarray:
        """The whole cloud, people's own points left out (`obstacles` unless it is a cut)."""
        if self.whole_cloud is None:
            return self.obstacles
        if self._cloud is None:
            self._cloud = self.whole_cloud()
        return self._cloud

    def has_obstacles(self) -> bool:
        """True when the cloud has points, near the robot or not."""
        return len(self.obstacles) > 0 or len(self.cloud()) > 0

    def navigation_points(self) -> np.ndarray:
        """What the navigation grid is built from: the whole cloud and `navigation_walls`."""
        if self.navigation_walls is None:
            return self.cloud()
        return np.concatenate([self.cloud(), self.navigation_walls])

    def obstacle_field(self, x: np.ndarray, y: np.ndarray) -> ObstacleField:
        """The distance field, built on first use to cover the queries (x, y), then shared.

        Later queries outside that box still get exact answers (from the tree). With a cut
        cloud (`whole_cloud`), exact for queries within `clouds.query_reach` of the robot,
        where the planner's own queries lie; a box reaching beyond gets the whole cloud.
        """
        if self._field is None:
            cfg = self.config
            points = self.obstacles
            if self.whole_cloud is not None:
                reach = query_reach(cfg, self.trajectories.v)
                off_x = np.abs(np.asarray(x, dtype=float) - self.state.x).max()
                off_y = np.abs(np.asarray(y, dtype=float) - self.state.y).max()
                if max(off_x, off_y) > reach:
                    points = self.cloud()
            self._field = ObstacleField.covering(
                points, x, y, cap=distance_cap(cfg), resolution=cfg.grid_resolution
            )
        return self._field


class Critic:
    """Base class: a named cost over trajectories. Subclasses override `score` and name
    their settings class in `config_type`."""

    name: ClassVar[str] = ""
    config_type: ClassVar[type[CriticConfig]] = CriticConfig

    def __init__(self, config: CriticConfig | None = None) -> None:
        self.config = config if config is not None else self.config_type()
        self.weight = self.config.weight
        self.context: PlanContext | None = None

    def prepare(self, context: PlanContext) -> None:
        """Once per plan, before `score`."""
        self.context = context

    def reset(self) -> None:
        """Forget what earlier plans left behind (a new episode); stateless critics: nothing."""

    def score(self, trajectories: Trajectories) -> np.ndarray:
        """(K,) costs, about [0, 1], inf where inadmissible."""
        raise NotImplementedError


CRITICS: Registry[type[Critic]] = Registry("critic", package="vlm_social_nav.planner.critics")


def register_critic(name: str) -> Callable[[type[Critic]], type[Critic]]:
    """Class decorator: make the critic available under `name` in `DWAConfig.critics`.

    A name taken by another class is an error (`Registry`), and so is a critic whose
    `config_type` is not a `CriticConfig`.
    """

    def decorate(cls: type[Critic]) -> type[Critic]:
        settings = getattr(cls, "config_type", None)
        if not (isinstance(settings, type) and issubclass(settings, CriticConfig)):
            raise TypeError(f"critic {name!r}: config_type must be a CriticConfig subclass")
        CRITICS.add(name, cls)
        cls.name = name
        return cls

    return decorate
