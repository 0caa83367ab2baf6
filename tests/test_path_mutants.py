"""The path critic's own arithmetic (planner/critics/path.py), as the cases that tell its mutants
apart (make mutants MODULE=planner/critics/path.py): C_path = (N(p_T) - N(p_0)) / (max_speed *
steps * dt) at the rollout's end pose, worked out by hand where the navigation function N is the
straight distance (open space: nothing between the robot, its rollouts and the goal)."""

from __future__ import annotations

import numpy as np

from vlm_social_nav.planner.config import DWAConfig
from vlm_social_nav.planner.critics.base import PlanContext
from vlm_social_nav.planner.critics.path import PathCritic
from vlm_social_nav.planner.rollout import rollout
from vlm_social_nav.planner.window import DynamicWindow
from vlm_social_nav.types import RobotLimits, RobotState


def far_wall() -> np.ndarray:
    """A wall along y = -3 from x = -3 to 9 (points 0.05 m apart): it gives the navigation grid
    something to be built from, and stands 3 m below every pose of the rollouts below, far
    beyond the robot's radius, so nothing is in the way and N is the straight distance."""
    x = np.linspace(-3.0, 9.0, 241)
    return np.column_stack([x, np.full_like(x, -3.0)])


def test_the_end_pose_over_the_reach_by_hand() -> None:
    """The end pose's cost-to-go minus the start's, over max_speed * steps * dt: not the closest
    approach, not the second-last pose, not a sum, not a product."""
    state = RobotState(0.0, 0.0, 0.0, 0.0, 0.0)
    # steps = 1.0 s / 0.25 s = 4; reach = 0.5 m/s * 4 * 0.25 s = 0.5 m
    config = DWAConfig(limits=RobotLimits(max_speed=0.5), dt=0.25, horizon=1.0)
    assert config.steps == 4
    # straight ahead at 0.5 and 0.25 m/s, standing, and backing away at 0.5 m/s
    candidates = np.array([[0.5, 0.0], [0.25, 0.0], [0.0, 0.0], [-0.5, 0.0]])
    trajectories = rollout(state, candidates, dt=0.25, steps=4)
    ctx = PlanContext(
        state=state,
        goal=np.array([4.0, 0.0]),
        obstacles=far_wall(),
        advice=None,
        config=config,
        window=DynamicWindow(-0.5, 0.5, -1.0, 1.0),
        trajectories=trajectories,
    )
    critic = PathCritic()
    critic.prepare(ctx)
    assert ctx.navigation() is not None  # the path, not the straight-line fallback
    costs = critic.score(trajectories)
    # N(p_0) = |(4, 0) - (0, 0)| = 4; end poses x = 4 * 0.125 = 0.5, 4 * 0.0625 = 0.25, 0, -0.5
    # N(p_T) = 3.5, 3.75, 4.0, 4.5; C = (N(p_T) - 4) / 0.5 = -1.0, -0.5, 0.0, 1.0
    # (backing away: its closest approach, x = -0.125 after one step, would give 0.25)
    # tolerance: N is the straight distance to float rounding (1e-9 in
    # test_planner_path's open-space test), / 0.5
    np.testing.assert_allclose(costs, [-1.0, -0.5, 0.0, 1.0], rtol=0, atol=1e-8)
