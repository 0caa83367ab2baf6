"""The goal, heading, social and speed critics by hand: the cases that tell their mutants apart
(make mutants MODULE=planner/critics/goal.py, and heading.py, social.py, speed.py).

The robot at (1, 2) heading +x; candidate 0 drives straight at 0.5 m/s, candidate 1 turns in
place at 1 rad/s; 4 rollout steps of 0.25 s, so they end at (1.5, 2) heading 0 and at (1, 2)
heading 1 rad. Planner: max_speed 0.7 m/s, horizon 2.5 s (25 steps of 0.1 s).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vlm_social_nav.planner.config import DWAConfig
from vlm_social_nav.planner.critics.base import PlanContext
from vlm_social_nav.planner.critics.goal import straight_progress
from vlm_social_nav.planner.critics.heading import HeadingConfig, HeadingCritic
from vlm_social_nav.planner.critics.social import SocialConfig, SocialCritic, goal_fade, path_turn
from vlm_social_nav.planner.critics.speed import SpeedCritic
from vlm_social_nav.planner.rollout import Trajectories, rollout
from vlm_social_nav.planner.window import DynamicWindow
from vlm_social_nav.types import Advice, RobotState


def context(goal=(4.0, 6.0), advice=None) -> PlanContext:
    state = RobotState(1.0, 2.0, 0.0, 0.0, 0.0)
    candidates = np.array([[0.5, 0.0], [0.0, 1.0]])
    return PlanContext(
        state=state,
        goal=np.array(goal),
        obstacles=np.zeros((0, 2)),
        advice=advice,
        config=DWAConfig(),
        window=DynamicWindow(0.0, 0.5, -1.0, 1.0),
        trajectories=rollout(state, candidates, dt=0.25, steps=4),
    )


def test_straight_progress_by_hand() -> None:
    ctx = context()
    # d0 = |(1, 2) - (4, 6)| = 5; closest: the ends (1.5, 2) and (1, 2); reach 0.7 * 25 * 0.1
    expected = [(math.hypot(2.5, 4.0) - 5.0) / 1.75, (5.0 - 5.0) / 1.75]
    np.testing.assert_allclose(straight_progress(ctx.trajectories, ctx), expected)


def heading_cost(goal, **config) -> np.ndarray:
    critic = HeadingCritic(HeadingConfig(follow_path=False, **config))
    ctx = context(goal)
    critic.prepare(ctx)
    return critic.score(ctx.trajectories)


def test_heading_cost_by_hand() -> None:
    # goal (4, 6): from (1.5, 2) the bearing is atan2(4, 2.5), heading 0; from (1, 2) atan2(4,
    # 3), heading 1; both ends farther than fade 0.3 m
    expected = [math.atan2(4, 2.5) / math.pi, abs(math.atan2(4, 3) - 1.0) / math.pi]
    np.testing.assert_allclose(heading_cost((4.0, 6.0)), expected)


def test_heading_fade_near_the_goal() -> None:
    # goal (1.25, 2), fade 0.5: end (1.5, 2) faces away (pi off, 0.25 m: x 0.5) -> 0.5; end
    # (1, 2) is 1 rad off, 0.25 m away -> 1 / pi * 0.5
    np.testing.assert_allclose(heading_cost((1.25, 2.0), fade=0.5), [0.5, 0.5 / math.pi])
    # goal (4, 6) with fade 3: the straight end is 4.72 m away, more than fade: factor 1
    far = heading_cost((4.0, 6.0), fade=3.0)
    assert far[0] == pytest.approx(math.atan2(4, 2.5) / math.pi)
    # no fade (0): an end exactly at the goal keeps its cost (bearing atan2(0, 0) = 0, 1 rad off)
    np.testing.assert_allclose(heading_cost((1.0, 2.0), fade=0.0)[1], 1.0 / math.pi)


def test_goal_fade_by_hand() -> None:
    ctx = context()  # 5 m from the goal
    assert goal_fade(ctx, 10.0) == 0.5
    assert goal_fade(ctx, 2.0) == 1.0  # capped at 1
    assert goal_fade(ctx, 0.0) == 1.0  # no fade
    near = context(goal=(1.5, 2.0))  # 0.5 m from the goal
    assert goal_fade(near, 1.0) == 0.5


def test_social_cost_is_weighted_by_the_advice_and_the_fade() -> None:
    # advice weight 0.5, v_h 0.25, w_h 0; fade 0.5 (5 m / 10 m); w_l 4, w_a 1.5:
    # candidate 0 (0.5, 0): 4 * 0.25 = 1 -> 0.25; candidate 1 (0, 1): 4 * 0.25 + 1.5 = 2.5
    ctx = context(advice=Advice(v_h=0.25, w_h=0.0, weight=0.5))
    critic = SocialCritic(SocialConfig(goal_fade=10.0))
    critic.prepare(ctx)
    np.testing.assert_allclose(critic.score(ctx.trajectories), [0.25, 0.625])


def test_speed_cost_brakes_toward_the_goal() -> None:
    # the goal 0.1 m away at (1.06, 2.08): v_target = sqrt(2 * max_accel 0.3 * 0.1) =
    # sqrt(0.06) = 0.245 < max_speed 0.7; costs |0.245 - v| / 0.7 for v = 0.5 and 0
    ctx = context(goal=(1.06, 2.08))
    critic = SpeedCritic()
    critic.prepare(ctx)
    v_target = math.sqrt(0.06)
    np.testing.assert_allclose(
        critic.score(ctx.trajectories), [(0.5 - v_target) / 0.7, v_target / 0.7]
    )
    # far away (5 m): the full 0.7 m/s
    far = context()
    critic.prepare(far)
    np.testing.assert_allclose(critic.score(far.trajectories), [0.2 / 0.7, 1.0])


def test_path_turn_follows_the_free_space_path_not_the_straight_line() -> None:
    """The way to the goal is the free-space path. The robot at the origin heading 0, the
    goal (4, 0) straight ahead behind a wall at x = 2 from y = -3 to y = 1 (a second wall at
    y = 3 closes the gap above it). The straight line (bearing 0) runs into the wall; the
    way passes the wall's top end, inflated by the robot's radius 0.177 m, so it heads left,
    at atan2(1 + 0.177, 2) = 0.53 rad, and below the gap's top, atan2(3 - 0.177, 2) = 0.95.
    The grid's descent turns in steps of up to 22.5 degrees (0.39 rad): more than 0.53 - 0.39
    > 0.1 rad left. With path_gain 1 and w_h 0 path_turn is that bearing; the straight line
    would give 0."""

    def segment(x1: float, y1: float, x2: float, y2: float) -> np.ndarray:
        n = max(2, int(math.hypot(x2 - x1, y2 - y1) / 0.05) + 1)
        return np.column_stack([np.linspace(x1, x2, n), np.linspace(y1, y2, n)])

    walls = np.vstack([segment(2.0, -3.0, 2.0, 1.0), segment(-1.0, 3.0, 5.0, 3.0)])
    state = RobotState(0.0, 0.0, 0.0, 0.2, 0.0)
    ctx = PlanContext(
        state=state,
        goal=np.array([4.0, 0.0]),
        obstacles=walls,
        advice=None,
        config=DWAConfig(),
        window=DynamicWindow(0.0, 0.5, -1.0, 1.0),
        trajectories=rollout(state, np.array([[0.2, 0.0]]), dt=0.25, steps=4),
    )
    turn = path_turn(ctx, 0.0, SocialConfig(path_gain=1.0))
    assert 0.1 < turn < math.atan2(3.0 - 0.177, 2.0)


def test_heading_fade_uses_the_end_position() -> None:
    """The fade's distance is from the last pose, x and y alike. One hand-built trajectory
    from (0, 0) up the y axis, (0, 1), (0, 1.5), (0, 2), heading 0 throughout; the goal
    (0, 2.2) lies pi / 2 to the left of the end: cost 0.5, faded by 0.2 m / fade 1 m to 0.1
    (from the middle pose, 0.7 m away, it would be 0.35)."""
    state = RobotState(0.0, 0.0, 0.0, 0.0, 0.0)
    traj = Trajectories(
        candidates=np.array([[0.5, 0.0]]),
        x=np.zeros((1, 3)),
        y=np.array([[1.0, 1.5, 2.0]]),
        theta=np.zeros((1, 3)),
        dt=1.0,
    )
    ctx = PlanContext(
        state=state,
        goal=np.array([0.0, 2.2]),
        obstacles=np.zeros((0, 2)),
        advice=None,
        config=DWAConfig(),
        window=DynamicWindow(0.0, 0.5, -1.0, 1.0),
        trajectories=traj,
    )
    critic = HeadingCritic(HeadingConfig(follow_path=False, fade=1.0))
    critic.prepare(ctx)
    # 1e-12: the only error is rounding of 2.2 - 2.0 and of pi / 2 / pi
    np.testing.assert_allclose(critic.score(traj), [0.1], rtol=1e-12)


def test_heading_follows_the_free_space_path_when_asked() -> None:
    """follow_path (the default) faces along the free-space path. The wall scene of
    test_path_turn: the goal (4, 0) straight ahead of the robot heading 0, behind a wall at
    x = 2 from y = -3 to 1. The straight line's bearing is 0 (cost 0); the path heads left,
    more than 0.1 rad (see test_path_turn), below atan2(3 - 0.177, 2) = 0.95 rad: the cost is
    between 0.1 / pi and 0.95 / pi. The end is 0.2 m along, 3.8 m from the goal: no fade."""

    def segment(x1: float, y1: float, x2: float, y2: float) -> np.ndarray:
        n = max(2, int(math.hypot(x2 - x1, y2 - y1) / 0.05) + 1)
        return np.column_stack([np.linspace(x1, x2, n), np.linspace(y1, y2, n)])

    walls = np.vstack([segment(2.0, -3.0, 2.0, 1.0), segment(-1.0, 3.0, 5.0, 3.0)])
    state = RobotState(0.0, 0.0, 0.0, 0.2, 0.0)
    traj = rollout(state, np.array([[0.2, 0.0]]), dt=0.25, steps=4)
    ctx = PlanContext(
        state=state,
        goal=np.array([4.0, 0.0]),
        obstacles=walls,
        advice=None,
        config=DWAConfig(),
        window=DynamicWindow(0.0, 0.5, -1.0, 1.0),
        trajectories=traj,
    )
    critic = HeadingCritic(HeadingConfig())
    critic.prepare(ctx)
    cost = critic.score(traj)[0]
    assert 0.1 / math.pi < cost < math.atan2(3.0 - 0.177, 2.0) / math.pi
