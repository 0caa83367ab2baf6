"""The critic plumbing of planner/critics/base.py: the weight field's contract, the decorator's
check and the PlanContext's shared pieces, as the cases that tell its mutants apart (make mutants
MODULE=planner/critics/base.py)."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from pydantic import BaseModel, ValidationError

from vlm_social_nav.planner.config import DWAConfig
from vlm_social_nav.planner.critics.base import (
    Critic,
    CriticConfig,
    PlanContext,
    register_critic,
    weight_field,
)
from vlm_social_nav.planner.groups import GroupConfig
from vlm_social_nav.planner.navigation import NavigationCache, NavigationFunction
from vlm_social_nav.planner.rollout import rollout
from vlm_social_nav.planner.window import DynamicWindow
from vlm_social_nav.types import RobotLimits, RobotState, TrackedPerson


def test_the_weight_field_default_bounds_and_description() -> None:
    class Settings(BaseModel):
        weight: float = weight_field(2.5)

    assert Settings().weight == 2.5
    assert Settings(weight=0.0).weight == 0.0 and Settings(weight=0.5).weight == 0.5
    for bad in (-0.5, math.inf, math.nan):
        with pytest.raises(ValidationError):
            Settings(weight=bad)
    field = Settings.model_fields["weight"]
    assert field.description == (
        "weight of the critic's cost in the planner's total (Nav2 DWB's scale) [-]"
    )


def test_a_critic_without_a_config_type_is_a_type_error() -> None:
    class NoSettings:
        pass

    with pytest.raises(TypeError, match="config_type must be a CriticConfig subclass"):
        register_critic("test-no-settings")(NoSettings)


# -- the PlanContext's shared pieces, by hand -------------------------------------------------


def context(people: tuple[TrackedPerson, ...]) -> PlanContext:
    """The robot at (1, 2) heading +x; candidates 0.5 and 0.25 m/s straight, 4 steps of 0.25 s;
    people predicted 0.5 s ahead and held; robot radius 0.25 m."""
    state = RobotState(1.0, 2.0, 0.0, 0.0, 0.0)
    candidates = np.array([[0.5, 0.0], [0.25, 0.0]])
    config = DWAConfig(limits=RobotLimits(radius=0.25), prediction_horizon=0.5)
    return PlanContext(
        state=state,
        goal=np.array([9.0, 2.0]),
        obstacles=np.zeros((0, 2)),
        advice=None,
        config=config,
        window=DynamicWindow(0.0, 0.5, -1.0, 1.0),
        trajectories=rollout(state, candidates, dt=0.25, steps=4),
        people=people,
    )


WALKER = TrackedPerson(1, 4.0, 2.0, -1.0, 0.0)  # radius 0.25, walking toward the robot
STANDER = TrackedPerson(2, 1.0, 6.0, 0.0, 0.0)


def test_relative_rollout_is_float32_from_the_robot() -> None:
    x, y = context(()).relative_rollout()
    assert x.dtype == np.float32 and y.dtype == np.float32
    # 0.5 m/s: 0.125 m per step; 0.25 m/s: 0.0625 m; straight along +x
    np.testing.assert_allclose(x, [[0.125, 0.25, 0.375, 0.5], [0.0625, 0.125, 0.1875, 0.25]])
    np.testing.assert_array_equal(y, np.zeros((2, 4)))


def test_people_centres_and_least_gap_by_hand() -> None:
    ctx = context((WALKER, STANDER))
    centres = ctx.people_centres()
    # times 0.25, 0.5, 0.75, 1.0 s, held from 0.5 s: x = 4 - t = 3.75, 3.5, 3.5, 3.5
    np.testing.assert_allclose(centres[0, :, 0], [3.75, 3.5, 3.5, 3.5])
    np.testing.assert_allclose(centres[1], [[1.0, 6.0]] * 4)
    # reach = 0.5 m/s * 0.25 s * 4 = 0.5 m; nearest centre 2.5 m (walker), 4.0 m (stander);
    # gap = distance - reach - person radius 0.25 - robot radius 0.25
    np.testing.assert_allclose(ctx.people_least_gap(), [1.5, 3.0])


def test_groups_follow_the_config_asked() -> None:
    pair = (TrackedPerson(1, 5.0, 2.0, 0.0, 0.0), TrackedPerson(2, 5.0, 3.0, 0.0, 0.0))
    ctx = context(pair)  # 1.0 m apart: a 0.5 m gap between the bodies
    assert [g.ids for g in ctx.groups(GroupConfig())] == [(1, 2)]
    assert ctx.groups(GroupConfig(max_gap=0.25)) == ()
    ctx = context(pair)
    assert ctx.groups(GroupConfig(max_gap=0.25)) == ()


def test_the_whole_cloud_is_read_once_and_counts_as_obstacles() -> None:
    calls = []
    whole = np.array([[5.0, 5.0], [6.0, 5.0]])

    def read() -> np.ndarray:
        calls.append(1)
        return whole

    ctx = context(())
    assert not ctx.has_obstacles()  # no cut, no cloud
    ctx.whole_cloud = read  # the cut (obstacles) is empty, the whole cloud is not
    np.testing.assert_array_equal(ctx.cloud(), whole)
    np.testing.assert_array_equal(ctx.cloud(), whole)
    assert len(calls) == 1 and ctx.has_obstacles()
    ctx.whole_cloud = lambda: whole[:1]  # one point is enough
    ctx._cloud = None
    assert ctx.has_obstacles()
    walls = np.array([[7.0, 7.0]])
    ctx.navigation_walls = walls
    np.testing.assert_array_equal(ctx.navigation_points(), [[5.0, 5.0], [7.0, 7.0]])


def test_a_critic_without_settings_gets_its_defaults() -> None:
    class Settings(CriticConfig):
        weight: float = weight_field(0.75)

    class Plain(Critic):
        config_type = Settings

    critic = Plain()
    assert critic.weight == 0.75 and critic.context is None
    assert Plain(Settings(weight=2.0)).weight == 2.0


# -- the distance field's cloud: the cut near the robot, or the whole cloud -------------------


def cut_context(
    state: RobotState, cut: np.ndarray, whole: np.ndarray
) -> tuple[PlanContext, list[int]]:
    """A context whose `obstacles` is the cut `cut` of the whole cloud `whole` (read lazily,
    each read logged in the returned list). Its query reach is 0.5 m * (1 + 1e-9) + 1e-9: the
    fastest candidate 0.5 m/s over 4 steps of 0.25 s, no obstacle critic (no continuations),
    no safe-stop probe (free_space_probe 0: the slowest rollout's 0.25 m only); its field's
    cap is radius 0.2 + influence 0.5 + safety margin 0 = 0.7 m."""
    reads: list[int] = []

    def read() -> np.ndarray:
        reads.append(1)
        return whole

    config = DWAConfig(
        limits=RobotLimits(radius=0.2),
        dt=0.25,
        horizon=1.0,
        critics={"goal": {}},
        free_space_probe=0.0,
        safety_margin=0.0,
        obstacle_influence=0.5,
    )
    candidates = np.array([[0.5, 0.0], [0.25, 0.0]])
    ctx = PlanContext(
        state=state,
        goal=np.array([state.x + 9.0, state.y]),
        obstacles=cut,
        advice=None,
        config=config,
        window=DynamicWindow(0.0, 0.5, -1.0, 1.0),
        trajectories=rollout(state, candidates, dt=config.dt, steps=config.steps),
        whole_cloud=read,
    )
    return ctx, reads


REACH = 0.5 * (1.0 + 1e-9) + 1e-9  # clouds.query_reach's slack on the 0.5 m rollout


def nearest_at_robot(ctx: PlanContext, x: np.ndarray, y: np.ndarray) -> float:
    """The distance the field built for the queries (x, y) gives at the robot's position."""
    field = ctx.obstacle_field(x, y)
    return float(field.exact_xy(np.array([ctx.state.x]), np.array([ctx.state.y]))[0])


def test_the_field_takes_the_cut_within_reach_and_the_whole_cloud_beyond() -> None:
    """Queries within the reach of the robot (in x and in y, the box's farthest corner
    measured from the robot's position) are answered from the cut, without reading the whole
    cloud; a box reaching beyond, in x or in y, gets the whole cloud."""
    state = RobotState(5.0, -3.0, 0.0)  # off the origin: the offset is x - 5, y + 3
    cut = np.array([[5.6, -3.0]])  # 0.6 m from the robot
    whole = np.array([[5.6, -3.0], [5.0, -2.6]])  # and a point 0.4 m above the robot
    within = [
        (np.array([4.8, 5.3]), np.array([-3.2, -2.9])),  # 0.2 and 0.3 m out
        (np.array([5.0, 5.0]), np.array([-3.45, -3.0])),  # 0.45 m out in y
    ]
    for x, y in within:
        ctx, reads = cut_context(state, cut, whole)
        assert nearest_at_robot(ctx, x, y) == pytest.approx(0.6, abs=1e-12)  # |5.6 - 5|
        assert reads == []
    beyond = [
        (np.array([5.0, 5.6]), np.array([-3.0, -3.0])),  # 0.6 m out in x
        (np.array([5.0, 5.0]), np.array([-3.7, -3.0])),  # 0.7 m out in y
    ]
    for x, y in beyond:
        ctx, reads = cut_context(state, cut, whole)
        assert nearest_at_robot(ctx, x, y) == pytest.approx(0.4, abs=1e-12)  # |-2.6 + 3|
        assert reads == [1]


def test_the_reach_bound_itself_is_within() -> None:
    """A box whose farthest query lies exactly `query_reach` from the robot gets the cut; one
    float step beyond gets the whole cloud (robot at the origin: the offset is the query
    itself, exactly)."""
    cut = np.array([[0.6, 0.0]])
    whole = np.array([[0.6, 0.0], [0.0, 0.4]])
    for far, expected in ((REACH, 0.6), (np.nextafter(REACH, 1.0), 0.4)):
        for x, y in ((np.array([0.0, far]), np.zeros(2)), (np.zeros(2), np.array([-far, 0.0]))):
            ctx, _ = cut_context(RobotState(0.0, 0.0, 0.0), cut, whole)
            assert nearest_at_robot(ctx, x, y) == pytest.approx(expected, abs=1e-12)


def test_a_float32_box_is_measured_from_the_robot_in_float64() -> None:
    """The box's offset from the robot is taken in float64 whatever the queries' dtype: a
    float32 query at 0.6 (0.600000024 exactly) is 0.500000024 m from a robot at 0.1, beyond the
    reach 0.5 + 1.5e-9, so the whole cloud; float32 arithmetic would round that offset to 0.5
    (float32 steps are 6e-8 there) and take the cut."""
    state = RobotState(0.1, 0.1, 0.0)
    cut = np.array([[0.8, 0.1]])  # 0.7 m from the robot
    whole = np.array([[0.8, 0.1], [0.1, 0.4]])  # and one 0.3 m from it
    assert float(np.float32(0.6)) - 0.1 > REACH  # the premise, in float64
    assert np.float32(0.6) - np.float32(0.1) <= REACH  # and the rounding that float32 would do
    boxes = [
        (np.array([0.1, 0.6], dtype=np.float32), np.array([0.1, 0.1], dtype=np.float32)),
        (np.array([0.1, 0.1], dtype=np.float32), np.array([0.1, 0.6], dtype=np.float32)),
    ]
    for x, y in boxes:
        ctx, _ = cut_context(state, cut, whole)
        # |0.4 - 0.1| = 0.3: points and robot are float64 (only the box is float32), so the
        # tree's distance is 0.3 to float64 rounding
        assert nearest_at_robot(ctx, x, y) == pytest.approx(0.3, abs=1e-12)


# -- the navigation function: the planner's cache or a private one, once per plan --------------


def room(half: float) -> np.ndarray:
    """A closed square room of side 2 * half around the origin, points 0.05 m apart."""
    side = np.linspace(-half, half, round(2 * half / 0.05) + 1)
    edge = np.full_like(side, half)
    return np.vstack(
        [
            np.column_stack([side, edge]),
            np.column_stack([side, -edge]),
            np.column_stack([edge, side]),
            np.column_stack([-edge, side]),
        ]
    )


class CountingCache(NavigationCache):
    """The planner's cache, counting the `get`s."""

    def __init__(self, config: DWAConfig) -> None:
        super().__init__(config)
        self.gets = 0

    def get(
        self, state: RobotState, goal: np.ndarray, obstacles: Callable[[], np.ndarray]
    ) -> NavigationFunction | None:
        self.gets += 1
        return super().get(state, goal, obstacles)


def nav_context(
    obstacles: np.ndarray, goal: tuple[float, float], cache: NavigationCache | None = None
) -> PlanContext:
    """The robot at the origin among `obstacles`, default settings, one straight candidate."""
    state = RobotState(0.0, 0.0, 0.0)
    config = DWAConfig()
    return PlanContext(
        state=state,
        goal=np.array(goal),
        obstacles=obstacles,
        advice=None,
        config=config,
        window=DynamicWindow(0.0, 0.5, -1.0, 1.0),
        trajectories=rollout(state, np.array([[0.5, 0.0]]), dt=config.dt, steps=config.steps),
        navigation_cache=cache,
    )


def test_a_context_outside_a_planner_builds_its_own_navigation() -> None:
    """Without the planner's cache the context makes a private one and builds the function
    from its points: in a 6 m room with the goal inside it, the cost-to-go at the robot is the
    straight distance (nothing in the way: |(2, 1)| = sqrt(5))."""
    ctx = nav_context(room(3.0), (2.0, 1.0))
    nav = ctx.navigation()
    assert nav is not None and ctx.navigation_cache is not None
    assert nav is ctx.navigation_cache.function
    assert nav.value(np.array([0.0]), np.array([0.0]))[0] == pytest.approx(math.sqrt(5.0), abs=1e-9)


def test_the_navigation_comes_from_the_planners_cache_once_per_plan() -> None:
    """The context asks the planner's cache once, on first use, and every later call in the
    plan gets that same function, even if the cache moves on meanwhile (a reset)."""
    cache = CountingCache(DWAConfig())
    cache.next_plan(True)
    ctx = nav_context(room(3.0), (2.0, 1.0), cache)
    first = ctx.navigation()
    assert first is not None and first is cache.function and cache.gets == 1
    cache.reset()
    assert ctx.navigation() is first
    # the descent from the robot, straight to (2, 1) with nothing in the way: atan2(1, 2)
    bearing = ctx.goal_bearing(np.array([0.0]), np.array([0.0]), True)
    assert bearing[0] == pytest.approx(math.atan2(1.0, 2.0), abs=1e-9)
    assert cache.gets == 1 and ctx.navigation_cache is cache


def test_a_goal_cut_off_means_no_navigation() -> None:
    """The goal outside a closed room: the cache holds a function, but with no free path to
    the goal the context gives None (the critics' straight-line fallback)."""
    ctx = nav_context(room(1.5), (5.0, 0.0))
    assert ctx.navigation() is None
    built = ctx.navigation_cache.function if ctx.navigation_cache is not None else None
    assert built is not None and not built.reachable
    # the bearing then is the straight one, to (5, 0): 0 rad
    assert ctx.goal_bearing(np.array([0.0]), np.array([0.0]), True)[0] == pytest.approx(0.0)
