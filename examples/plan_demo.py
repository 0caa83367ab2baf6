"""The planner alone: a robot crosses a small room with point obstacles to a goal.

    python examples/plan_demo.py --out out/demo [--config dwa.yaml] [--max-steps 600]

Writes OUT/plan_demo.png (the path, and the candidate fans at a few steps) and
OUT/summary.json (reached, steps, ms per plan), and prints the summary. `--config` takes a
YAML/JSON file of DWAConfig fields (docs/planner.md).

`simulate` is a minimal closed loop (perfect velocity tracking, the rollout's own unicycle
step) that the planner benchmark (benchmarks/planner.py) and the planner tests drive too;
`run_demo` adds the room, `draw_demo` the picture. Only the installed package is imported.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from vlm_social_nav.io import (
    InputError,
    atomic_path,
    load_yaml_mapping,
    validate_model,
    write_json_atomic,
)
from vlm_social_nav.planner import DWAConfig, DWAPlanner, Plan
from vlm_social_nav.types import Advice, Command, RobotState


class DemoConfig(BaseModel):
    """The demo room and run. Defaults: an 8 m x 5 m room with six pillars."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    room: tuple[float, float] = Field((8.0, 5.0), description="room width and depth [m]")
    start: tuple[float, float, float] = Field(
        (0.7, 0.7, 0.0), description="start pose x [m], y [m], theta [rad]"
    )
    goal: tuple[float, float] = Field((7.3, 4.3), description="goal position [m]")
    pillars: tuple[tuple[float, float], ...] = Field(
        ((2.0, 1.2), (2.4, 2.6), (3.8, 2.0), (4.6, 3.6), (5.6, 2.4), (6.4, 3.4)),
        description="centres of the round pillars [m]",
    )
    pillar_radius: float = Field(0.15, gt=0, description="pillar radius [m]")
    point_spacing: float = Field(0.05, gt=0, description="spacing of wall and pillar points [m]")
    max_steps: int = Field(600, ge=1, description="give up after this many control periods [-]")
    goal_tolerance: float = Field(0.15, gt=0, description="reached within this distance [m]")
    snapshots: int = Field(4, ge=0, description="candidate fans drawn along the way [-]")


def room_points(config: DemoConfig) -> np.ndarray:
    """(N, 2) points on the walls and on the pillars' outlines, world frame [m]."""
    width, depth = config.room
    h = config.point_spacing
    xs = np.arange(0.0, width + h / 2, h)
    ys = np.arange(0.0, depth + h / 2, h)
    walls = [
        np.stack([xs, np.zeros_like(xs)], axis=1),
        np.stack([xs, np.full_like(xs, depth)], axis=1),
        np.stack([np.zeros_like(ys), ys], axis=1),
        np.stack([np.full_like(ys, width), ys], axis=1),
    ]
    n = max(8, math.ceil(2 * math.pi * config.pillar_radius / h))
    a = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    ring = config.pillar_radius * np.stack([np.cos(a), np.sin(a)], axis=1)
    pillars = [ring + np.asarray(c) for c in config.pillars]
    return np.concatenate(walls + pillars, axis=0)


def unicycle_step(state: RobotState, command: Command, dt: float) -> RobotState:
    """The state after applying `command` for dt (same discretisation as the rollout)."""
    theta = state.theta + command.w * dt
    return RobotState(
        x=state.x + command.v * dt * math.cos(theta),
        y=state.y + command.v * dt * math.sin(theta),
        theta=math.atan2(math.sin(theta), math.cos(theta)),
        v=command.v,
        w=command.w,
    )


@dataclass
class SimResult:
    """One closed-loop run."""

    states: list[RobotState]  # including the start
    reached: bool
    collided: bool
    plan_ms: list[float]  # wall time of each plan() [ms]
    plans: dict[int, Plan] = field(default_factory=dict)  # step -> plan, at the snapshot steps
    min_distance: float = math.inf  # closest approach of the robot centre to any point [m]

    @property
    def steps(self) -> int:
        return len(self.states) - 1

    @property
    def path(self) -> np.ndarray:
        return np.array([[s.x, s.y] for s in self.states])


def simulate(
    planner: DWAPlanner,
    start: RobotState,
    goal: tuple[float, float],
    obstacles: np.ndarray,
    max_steps: int,
    goal_tolerance: float,
    advice: Advice | None = None,
    snapshot_steps: tuple[int, ...] = (),
) -> SimResult:
    """Drive `planner` from `start` until the goal, a collision or `max_steps`."""
    dt = planner.config.dt
    radius = planner.config.limits.radius
    state = start
    result = SimResult(states=[start], reached=False, collided=False, plan_ms=[])
    for step in range(max_steps):
        if math.hypot(goal[0] - state.x, goal[1] - state.y) <= goal_tolerance:
            result.reached = True
            break
        t0 = time.perf_counter()
        plan = planner.plan(state, goal, obstacles, advice)
        result.plan_ms.append((time.perf_counter() - t0) * 1e3)
        if step in snapshot_steps:
            result.plans[step] = plan
        state = unicycle_step(state, plan.command, dt)
        result.states.append(state)
        if len(obstacles):
            d = float(np.min(np.hypot(obstacles[:, 0] - state.x, obstacles[:, 1] - state.y)))
            result.min_distance = min(result.min_distance, d)
            if d < radius:
                result.collided = True
                break
    else:
        result.reached = math.hypot(goal[0] - state.x, goal[1] - state.y) <= goal_tolerance
    return result


def run_demo(
    config: DemoConfig | None = None, planner_config: DWAConfig | None = None
) -> tuple[SimResult, np.ndarray]:
    """Run the demo room; returns the run and the obstacle points."""
    config = config if config is not None else DemoConfig()
    planner = DWAPlanner(planner_config)
    points = room_points(config)
    start = RobotState(*config.start)
    # snapshots spread over the expected run: straight-line time at full speed, plus slack
    span = math.dist(config.start[:2], config.goal) / planner.config.limits.max_speed
    expected = max(1, round(1.3 * span / planner.config.dt))
    n = max(1, config.snapshots)
    steps = tuple(round((i + 0.5) * expected / n) for i in range(config.snapshots))
    result = simulate(
        planner,
        start,
        config.goal,
        points,
        config.max_steps,
        config.goal_tolerance,
        snapshot_steps=steps,
    )
    return result, points


def summary(result: SimResult) -> dict[str, object]:
    """The JSON summary of a run."""
    return {
        "reached": result.reached,
        "collided": result.collided,
        "steps": result.steps,
        "median_ms_per_plan": float(np.median(result.plan_ms)) if result.plan_ms else None,
        "p90_ms_per_plan": float(np.percentile(result.plan_ms, 90)) if result.plan_ms else None,
        "min_clearance_m": None if math.isinf(result.min_distance) else result.min_distance,
    }


def draw_demo(
    result: SimResult, points: np.ndarray, goal: tuple[float, float], radius: float, path: str
) -> None:
    """PNG of the path and, at the snapshot steps, the candidate fan (grey: inadmissible)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5.5), dpi=110)
    ax.plot(points[:, 0], points[:, 1], ".", color="black", markersize=2, label="obstacle points")
    for step, plan in sorted(result.plans.items()):
        poses = plan.trajectories[:, :, :2]
        fan = poses[:: max(1, len(poses) // 120)]
        ok = plan.admissible[:: max(1, len(poses) // 120)]
        for traj, good in zip(fan, ok, strict=True):
            ax.plot(traj[:, 0], traj[:, 1], color="tab:green" if good else "0.7", lw=0.5)
        best = plan.trajectory
        ax.plot(best[:, 0], best[:, 1], color="tab:red", lw=1.5)
        s = result.states[step]
        ax.annotate(f"t={step * plan.rollout.dt:.1f}s", (s.x, s.y), fontsize=7)
    path_xy = result.path
    ax.plot(path_xy[:, 0], path_xy[:, 1], color="tab:blue", lw=2, label="robot path")
    start = result.states[0]
    ax.add_patch(plt.Circle((start.x, start.y), radius, color="tab:blue", alpha=0.3))
    ax.plot(*goal, marker="*", color="gold", markersize=14, markeredgecolor="k", label="goal")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("DWA planner demo: path and candidate fans (green: admissible, red: chosen)")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def load_planner_config(path: str | Path) -> DWAConfig:
    """A DWAConfig from a YAML or JSON file of its fields; InputError naming file and field."""
    return validate_model(DWAConfig, load_yaml_mapping(path, "DWAConfig"), str(path))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, type=Path, help="output folder (created)")
    parser.add_argument("--config", help="YAML/JSON file of DWAConfig fields (default: defaults)")
    parser.add_argument("--max-steps", type=int, default=600, help="control periods [-]")
    args = parser.parse_args(argv)
    if args.max_steps < 1:
        parser.error("--max-steps must be >= 1")
    try:
        planner_config = load_planner_config(args.config) if args.config else DWAConfig()
    except InputError as exc:
        parser.exit(2, f"error: {exc}\n")
    demo = DemoConfig(max_steps=args.max_steps)
    result, points = run_demo(demo, planner_config)
    report = summary(result)
    png = args.out / "plan_demo.png"
    report["png"] = str(png)
    with atomic_path(png) as tmp:
        draw_demo(result, points, demo.goal, planner_config.limits.radius, str(tmp))
    write_json_atomic(args.out / "summary.json", report, indent=2)
    print(json.dumps(report))


if __name__ == "__main__":
    main()
