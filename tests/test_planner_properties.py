"""Property tests (hypothesis) of the DWA planner: limits, window, no NaN, safety, advice."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vlm_social_nav.planner import DWAConfig, DWAPlanner
from vlm_social_nav.planner.distance import nearest_distance_brute
from vlm_social_nav.types import Advice, RobotLimits, RobotState

LIMITS = RobotLimits()
CONFIG = DWAConfig()
PLANNER = DWAPlanner(CONFIG)
SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])

coordinate = st.floats(-50.0, 50.0, allow_nan=False)


@st.composite
def states(draw: st.DrawFn, limits: RobotLimits = LIMITS) -> RobotState:
    return RobotState(
        x=draw(coordinate),
        y=draw(coordinate),
        theta=draw(st.floats(-10.0, 10.0)),
        v=draw(st.floats(limits.min_speed, limits.max_speed)),
        w=draw(st.floats(-limits.max_yaw_rate, limits.max_yaw_rate)),
    )


@st.composite
def scenes(draw: st.DrawFn) -> tuple[RobotState, tuple[float, float], np.ndarray]:
    """A state, a goal within a few metres and up to 80 obstacle points around the robot."""
    state = draw(states())
    goal = (state.x + draw(st.floats(-5, 5)), state.y + draw(st.floats(-5, 5)))
    n = draw(st.integers(0, 80))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    spread = draw(st.floats(0.3, 4.0))
    points = np.array([state.x, state.y]) + rng.uniform(-spread, spread, size=(n, 2))
    return state, goal, points


advices = st.one_of(
    st.none(),
    st.builds(
        Advice,
        v_h=st.floats(-1.0, 1.5),
        w_h=st.floats(-2.0, 2.0),
        weight=st.floats(0.0, 1.0),
    ),
)


@SETTINGS
@given(scene=scenes(), advice=advices)
def test_command_inside_limits_and_window(scene: tuple, advice: Advice | None) -> None:
    state, goal, points = scene
    plan = PLANNER.plan(state, goal, points, advice)
    v, w = plan.command.v, plan.command.w
    assert LIMITS.min_speed - 1e-12 <= v <= LIMITS.max_speed + 1e-12
    assert abs(w) <= LIMITS.max_yaw_rate + 1e-12
    dv, dw = LIMITS.max_accel * CONFIG.dt, LIMITS.max_yaw_accel * CONFIG.dt
    assert abs(v - state.v) <= dv + 1e-9
    assert abs(w - state.w) <= dw + 1e-9
    assert plan.window.contains(v, w)


@SETTINGS
@given(
    state=st.builds(
        RobotState,
        x=st.floats(-1e6, 1e6),
        y=st.floats(-1e6, 1e6),
        theta=st.floats(-1e6, 1e6),
        v=st.floats(-10.0, 10.0),  # also outside the limits (odometry spikes)
        w=st.floats(-10.0, 10.0),
    ),
    goal=st.tuples(st.floats(-1e6, 1e6), st.floats(-1e6, 1e6)),
    offsets=st.lists(st.tuples(st.floats(-3, 3), st.floats(-3, 3)), max_size=30),
    advice=advices,
)
def test_no_nan_for_any_finite_input(
    state: RobotState, goal: tuple, offsets: list, advice: Advice | None
) -> None:
    points = np.array([[state.x + dx, state.y + dy] for dx, dy in offsets]).reshape(-1, 2)
    plan = PLANNER.plan(state, goal, points, advice)
    assert math.isfinite(plan.command.v) and math.isfinite(plan.command.w)
    assert LIMITS.min_speed <= plan.command.v <= LIMITS.max_speed
    assert abs(plan.command.w) <= LIMITS.max_yaw_rate
    for cost in plan.costs.values():
        assert not np.any(np.isnan(cost))
    assert np.all(np.isfinite(plan.trajectories))


def exact_clearance(plan_trajectories: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(K,) brute-force minimum distance from each trajectory's poses to the points."""
    k, t, _ = plan_trajectories.shape
    xy = plan_trajectories[:, :, :2].reshape(-1, 2)
    return nearest_distance_brute(points, xy).reshape(k, t).min(axis=1)


@SETTINGS
@given(scene=scenes(), advice=advices)
def test_never_a_colliding_trajectory_when_an_admissible_one_exists(
    scene: tuple, advice: Advice | None
) -> None:
    state, goal, points = scene
    plan = PLANNER.plan(state, goal, points, advice)
    if len(points) == 0:
        assert not plan.safe_stop
        return
    clearance = exact_clearance(plan.trajectories, points)
    # the veto is radius + safety_margin, or, where the robot starts inside that margin, its
    # start distance (it may not go deeper; obstacle critic), never below contact
    here = float(nearest_distance_brute(points, np.array([[state.x, state.y]]))[0])
    footprint = max(LIMITS.radius, min(LIMITS.radius + CONFIG.safety_margin, here))
    # a candidate that is free by a clear margin (half a rollout step) is surely admissible
    step = np.abs(plan.candidates[:, 0]) * CONFIG.dt
    surely_free = clearance >= footprint + 0.5 * step + 1e-9
    if surely_free.any():
        assert not plan.safe_stop
    if not plan.safe_stop:
        assert clearance[plan.best_index] >= footprint - 1e-9
        # the planner's collision verdicts agree with brute force on every candidate
        assert not np.any(plan.admissible & (clearance < footprint - 1e-9))


@SETTINGS
@given(state=states(), v_h=st.floats(0.0, 0.7), w_h=st.floats(-1.9, 1.9))
def test_strong_social_weight_moves_the_command_toward_the_preferred_action(
    state: RobotState, v_h: float, w_h: float
) -> None:
    config = DWAConfig(gamma=100.0)
    plan = DWAPlanner(config).plan(state, (state.x + 3.0, state.y), None, Advice(v_h, w_h))
    cmd = plan.command
    v_axis = np.unique(plan.candidates[:, 0])
    w_axis = np.unique(plan.candidates[:, 1])
    # the best grid point of C_social, within one grid step (other critics weigh 1 %)
    social = config.critics["social"]
    tol = social.w_l * np.max(np.diff(v_axis), initial=0) + social.w_a * np.max(
        np.diff(w_axis), initial=0
    )

    def eq4(v: np.ndarray | float, w: np.ndarray | float) -> np.ndarray:
        # the paper's eq. 4 written out here, not the code under test's social_cost
        return social.w_l * np.abs(np.asarray(v) - v_h) + social.w_a * np.abs(np.asarray(w) - w_h)

    best_social = eq4(plan.candidates[:, 0], plan.candidates[:, 1]).min()
    chosen = eq4(cmd.v, cmd.w)
    assert chosen <= best_social + tol + 1e-9
    # so it moves toward (v_h, w_h): never farther than where it is now, beyond the grid step
    now = eq4(
        np.clip(state.v, plan.window.v_min, plan.window.v_max),
        np.clip(state.w, plan.window.w_min, plan.window.w_max),
    )
    assert chosen <= now + tol + 1e-9
    if abs(v_h - state.v) > 0.05:
        assert np.sign(cmd.v - state.v) == np.sign(v_h - state.v)
    if abs(w_h - state.w) > 0.5:
        assert np.sign(cmd.w - state.w) == np.sign(w_h - state.w)
