"""The critic plumbing of planner/critics/base.py: the weight field's contract, the decorator's
check and the PlanContext's shared pieces, as the cases that tell its mutants apart (make mutants
MODULE=planner/critics/base.py)."""

from __future__ import annotations

import math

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
