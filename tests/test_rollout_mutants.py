"""Rollouts keep their candidates and period, subsets keep every array, and the slowest rows:
the cases that tell the mutants of planner/rollout.py apart (make mutants
MODULE=planner/rollout.py). Expected values by hand."""

from __future__ import annotations

import numpy as np

from vlm_social_nav.planner.rollout import rollout, slowest
from vlm_social_nav.types import RobotState


def test_a_rollout_keeps_its_candidates_and_period_and_a_subset_every_array() -> None:
    candidates = np.array([[0.5, 0.0], [0.0, 1.0], [0.25, 0.0]])
    trajectories = rollout(RobotState(0.0, 0.0, 0.0, 0.0, 0.0), candidates, dt=0.25, steps=2)
    np.testing.assert_array_equal(trajectories.candidates, candidates)
    assert trajectories.dt == 0.25
    # straight at 0.5 m/s: x = 0.125, 0.25 after 0.25 s and 0.5 s; turning in place: theta
    # 0.25, 0.5; the subset of rows 0 and 1 keeps all of them
    part = trajectories.subset(np.array([0, 1]))
    np.testing.assert_allclose(part.x[0], [0.125, 0.25])
    np.testing.assert_allclose(part.theta[1], [0.25, 0.5])
    np.testing.assert_allclose(part.theta[0], [0.0, 0.0])
    assert part.dt == 0.25 and len(part) == 2


def test_slowest_is_every_row_at_the_speed_nearest_zero() -> None:
    assert slowest(np.array([0.5, 0.0, 0.25, 0.0])).tolist() == [1, 3]
    assert slowest(np.array([0.5, -0.125, 0.25])).tolist() == [1]
