"""Behaviour and bad-input tests of the DWA planner (vlm_social_nav.planner)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner_loop import simulate
from vlm_social_nav.planner import DWAConfig, DWAPlanner, Plan
from vlm_social_nav.planner.distance import nearest_distance_brute
from vlm_social_nav.types import Advice, Command, RobotLimits, RobotState


def wall(x0: float, y0: float, x1: float, y1: float, spacing: float = 0.05) -> np.ndarray:
    n = max(2, math.ceil(math.hypot(x1 - x0, y1 - y0) / spacing) + 1)
    t = np.linspace(0.0, 1.0, n)
    return np.stack([x0 + t * (x1 - x0), y0 + t * (y1 - y0)], axis=1)


def disc(cx: float, cy: float, radius: float, spacing: float = 0.05) -> np.ndarray:
    """Points filling a disc (a cluster of lidar hits on a person or a pillar)."""
    g = np.arange(-radius, radius + 1e-9, spacing)
    xx, yy = np.meshgrid(g, g)
    keep = xx**2 + yy**2 <= radius**2
    return np.stack([cx + xx[keep], cy + yy[keep]], axis=1)


def test_plan_returns_a_command_and_everything_to_draw_it() -> None:
    config = DWAConfig()
    plan = DWAPlanner(config).plan(RobotState(0, 0, 0, 0.2, 0), (3.0, 0.0), disc(1.5, 1.0, 0.2))
    assert isinstance(plan, Plan)
    assert isinstance(plan.command, Command)
    k = config.v_samples * config.w_samples
    assert plan.candidates.shape == (k, 2)
    assert plan.trajectories.shape == (k, config.steps, 3)
    assert plan.admissible.shape == (k,)
    assert set(plan.costs) == set(config.critics)
    assert all(cost.shape == (k,) for cost in plan.costs.values())
    assert tuple(plan.candidates[plan.best_index]) == (plan.command.v, plan.command.w)
    assert plan.total[plan.best_index] == np.min(plan.total)


@pytest.mark.parametrize("seed", range(4))
def test_reaches_a_goal_in_open_space_from_random_starts(seed: int) -> None:
    rng = np.random.default_rng(seed)
    start = RobotState(*rng.uniform(-1, 1, 2), theta=rng.uniform(-math.pi, math.pi))
    angle = rng.uniform(-math.pi, math.pi)
    distance = rng.uniform(2.0, 4.0)
    goal = (start.x + distance * math.cos(angle), start.y + distance * math.sin(angle))
    result = simulate(DWAPlanner(), start, goal, np.zeros((0, 2)), 250, 0.15)
    assert result.reached, (start, goal, result.states[-1])


@pytest.mark.parametrize("obstacles", [np.zeros((0, 2)), None, [], np.zeros((0,))])
def test_empty_obstacles_work(obstacles: object) -> None:
    plan = DWAPlanner().plan(RobotState(0, 0, 0, 0.3, 0), (2.0, 0.0), obstacles)
    assert plan.admissible.all()
    assert plan.command.v > 0.3  # nothing in the way: speed up toward the goal


def test_stops_before_a_wall_it_cannot_pass() -> None:
    # a dead-end corridor: the goal lies behind its end wall
    obstacles = np.concatenate(
        [wall(2.0, -0.6, 2.0, 0.6), wall(-3.0, 0.6, 2.0, 0.6), wall(-3.0, -0.6, 2.0, -0.6)]
    )
    start = RobotState(0.0, 0.0, 0.0, v=0.7)  # at full speed, straight at the wall
    config = DWAConfig()
    result = simulate(DWAPlanner(config), start, (4.0, 0.0), obstacles, 200, 0.15)
    assert not result.collided and not result.reached
    closest = min(
        float(nearest_distance_brute(obstacles, np.array([[s.x, s.y]]))[0]) for s in result.states
    )
    assert closest >= config.limits.radius + config.safety_margin - 1e-9
    assert max(s.x for s in result.states) < 2.0 - config.limits.radius
    tail = result.states[-30:]
    assert max(abs(s.v) for s in tail) < 0.1  # it ends up (nearly) standing before the wall


@pytest.mark.parametrize("braking_check", [True, False])
def test_braking_rule_keeps_a_short_horizon_safe(braking_check: bool) -> None:
    """With a 0.5 s horizon the rollout (0.35 m) is shorter than the stop from 0.7 m/s (0.89 m):
    only the braking rule sees the wall in time; without it the robot runs into the wall."""
    obstacles = np.concatenate(
        [wall(1.4, -0.6, 1.4, 0.6), wall(-3.0, 0.6, 1.4, 0.6), wall(-3.0, -0.6, 1.4, -0.6)]
    )
    config = DWAConfig(
        horizon=0.5, critics={**DWAConfig().critics, "obstacle": {"braking_check": braking_check}}
    )
    result = simulate(
        DWAPlanner(config), RobotState(0.0, 0.0, 0.0, v=0.7), (4.0, 0.0), obstacles, 60, 0.15
    )
    assert result.collided is (not braking_check)


def test_goes_around_a_point_cluster() -> None:
    obstacles = disc(2.0, 0.0, 0.3)
    config = DWAConfig()
    result = simulate(DWAPlanner(config), RobotState(0, 0, 0), (4.0, 0.0), obstacles, 300, 0.15)
    assert result.reached and not result.collided
    path = result.path
    assert np.max(np.abs(path[:, 1])) > 0.3 + config.limits.radius  # it went around, not through
    assert result.min_distance >= config.limits.radius + config.safety_margin - 1e-9


def test_safe_stop_brakes_hard_and_turns_toward_free_space() -> None:
    # full speed, a wall 1.2 m ahead and a wall on the right: no constant-velocity arc is free
    obstacles = np.concatenate([wall(1.2, -3.0, 1.2, 3.0), wall(-3.0, -0.45, 1.2, -0.45)])
    state = RobotState(0.0, 0.0, 0.0, v=0.7, w=0.0)
    config = DWAConfig()
    planner = DWAPlanner(config)
    plan = planner.plan(state, (3.0, 0.0), obstacles)
    assert plan.safe_stop and not plan.admissible.any()
    assert plan.command.v == pytest.approx(0.7 - config.limits.max_accel * config.dt)
    assert plan.command.w > 0.0  # away from the right-hand wall
    assert plan.window.contains(plan.command.v, plan.command.w)

    result = simulate(planner, state, (3.0, 0.0), obstacles, 60, 0.15)
    assert not result.collided
    assert result.min_distance >= config.limits.radius
    assert max(s.theta for s in result.states[:30]) > 0.3  # it turned toward the open side


def y_when_passing(result: object, x: float) -> float:
    return float(np.mean([s.y for s in result.states if abs(s.x - x) < 0.3]))


def test_advice_right_with_slow_down_veers_right_and_slows() -> None:
    """The social critic changes behaviour: "Move right with slow down" in a frontal approach.

    The person stands a little right of the straight line, so plain DWA passes on the left;
    one second of advice (v_h = v + delta_s(slow down), w_h = delta_d(right)) makes the robot
    slow down and pass on the right, then it goes on to the goal.
    """
    start = RobotState(0.0, 0.0, 0.0, v=0.5)
    goal = (6.0, 0.0)
    person = disc(3.5, -0.1, 0.25)
    advice = Advice(v_h=0.5 - 0.15, w_h=-0.3)  # the social scoring module's default tables
    plain = simulate(DWAPlanner(), start, goal, person, 200, 0.15)
    advised = simulate(DWAPlanner(), start, goal, person, 10, 0.15, advice=advice)
    after = simulate(DWAPlanner(), advised.states[-1], goal, person, 200, 0.15)
    assert plain.reached and after.reached
    assert not (plain.collided or advised.collided or after.collided)
    assert y_when_passing(plain, 3.5) > 0.2  # plain DWA: left of the person
    assert y_when_passing(after, 3.5) < -0.4  # advised: right of the person
    # and it slowed down to v_h meanwhile, where plain DWA sped up
    assert advised.states[-1].v <= advice.v_h + 0.01 and plain.states[10].v > 0.6
    assert advised.states[-1].y < plain.states[10].y  # veering right at once


def test_advice_never_overrides_obstacle_safety() -> None:
    """Strong advice to turn right, into a wall on the right: the robot still never touches it."""
    obstacles = wall(-1.0, -0.6, 8.0, -0.6)
    config = DWAConfig(gamma=5.0)
    advice = Advice(v_h=0.7, w_h=-1.0)
    result = simulate(
        DWAPlanner(config), RobotState(0, 0, 0, 0.5), (7.0, 0.0), obstacles, 80, 0.15, advice
    )
    assert not result.collided
    assert result.min_distance >= config.limits.radius + config.safety_margin - 1e-9
    assert min(s.y for s in result.states) < -0.2  # it did follow the advice as far as was safe


def test_advice_with_zero_weight_changes_nothing() -> None:
    state = RobotState(0.0, 0.0, 0.2, v=0.3, w=0.1)
    planner = DWAPlanner()
    plain = planner.plan(state, (3.0, 1.0), disc(1.5, 0.5, 0.2))
    faded = planner.plan(state, (3.0, 1.0), disc(1.5, 0.5, 0.2), Advice(0.0, 1.0, weight=0.0))
    assert faded.command == plain.command


def test_the_command_respects_custom_limits() -> None:
    limits = RobotLimits(max_speed=0.4, min_speed=-0.1, max_yaw_rate=0.5, max_accel=1.0)
    config = DWAConfig(limits=limits)
    plan = DWAPlanner(config).plan(RobotState(0, 0, 0, 0.38, 0.45), (5.0, 5.0))
    assert -0.1 <= plan.command.v <= 0.4
    assert abs(plan.command.w) <= 0.5


# --- bad input -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "obstacles, match",
    [
        (np.zeros(3), "shape"),
        (np.zeros((4, 3)), "shape"),
        (np.zeros((2, 2, 2)), "shape"),
        (np.array([[0.0, 1.0], [np.nan, 2.0]]), "NaN"),
        (np.array([[np.inf, 1.0]]), "NaN or inf"),
        ([["a", "b"]], "array of floats"),
    ],
)
def test_bad_obstacles_raise_a_clear_value_error(obstacles: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        DWAPlanner().plan(RobotState(0, 0, 0), (1.0, 0.0), obstacles)


@pytest.mark.parametrize("goal", [(1.0,), (1.0, 2.0, 3.0), (np.nan, 0.0), "ab", None])
def test_bad_goal_raises(goal: object) -> None:
    with pytest.raises(ValueError, match="goal"):
        DWAPlanner().plan(RobotState(0, 0, 0), goal)


def test_non_finite_state_raises() -> None:
    with pytest.raises(ValueError, match=r"state\.v"):
        DWAPlanner().plan(RobotState(0, 0, 0, v=math.nan), (1.0, 0.0))


@pytest.mark.parametrize(
    "advice, match",
    [(Advice(math.nan, 0.0), "v_h"), (Advice(0.0, math.inf), "w_h"), (Advice(0, 0, 1.5), "weight")],
)
def test_bad_advice_raises(advice: Advice, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        DWAPlanner().plan(RobotState(0, 0, 0), (1.0, 0.0), advice=advice)


@pytest.mark.parametrize(
    "fields, match",
    [
        ({"limits": {"max_speed": -0.5}}, "max_speed"),
        ({"limits": {"max_accel": 0.0}}, "max_accel"),
        ({"limits": {"radius": -1.0}}, "radius"),
        ({"limits": {"max_sped": 1.0}}, "max_sped"),
        ({"limits": {"max_speed": "fast"}}, "must be a number"),
        ({"dt": -0.1}, "dt"),
        ({"horizon": 0.05}, "horizon"),
        ({"v_samples": 0}, "v_samples"),
        ({"alpha": -1.0}, "alpha"),
        ({"gamma": math.inf}, "gamma"),
        ({"critics": {"social": {"weight": -1.0}}}, r"critics\.social\.weight"),
        ({"critics": {"social": {"w_l": math.nan}}}, r"critics\.social\.w_l"),
        ({"critics": ("goal", "goal")}, "twice"),
        ({"alhpa": 1.0}, "alhpa"),
    ],
)
def test_bad_config_raises_a_value_error_naming_the_field(fields: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        DWAConfig(**fields)


def test_negative_limits_raise() -> None:
    with pytest.raises(ValueError, match="max_yaw_rate"):
        RobotLimits(max_yaw_rate=-1.0)


def test_unknown_critic_raises_listing_the_registered_ones() -> None:
    with pytest.raises(
        ValueError, match=r"critics\.nope\n.*unknown critic; registered: .*obstacle"
    ):
        DWAConfig(critics=("goal", "nope"))
