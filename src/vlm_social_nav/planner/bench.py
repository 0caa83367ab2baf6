"""The planner benchmark: (a) the default config against a 360-beam lidar scan, (b) the
textbook problem side by side with the textbook's pure-Python loop, plus the three ways of
computing nearest-obstacle distances. `run_benchmark` returns one JSON-able dict.
"""

from __future__ import annotations

import importlib.util
import math
import os
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from vlm_social_nav.machine import cpu_model
from vlm_social_nav.planner import textbook
from vlm_social_nav.planner.config import DWAConfig
from vlm_social_nav.planner.demo import DemoConfig, lidar_points, unicycle_step
from vlm_social_nav.planner.distance import (
    ObstacleField,
    nearest_distance_brute,
    nearest_distance_kdtree,
)
from vlm_social_nav.planner.dwa import DWAPlanner
from vlm_social_nav.types import RobotLimits, RobotState

TARGET_MEDIAN_MS = 2.0  # (a): median plan() time, default config, 360 points [ms]
TARGET_SPEEDUP = 30.0  # (b): textbook time per candidate / ours [-]


def _stats(ms: list[float]) -> dict[str, float]:
    return {
        "median_ms": round(float(np.median(ms)), 4),
        "p90_ms": round(float(np.percentile(ms, 90)), 4),
        "min_ms": round(float(np.min(ms)), 4),
    }


CPU_MS: list[float] = []  # thread CPU time of every _timed call, in order [ms]


def _timed(call: Callable[[], Any]) -> tuple[Any, float]:
    """(result, wall ms); the call's thread CPU time goes to CPU_MS (robust to a busy machine)."""
    c0 = time.thread_time()
    t0 = time.perf_counter()
    out = call()
    elapsed = (time.perf_counter() - t0) * 1e3
    CPU_MS.append((time.thread_time() - c0) * 1e3)
    return out, elapsed


def _cpu_stats(since: int) -> dict[str, float]:
    ms = CPU_MS[since:]
    return {
        "cpu_median_ms": round(float(np.median(ms)), 4),
        "cpu_p90_ms": round(float(np.percentile(ms, 90)), 4),
    }


def machine_info() -> dict[str, Any]:
    """Where the numbers came from."""
    return {
        "cpu": cpu_model(),
        "cores": os.cpu_count(),
        "load_average_1min": round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "threads": "numpy elementwise code is single-threaded; OMP/OPENBLAS threads set to 1",
    }


def bench_default(runs: int, max_steps: int = 400) -> dict[str, Any]:
    """(a) Default DWAConfig; obstacles: a 360-beam lidar scan of the demo room at each step."""
    room = DemoConfig()
    planner = DWAPlanner(DWAConfig())
    ms: list[float] = []
    points_per_plan: list[int] = []
    reached = 0
    since = len(CPU_MS)
    for run in range(runs):
        rng = np.random.default_rng(run)
        state = RobotState(*room.start[:2], theta=float(rng.uniform(-math.pi, math.pi)))
        for _ in range(max_steps):
            if math.dist((state.x, state.y), room.goal) <= room.goal_tolerance:
                reached += 1
                break
            points = lidar_points(state, room, beams=360, max_range=12.0)
            plan, elapsed = _timed(lambda s=state, p=points: planner.plan(s, room.goal, p))
            ms.append(elapsed)
            points_per_plan.append(len(points))
            state = unicycle_step(state, plan.command, planner.config.dt)
    cfg = planner.config
    out = {
        "config": "DWAConfig() defaults",
        "scene": "demo room, 360-beam lidar scan from the robot at every step",
        "plans": len(ms),
        "runs_reaching_goal": f"{reached}/{runs}",
        "obstacle_points": int(np.median(points_per_plan)),
        "candidates": cfg.v_samples * cfg.w_samples,
        "rollout_steps": cfg.steps,
        **_stats(ms),
        **_cpu_stats(since),
        "target_median_ms": TARGET_MEDIAN_MS,
    }
    out["meets_target"] = max(out["median_ms"], out["cpu_median_ms"]) <= TARGET_MEDIAN_MS
    return out


def textbook_config(problem: textbook.TextbookProblem) -> DWAConfig:
    """Our planner set up for the textbook problem: its limits, resolutions, horizon, gains.

    The textbook's to-goal cost is a heading cost (our `heading` critic), its speed cost
    max_speed - v (our `speed` critic's shape away from the goal), its obstacle cost 1 / r.
    The distance grid's cells scale with the 1 m robot: 0.1 m (collision decisions stay
    exact, see planner.distance).
    """
    limits = RobotLimits(
        max_speed=problem.max_speed,
        min_speed=problem.min_speed,
        max_yaw_rate=problem.max_yaw_rate,
        max_accel=problem.max_accel,
        max_yaw_accel=problem.max_yaw_accel,
        radius=problem.radius,
    )
    v_samples = round(2 * problem.max_accel * problem.dt / problem.v_resolution) + 1
    w_samples = round(2 * problem.max_yaw_accel * problem.dt / problem.yaw_rate_resolution) + 1
    return DWAConfig(
        limits=limits,
        dt=problem.dt,
        horizon=problem.predict_time,
        v_samples=v_samples,
        w_samples=w_samples,
        critics=("heading", "speed", "obstacle"),
        heading_weight=problem.to_goal_gain,
        speed_weight=problem.speed_gain,
        beta=problem.obstacle_gain,
        grid_resolution=0.1,
    )


def _load_textbook_file(path: str) -> Any:
    """Import a local copy of PythonRobotics' dynamic_window_approach.py (no plotting)."""
    os.environ.setdefault("MPLBACKEND", "Agg")
    file = Path(path)
    if not file.is_file():
        raise ValueError(f"--textbook {path}: no such file")
    spec = importlib.util.spec_from_file_location("textbook_dwa_original", file)
    if spec is None or spec.loader is None:
        raise ValueError(f"--textbook {path}: not a Python file")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    for name in ("dwa_control", "config", "motion"):
        if not hasattr(module, name):
            raise ValueError(f"--textbook {path}: has no {name!r} (not dynamic_window_approach.py)")
    module.show_animation = False
    return module


def bench_textbook(
    states: int, repeats: int, textbook_path: str | None, module: Any = None
) -> dict[str, Any]:
    """(b) The textbook problem: the loop and our planner on the same sequence of states.

    `module`: the original file, already imported from `textbook_path` (or None).
    """
    problem = textbook.TextbookProblem()
    # the states: the textbook loop's own run from its start
    sequence: list[list[float]] = []
    loop_ms: list[float] = []
    loop_candidates: list[int] = []
    state = list(problem.start)
    since_loop = len(CPU_MS)
    for _ in range(states):
        sequence.append(state)
        (u, count), elapsed = _timed(lambda s=state: textbook.plan(s, problem))
        loop_ms.append(elapsed)
        loop_candidates.append(count)
        state = textbook.step_state(state, u[0], u[1], problem.dt)

    loop_cpu = _cpu_stats(since_loop)
    loop_cpu_ms = np.array(CPU_MS[since_loop:])
    config = textbook_config(problem)
    planner = DWAPlanner(config)
    ours_ms: list[float] = []
    since = len(CPU_MS)
    for _ in range(repeats):
        for s in sequence:
            robot = RobotState(*s)
            _, elapsed = _timed(lambda r=robot: planner.plan(r, problem.goal, problem.obstacles))
            ours_ms.append(elapsed)
    ours_candidates = config.v_samples * config.w_samples
    ours_cpu = _cpu_stats(since)
    loop_cpu_per_candidate = float(np.median(loop_cpu_ms / np.array(loop_candidates))) * 1e3
    ours_cpu_per_candidate = ours_cpu["cpu_median_ms"] / ours_candidates * 1e3

    loop_per_candidate = float(np.median(np.array(loop_ms) / np.array(loop_candidates))) * 1e3
    ours_per_candidate = float(np.median(ours_ms)) / ours_candidates * 1e3
    out: dict[str, Any] = {
        "problem": "PythonRobotics dynamic_window_approach.py: its limits, gains, resolutions, "
        "3 s prediction, 15 point obstacles; states from the loop's own run from its start",
        "states": states,
        "ours": {
            **_stats(ours_ms),
            **ours_cpu,
            "candidates": ours_candidates,
            "us_per_candidate": round(ours_per_candidate, 3),
        },
        "textbook_loop": {
            "source": "our own pure-Python-loop rendition of the textbook algorithm "
            "(vlm_social_nav.planner.textbook), not the original file",
            **_stats(loop_ms),
            **loop_cpu,
            "candidates_median": int(np.median(loop_candidates)),
            "us_per_candidate": round(loop_per_candidate, 3),
        },
        "speedup_per_candidate_vs_loop": round(loop_per_candidate / ours_per_candidate, 1),
        "cpu_speedup_per_candidate_vs_loop": round(
            loop_cpu_per_candidate / ours_cpu_per_candidate, 1
        ),
        "target_speedup": TARGET_SPEEDUP,
    }
    speedups = [out["speedup_per_candidate_vs_loop"], out["cpu_speedup_per_candidate_vs_loop"]]
    if module is None and textbook_path is not None:
        module = _load_textbook_file(textbook_path)
    if module is not None:
        original_ms: list[float] = []
        since_original = len(CPU_MS)
        for s in sequence:
            x = np.array(s, dtype=float)
            goal = np.array(problem.goal)
            _, elapsed = _timed(
                lambda x=x, g=goal: module.dwa_control(x, module.config, g, module.config.ob)
            )
            original_ms.append(elapsed)
        original_per_candidate = (
            float(np.median(np.array(original_ms) / np.array(loop_candidates))) * 1e3
        )
        original_cpu = _cpu_stats(since_original)
        original_cpu_per_candidate = (
            float(np.median(np.array(CPU_MS[since_original:]) / np.array(loop_candidates))) * 1e3
        )
        out["textbook_original"] = {
            "source": f"PythonRobotics dynamic_window_approach.py, local copy at {textbook_path}",
            **_stats(original_ms),
            **original_cpu,
            "candidates_median": int(np.median(loop_candidates)),
            "us_per_candidate": round(original_per_candidate, 3),
        }
        out["speedup_per_candidate_vs_original"] = round(
            original_per_candidate / ours_per_candidate, 1
        )
        out["cpu_speedup_per_candidate_vs_original"] = round(
            original_cpu_per_candidate / ours_cpu_per_candidate, 1
        )
        speedups += [
            out["speedup_per_candidate_vs_original"],
            out["cpu_speedup_per_candidate_vs_original"],
        ]
    out["meets_target"] = min(speedups) >= TARGET_SPEEDUP
    return out


def bench_distance(repeats: int) -> dict[str, Any]:
    """Brute force vs cKDTree vs distance grid: 360 lidar points, one plan's query poses."""
    room = DemoConfig()
    state = RobotState(2.6, 1.6, 0.6, v=0.5, w=0.0)
    points = lidar_points(state, room, beams=360, max_range=12.0)
    plan = DWAPlanner().plan(state, room.goal, points)
    queries = plan.trajectories[:, :, :2].reshape(-1, 2)
    cfg = DWAConfig()
    cap = cfg.limits.radius + cfg.obstacle_influence + cfg.safety_margin

    def grid() -> np.ndarray:
        field = ObstacleField.covering(
            points, queries[:, 0], queries[:, 1], cap, cfg.grid_resolution
        )
        return field.distance(queries)

    methods = {
        "brute_force": lambda: nearest_distance_brute(points, queries),
        "ckdtree_build_and_query": lambda: nearest_distance_kdtree(points, queries),
        "grid_build_and_lookup": grid,
    }
    out: dict[str, Any] = {"points": len(points), "queries": len(queries)}
    for name, call in methods.items():
        ms = [_timed(call)[1] for _ in range(repeats)]
        out[name] = _stats(ms)
    exact = np.minimum(nearest_distance_brute(points, queries), cap)
    out["grid_max_error_m"] = round(float(np.max(np.abs(grid() - exact))), 4)
    out["grid_error_bound_m"] = round(cfg.grid_resolution * math.sqrt(2.0), 4)
    return out


def run_benchmark(
    textbook_path: str | None = None,
    runs: int = 3,
    textbook_states: int = 30,
    repeats: int = 20,
) -> dict[str, Any]:
    """Everything, as one JSON-able dict."""
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(name, "1")
    module = _load_textbook_file(textbook_path) if textbook_path is not None else None
    return {
        "benchmark": "vlm_social_nav.planner",
        "machine": machine_info(),
        "default_360_points": bench_default(runs),
        "textbook_problem": bench_textbook(textbook_states, repeats, textbook_path, module),
        "distance_methods": bench_distance(max(3, min(repeats, 20))),
        "argv": sys.argv[1:],
    }
