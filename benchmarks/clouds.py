"""Benchmark of the planner on big obstacle clouds; prints one JSON object.

    python benchmarks/clouds.py [--sizes 1000 10000 100000 1000000] [--poses 4] [--plans 10]
                                [--old | --no-old]

The scene: a 20 m x 20 m room, a fifth of the points on its four walls, the rest uniform
inside, except within 1.5 m of the robot (a clearing: else a dense cloud leaves the robot
nothing but the safe stop); `--poses` seeded robot poses (position, heading, speed), each
with its own cloud and a fresh planner, `--plans` plans each (the navigation grid is rebuilt
on the first and every `path_refresh` = 10th plan: the p90 shows it). Per cloud size: median
/ p90 / max ms per plan() (wall and thread CPU), and, with `--old` (the default), the same
plans with the cut to the points near the robot and the near points' tree switched off (the
planner before planner.clouds; only its finite check is today's), the ratio and whether every
command was the same. Also timed alone: the input checks (np.asarray, np.isfinite) and the
cut (planner.clouds.crop_square).
"""

from __future__ import annotations

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
from collections.abc import Iterator  # noqa: E402
from contextlib import contextmanager  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

from planner import Timings, machine_info  # noqa: E402
from vlm_social_nav.planner import DWAConfig, DWAPlanner, distance, dwa  # noqa: E402
from vlm_social_nav.planner.clouds import crop_radius, crop_square  # noqa: E402
from vlm_social_nav.planner.window import dynamic_window, window_samples  # noqa: E402
from vlm_social_nav.types import RobotState  # noqa: E402

ROOM = 20.0  # side of the square room [m]
CLEARING = 1.5  # no clutter within this of the robot [m]
WALL_SHARE = 0.2  # share of the points on the walls [-]
TARGET_MEDIAN_MS = 10.0  # 10^6 points, median plan() time [ms]


def room_cloud(n: int, robot: tuple[float, float], seed: int) -> np.ndarray:
    """(n, 2) points: the room's four walls and uniform clutter off the robot's clearing."""
    rng = np.random.default_rng(seed)
    n_wall = int(n * WALL_SHARE)
    along = rng.uniform(0.0, ROOM, n_wall)
    side = rng.integers(0, 4, n_wall)
    x = np.where(side == 0, 0.0, np.where(side == 1, ROOM, along))
    y = np.where(side == 2, 0.0, np.where(side == 3, ROOM, along))
    clutter = np.zeros((0, 2))
    while len(clutter) < n - n_wall:
        more = rng.uniform(0.0, ROOM, (2 * (n - n_wall) + 16, 2))
        more = more[np.hypot(more[:, 0] - robot[0], more[:, 1] - robot[1]) > CLEARING]
        clutter = np.concatenate([clutter, more])
    points = np.concatenate([np.stack([x, y], axis=1), clutter[: n - n_wall]])
    return rng.permutation(points)


def robot_poses(count: int, seed: int = 0) -> list[tuple[RobotState, tuple[float, float]]]:
    """Seeded robot states (2 m off the walls, random heading and speed) and goals."""
    rng = np.random.default_rng(seed)
    poses = []
    for _ in range(count):
        x, y = rng.uniform(2.0, ROOM - 2.0, 2)
        state = RobotState(
            float(x),
            float(y),
            float(rng.uniform(-math.pi, math.pi)),
            v=float(rng.uniform(0.0, 0.7)),
            w=float(rng.uniform(-0.5, 0.5)),
        )
        goal = rng.uniform(1.0, ROOM - 1.0, 2)
        poses.append((state, (float(goal[0]), float(goal[1]))))
    return poses


@contextmanager
def whole_cloud() -> Iterator[None]:
    """The planner before planner.clouds: no cut, one tree of every point."""
    saved = dwa.obstacles_near, distance.LOCAL_TREE_POINTS
    dwa.obstacles_near = lambda points, *_: points
    distance.LOCAL_TREE_POINTS = 10**12
    try:
        yield
    finally:
        dwa.obstacles_near, distance.LOCAL_TREE_POINTS = saved


def time_plans(clouds: list[np.ndarray], poses: list, plans: int) -> tuple[Timings, list]:
    """Every pose's plans on its cloud, a fresh planner per pose; the commands."""
    timings = Timings()
    commands = []
    for points, (state, goal) in zip(clouds, poses, strict=True):
        planner = DWAPlanner(DWAConfig())
        for _ in range(plans):
            plan = timings.time(lambda s=state, g=goal, p=points, d=planner: d.plan(s, g, p))
            commands.append(plan.command)
    return timings, commands


def time_inputs(points: np.ndarray, state: RobotState, repeats: int) -> dict[str, Any]:
    """The input checks and the cut alone [ms, median]."""
    cfg = DWAConfig()
    v_values, _ = window_samples(dynamic_window(state, cfg.limits, cfg.dt), 21, 41)
    half = crop_radius(cfg, v_values)
    calls = {
        "asarray_ms": lambda: np.asarray(points, dtype=float),
        "isfinite_all_ms": lambda: np.isfinite(points).all(),
        "isfinite_per_row_ms (the check before)": lambda: np.all(np.isfinite(points), axis=1),
        "crop_square_ms": lambda: crop_square(points, (state.x, state.y), half),
    }
    out: dict[str, Any] = {}
    for name, call in calls.items():
        timings = Timings()
        for _ in range(repeats):
            timings.time(call)
        out[name] = round(float(np.median(timings.wall_ms)), 3)
    out["points_kept_by_the_cut"] = len(crop_square(points, (state.x, state.y), half))
    out["crop_half_side_m"] = round(half, 3)
    return out


def bench_size(n: int, poses: list, plans: int, old: bool) -> dict[str, Any]:
    clouds = [room_cloud(n, (s.x, s.y), seed=k) for k, (s, _) in enumerate(poses)]
    new, commands = time_plans(clouds, poses, plans)
    out: dict[str, Any] = {
        "points": n,
        "plans": len(new.wall_ms),
        **new.stats(),
        "max_ms": round(max(new.wall_ms), 3),
        "inputs": time_inputs(clouds[0], poses[0][0], repeats=max(5, plans)),
    }
    if old:
        with whole_cloud():
            before, old_commands = time_plans(clouds, poses, plans)
        out["old_path"] = {**before.stats(), "max_ms": round(max(before.wall_ms), 3)}
        out["speedup_median"] = round(before.stats()["median_ms"] / out["median_ms"], 1)
        out["same_commands"] = commands == old_commands
    return out


def run_benchmark(sizes: list[int], poses: int, plans: int, old: bool) -> dict[str, Any]:
    """Everything, as one JSON-able dict."""
    states = robot_poses(poses)
    results = [bench_size(n, states, plans, old) for n in sizes]
    out: dict[str, Any] = {
        "benchmark": "vlm_social_nav.planner on big clouds",
        "machine": machine_info(),
        "scene": f"{ROOM:g} m x {ROOM:g} m room, {WALL_SHARE:.0%} of the points on its walls, "
        f"the rest uniform, none within {CLEARING} m of the robot; {poses} seeded poses, "
        f"{plans} plans each, DWAConfig() defaults",
        "sizes": results,
        "target_median_ms_at_1e6": TARGET_MEDIAN_MS,
        "argv": sys.argv[1:],
    }
    million = [r for r in results if r["points"] == 10**6]
    if million:
        out["meets_target"] = million[0]["median_ms"] <= TARGET_MEDIAN_MS
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10**3, 10**4, 10**5, 10**6])
    parser.add_argument("--poses", type=int, default=4, help="robot poses (clouds) per size")
    parser.add_argument("--plans", type=int, default=10, help="plans per pose")
    parser.add_argument(
        "--old",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="also time the path before planner.clouds (the whole cloud)",
    )
    args = parser.parse_args(argv)
    for name in ("poses", "plans"):
        if getattr(args, name) < 1:
            parser.error(f"--{name} must be >= 1")
    if min(args.sizes) < 1:
        parser.error("--sizes must be >= 1")
    print(json.dumps(run_benchmark(args.sizes, args.poses, args.plans, args.old)))


if __name__ == "__main__":
    main()
