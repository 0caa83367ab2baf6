"""Simulator speed: world steps, a 300-step DWA episode without camera, rendered frames.

Targets (issue 4): a 300-step (30 s) episode with the DWA policy and no camera in under 3 s on
one core; a rendered 320x240 frame in under 10 ms. Prints one JSON object.

    MUJOCO_GL=egl python benchmarks/sim.py [--steps 300] [--frames 100]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("MESA_SHADER_CACHE_DIR", tempfile.mkdtemp(prefix="vsn-mesa-"))
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

from vlm_social_nav.machine import cpu_model  # noqa: E402
from vlm_social_nav.perception.base import make_detector  # noqa: E402
from vlm_social_nav.policies.base import make_policy  # noqa: E402
from vlm_social_nav.sim.scenario import load_scenario  # noqa: E402
from vlm_social_nav.sim.world import World  # noqa: E402
from vlm_social_nav.types import Command  # noqa: E402

SCENARIOS = ("frontal_approach", "frontal_gesture", "intersection", "narrow_doorway",
             "open_crowd")


def pin_to_one_core() -> tuple[int | None, set[int] | None]:
    """Run on one CPU core (the episode target is per core): (the core, the previous set)."""
    try:
        before = os.sched_getaffinity(0)
        core = min(before)
        os.sched_setaffinity(0, {core})
        return core, before
    except (AttributeError, OSError):
        return None, None


def unpin(cores: set[int] | None) -> None:
    if cores:
        os.sched_setaffinity(0, cores)


def world_step_ms(name: str, steps: int) -> float:
    """Median world.step() time with a constant command [ms]."""
    world = World(load_scenario(name))
    world.reset(0)
    times = []
    for _ in range(steps):
        t = time.perf_counter()
        world.step(Command(0.3, 0.05))
        times.append(time.perf_counter() - t)
    return float(np.median(times) * 1e3)


def dwa_episode(name: str, steps: int) -> dict:
    """`steps` ticks of world + DWA policy (no camera), whatever the outcome [s]."""
    world = World(load_scenario(name))
    policy = make_policy("dwa")
    policy.reset(0)
    obs = world.reset(0)
    start = time.perf_counter()
    for _ in range(steps):
        obs = world.step(policy.act(obs))
    wall = time.perf_counter() - start
    policy.close()
    return {"wall_s": wall, "steps_per_s": steps / wall}


def render_ms(name: str, frames: int) -> dict:
    """Median time per rendered camera frame, and per ground-truth detection [ms]."""
    world = World(load_scenario(name))
    obs = world.reset(0)
    obs.image()  # first frame creates the GL context
    render, proj, seg = [], [], []
    projection = make_detector("ground_truth", source="projection")
    segmentation = make_detector("ground_truth", source="segmentation")
    for _ in range(frames):
        obs = world.step(Command(0.3, 0.0))
        t = time.perf_counter()
        frame = obs.image()
        render.append(time.perf_counter() - t)
        t = time.perf_counter()
        projection.detect(obs)
        proj.append(time.perf_counter() - t)
        t = time.perf_counter()
        segmentation.detect(obs)
        seg.append(time.perf_counter() - t)
    cam = world.config.camera
    world.close()
    return {
        "size": f"{frame.shape[1]}x{frame.shape[0]}",
        "antialias_samples": cam.antialias_samples,
        "render_ms_p50": float(np.median(render) * 1e3),
        "render_ms_p95": float(np.percentile(render, 95) * 1e3),
        "gt_projection_ms_p50": float(np.median(proj) * 1e3),
        "gt_segmentation_ms_p50": float(np.median(seg) * 1e3),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--frames", type=int, default=100)
    args = parser.parse_args()
    core, all_cores = pin_to_one_core()
    result = {
        "machine": {
            "cpu": cpu_model(),
            "cpus_visible": os.cpu_count(),
            "pinned_core": core,
            "load_avg_1m": os.getloadavg()[0],
            "mujoco_gl": os.environ["MUJOCO_GL"],
        },
        "world_step_ms_p50": {n: world_step_ms(n, args.steps) for n in SCENARIOS},
        "dwa_episode_no_camera": {n: dwa_episode(n, args.steps) for n in SCENARIOS},
        "camera_one_core": {n: render_ms(n, args.frames)
                            for n in ("frontal_approach", "open_crowd")},
    }
    # llvmpipe (Mesa's software GL) renders with one thread per visible core
    unpin(all_cores)
    result |= {
        "camera_all_cores": {n: render_ms(n, args.frames)
                             for n in ("frontal_approach", "open_crowd")},
        "targets": {"dwa_episode_300_steps_s": 3.0, "render_320x240_ms": 10.0},
    }
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
