"""The textbook DWA as plain Python loops: the yardstick of the planner benchmark.

This is our own rendition, in our own words, of the algorithm in PythonRobotics'
PathPlanning/DynamicWindowApproach/dynamic_window_approach.py (Atsushi Sakai et al.), with
its problem: its limits, gains, resolutions, 3 s prediction and 15 point obstacles (facts in
shared REFERENCE.md). It keeps that file's way of computing on purpose, one candidate and one
time step at a time in Python (the pose array grown by a row per step), with numpy only for
the distances to the 15 points, because
the benchmark measures how much the vectorised planner saves over exactly that. It is used
only by the benchmark; the benchmark can also time the original file (`--textbook PATH`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class TextbookProblem:
    """The textbook's robot, gains, resolutions and scene."""

    max_speed: float = 1.0  # [m/s]
    min_speed: float = -0.5  # [m/s]
    max_yaw_rate: float = math.radians(40.0)  # [rad/s]
    max_accel: float = 0.2  # [m/s^2]
    max_yaw_accel: float = math.radians(40.0)  # [rad/s^2]
    v_resolution: float = 0.01  # [m/s]
    yaw_rate_resolution: float = math.radians(0.1)  # [rad/s]
    dt: float = 0.1  # [s]
    predict_time: float = 3.0  # [s]
    to_goal_gain: float = 0.15
    speed_gain: float = 1.0
    obstacle_gain: float = 1.0
    radius: float = 1.0  # [m]
    start: tuple[float, float, float, float, float] = (0.0, 0.0, math.pi / 8.0, 0.0, 0.0)
    goal: tuple[float, float] = (10.0, 10.0)
    obstacles: np.ndarray = field(
        default_factory=lambda: np.array(
            [
                [-1.0, -1.0], [0.0, 2.0], [4.0, 2.0], [5.0, 4.0], [5.0, 5.0],
                [5.0, 6.0], [5.0, 9.0], [8.0, 9.0], [7.0, 9.0], [8.0, 10.0],
                [9.0, 11.0], [12.0, 13.0], [12.0, 12.0], [15.0, 15.0], [13.0, 13.0],
            ]
        )
    )  # fmt: skip


def step_state(state: list[float], v: float, w: float, dt: float) -> list[float]:
    """One unicycle step of [x, y, theta, v, w]: heading first, then position."""
    theta = state[2] + w * dt
    return [state[0] + v * math.cos(theta) * dt, state[1] + v * math.sin(theta) * dt, theta, v, w]


def window(state: list[float], p: TextbookProblem) -> tuple[float, float, float, float]:
    """Robot limits intersected with one period of acceleration: (v_lo, v_hi, w_lo, w_hi)."""
    return (
        max(p.min_speed, state[3] - p.max_accel * p.dt),
        min(p.max_speed, state[3] + p.max_accel * p.dt),
        max(-p.max_yaw_rate, state[4] - p.max_yaw_accel * p.dt),
        min(p.max_yaw_rate, state[4] + p.max_yaw_accel * p.dt),
    )


def predict(state: list[float], v: float, w: float, p: TextbookProblem) -> np.ndarray:
    """The poses of a constant (v, w) over the prediction time, one step at a time.

    Like the textbook, the pose array grows by one row per step.
    """
    poses = np.array(state)
    t = 0.0
    while t <= p.predict_time:
        state = step_state(state, v, w, p.dt)
        poses = np.vstack((poses, state))
        t += p.dt
    return poses


def heading_cost(poses: np.ndarray, goal: tuple[float, float]) -> float:
    """|angle from the last pose to the goal - last heading|, wrapped to [0, pi]."""
    error = math.atan2(goal[1] - poses[-1, 1], goal[0] - poses[-1, 0]) - poses[-1, 2]
    return abs(math.atan2(math.sin(error), math.cos(error)))


def obstacle_cost(poses: np.ndarray, p: TextbookProblem) -> float:
    """1 / (closest distance to a point), infinite when the disc touches one."""
    r = np.hypot(poses[:, 0] - p.obstacles[:, 0:1], poses[:, 1] - p.obstacles[:, 1:2])
    if np.any(r <= p.radius):
        return math.inf
    return 1.0 / float(np.min(r))


def plan(state: list[float], p: TextbookProblem) -> tuple[tuple[float, float], int]:
    """The best (v, w) and the number of candidates evaluated."""
    v_lo, v_hi, w_lo, w_hi = window(state, p)
    best, best_cost, count = (0.0, 0.0), math.inf, 0
    for v in np.arange(v_lo, v_hi, p.v_resolution):
        for w in np.arange(w_lo, w_hi, p.yaw_rate_resolution):
            poses = predict(state, float(v), float(w), p)
            cost = (
                p.to_goal_gain * heading_cost(poses, p.goal)
                + p.speed_gain * (p.max_speed - poses[-1, 3])
                + p.obstacle_gain * obstacle_cost(poses, p)
            )
            count += 1
            if cost <= best_cost:
                best_cost, best = cost, (float(v), float(w))
                if abs(best[0]) < 0.001 and abs(state[3]) < 0.001:
                    best = (best[0], -p.max_yaw_accel)  # the textbook's escape from a standstill
    return best, count


def candidate_count(state: list[float], p: TextbookProblem) -> int:
    """How many candidates `plan` evaluates from `state`."""
    v_lo, v_hi, w_lo, w_hi = window(state, p)
    return len(np.arange(v_lo, v_hi, p.v_resolution)) * len(
        np.arange(w_lo, w_hi, p.yaw_rate_resolution)
    )
