"""The scenario suite behind Table I (`vsn bench`): every scenario x policy x seed, in parallel
processes.

    for scenario in scenarios, policy in policies, seed in 0..runs-1:
        record = run_episode(scenario, fresh policy, seed)     # in a worker process
        row = the judge's verdict, metrics + questionnaire proxy of the record
    results.json, episodes.csv, table.md, trajectories_<scenario>.png, video_<scenario>.mp4

Each episode gets a freshly built policy, so an episode is a pure function of (scenario,
policy options, seed) whatever the number of worker processes or the order they run in, and
a rerun gives the same results.json byte for byte. Wall-clock timing goes to timing.json.
"""

from __future__ import annotations

import csv
import io
import math
import os
import time
from collections.abc import Callable, Sequence
from contextlib import closing
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from vlm_social_nav.eval import metrics as m
from vlm_social_nav.eval import questionnaire as q
from vlm_social_nav.eval.config import MetricsConfig
from vlm_social_nav.eval.judge import collision_step
from vlm_social_nav.eval.stats import mean_ci, wilson_ci
from vlm_social_nav.io import write_json_atomic, write_text_atomic

SCENARIOS = ("frontal_approach", "frontal_gesture", "intersection", "narrow_doorway")
POLICIES = ("dwa", "bc", "vlm_social_nav")
RENDER_ENV = {  # offscreen rendering, no hubs: set in every worker before mujoco is imported
    "MUJOCO_GL": "egl",
    "PYOPENGL_PLATFORM": "egl",
    "HF_HUB_OFFLINE": "1",
    "TRANSFORMERS_OFFLINE": "1",
    "YOLO_OFFLINE": "1",
    "YOLO_AUTOINSTALL": "0",
}


class BenchConfig(BaseModel):
    """What `vsn bench` runs."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    scenarios: tuple[str, ...] = Field(SCENARIOS, description="scenario names or YAML paths")
    policies: tuple[str, ...] = Field(POLICIES, description="registered policy names")
    runs: int = Field(21, ge=1, description="episodes per scenario and policy: seeds 0..runs-1")
    vlm: str = Field("oracle", description="VLM spec of the vlm_social_nav policy")
    bc_weights: str | None = Field(None, description="BC weights; None: the shipped model")
    jobs: int = Field(0, ge=0, description="worker processes; 0 = one per CPU core")
    video: bool = Field(True, description="one video per scenario (seed 0) of video_policy")
    video_policy: str = Field(
        "vlm_social_nav", description="the policy filmed (when it is among `policies`)"
    )
    video_size: tuple[int, int] = Field(
        (640, 272), description="video width, height [px] (multiples of 16; smaller is faster)"
    )
    metrics: MetricsConfig = Field(default_factory=MetricsConfig)
    executor: str = Field(
        "local", description="where episodes run: local (processes here) or ray (Ray tasks)"
    )
    ray_address: str | None = Field(
        None, description="HOST:PORT of a Ray head (executor ray); None: a local head"
    )


def scenario_name(scenario: str) -> str:
    """The name the records carry: the scenario file's `name`, not its file name."""
    from vlm_social_nav.sim.scenario import load_scenario

    return load_scenario(scenario).name


def policy_options(policy: str, vlm: str, bc_weights: str | None) -> dict[str, Any]:
    """The make_policy options a bench policy gets: `vlm` and `bc_weights` where its options
    model has that field (`bc_weights` only when given, else the policy's default)."""
    from vlm_social_nav.policies.base import policy_options_model

    fields = policy_options_model(policy).model_fields
    options: dict[str, Any] = {}
    if "vlm" in fields:
        options["vlm"] = vlm
    if "bc_weights" in fields and bc_weights is not None:
        options["bc_weights"] = bc_weights
    return options


# -- the worker side --------------------------------------------------------------------------


def _init_worker() -> None:
    """A worker's environment, before mujoco is imported: offscreen rendering, no hubs, one
    BLAS thread (the workers are the parallelism). Run once per local worker process and at the
    start of every Ray task (idempotent: setdefault keeps what the user set)."""
    for key, value in RENDER_ENV.items():
        os.environ.setdefault(key, value)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("MESA_SHADER_CACHE_DIR", str(Path.home() / ".cache" / "vsn-mesa"))


def episode_row(record: Any, config: MetricsConfig) -> dict[str, Any]:
    """The CSV row of one episode: identifiers, the world's termination, every metric (the
    judged outcome first), the questionnaire proxy."""
    row: dict[str, Any] = {
        "scenario": record.scenario,
        "policy": record.policy,
        "seed": record.seed,
        "termination": record.termination,
        "steps": len(record.steps),
    }
    row.update(m.compute_metrics(record, config))
    row.update(q.score_items(record))
    row["questionnaire_proxy"] = q.questionnaire_score(record)
    return row


def trajectory(record: Any) -> dict[str, Any]:
    """What the trajectory plot needs: the robot's path and the people's, plus the map."""
    people: dict[int, list[list[float]]] = {}
    for s in record.steps:
        for p in s.pedestrians:
            people.setdefault(p.id, []).append([p.x, p.y])
    return {
        "robot": [[s.x, s.y] for s in record.steps],
        "people": list(people.values()),
        "walls": [list(w) for w in record.walls],
        "doors": record.doors,
        "start": list(record.start),
        "goal": list(record.goal),
        "outcome": None,
    }


def run_task(task: dict[str, Any]) -> dict[str, Any]:
    """One episode in a worker: returns its row and trajectory (and writes a video if asked)."""
    _init_worker()
    from vlm_social_nav.eval.runner import EpisodeRunner
    from vlm_social_nav.eval.video import VideoConfig
    from vlm_social_nav.policies.base import make_policy

    tick = time.perf_counter()
    policy = make_policy(task["policy"], **task["options"])
    video = task.get("video")
    try:
        width, height = task.get("video_size", (640, 272))
        runner = EpisodeRunner(
            task["scenario"],
            policy,
            render_video=video is not None,
            video_path=video,
            video_config=VideoConfig(width=width, height=height),
        )
        record = runner.run(task["seed"])
    finally:
        policy.close()
    config = MetricsConfig(**task["metrics"])
    row = episode_row(record, config)
    path = trajectory(record)
    path["outcome"] = row["outcome"]
    path["collision_at"] = collision_step(record, config)
    return {
        "row": row,
        "trajectory": path,
        "wall_s": time.perf_counter() - tick,
        "video": task.get("video"),
    }


# -- aggregation ------------------------------------------------------------------------------


def _clean(value: Any) -> Any:
    """NaN -> None (JSON has no NaN), numpy scalars -> Python, rounded to 6 significant."""
    if isinstance(value, float) or hasattr(value, "dtype"):
        v = float(value)
        return None if math.isnan(v) or math.isinf(v) else float(f"{v:.6g}")
    return value


def summarize(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """One scenario x policy cell of results.json: n, rates in %, every metric's mean."""
    n = len(rows)
    out: dict[str, Any] = {"n": n}
    for label in ("success", "collision", "timeout"):
        k = sum(int(r[label]) for r in rows)
        lo, hi = wilson_ci(k, n)
        out[f"{label}_rate"] = _clean(100.0 * k / n if n else math.nan)
        out[f"{label}_rate_ci95"] = [_clean(100 * lo), _clean(100 * hi)]
    for name in (*m.NUMERIC_METRICS, "questionnaire_proxy"):
        if name in ("success", "collision", "timeout"):
            continue
        mean, lo, hi = mean_ci([r[name] for r in rows])
        out[name] = _clean(mean)
        out[f"{name}_ci95"] = [_clean(lo), _clean(hi)]
    return out


def aggregate(rows: Sequence[dict[str, Any]], config: BenchConfig) -> dict[str, Any]:
    """results.json: {"scenarios": {SCENARIO: {POLICY: summary}}, "config": ...}."""
    scenarios: dict[str, dict[str, Any]] = {}
    for sc in config.scenarios:
        name = scenario_name(sc)
        scenarios[name] = {}
        for pol in config.policies:
            cell = [r for r in rows if r["scenario"] == name and r["policy"] == pol]
            cell.sort(key=lambda r: r["seed"])
            scenarios[name][pol] = summarize(cell)
    return {
        "scenarios": scenarios,
        "config": {
            "scenarios": list(config.scenarios),
            "policies": list(config.policies),
            "runs": config.runs,
            "seeds": [0, config.runs - 1],
            "vlm": config.vlm,
            "bc_weights": config.bc_weights or "shipped default",
            "metrics": config.metrics.model_dump(),
        },
        "questionnaire": q.LABEL,
    }


def write_csv(rows: Sequence[dict[str, Any]], path: Path) -> None:
    """episodes.csv, one row per episode in (scenario, policy, seed) order, atomically."""
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    order = sorted(rows, key=lambda r: (r["scenario"], r["policy"], r["seed"]))
    text = io.StringIO(newline="")
    writer = csv.DictWriter(text, fieldnames=keys)
    writer.writeheader()
    for r in order:
        writer.writerow({k: ("" if _clean(r.get(k)) is None else _clean(r.get(k))) for k in keys})
    write_text_atomic(path, text.getvalue())


def write_json(data: Any, path: Path) -> None:
    """JSON with sorted keys and a final newline, atomically."""
    write_json_atomic(path, data)


# -- the driver -------------------------------------------------------------------------------


def make_tasks(config: BenchConfig, out: Path) -> list[dict[str, Any]]:
    """One task per episode, plus (config.video) one video episode per scenario."""
    tasks = []
    for sc in config.scenarios:
        for pol in config.policies:
            opts = policy_options(pol, config.vlm, config.bc_weights)
            for seed in range(config.runs):
                tasks.append(
                    {
                        "scenario": sc,
                        "policy": pol,
                        "seed": seed,
                        "options": opts,
                        "metrics": config.metrics.model_dump(),
                    }
                )
    if config.video and config.video_policy in config.policies:
        for sc in config.scenarios:
            name = scenario_name(sc)
            tasks.append(
                {
                    "scenario": sc,
                    "policy": config.video_policy,
                    "seed": 0,
                    "options": policy_options(config.video_policy, config.vlm, None),
                    "metrics": config.metrics.model_dump(),
                    "video": str(out / f"video_{name}.mp4"),
                    "video_size": list(config.video_size),
                }
            )
    return tasks


def run_tasks(
    tasks: Sequence[dict[str, Any]],
    jobs: int,
    progress: Callable[[int, int, dict[str, Any]], None] | None = None,
    executor: str = "local",
    address: str | None = None,
) -> list[dict[str, Any]]:
    """Run every task's episode (`run_task`) on `executor` (eval/executors.py: "local", `jobs`
    spawned processes or this one for jobs <= 1; "ray", Ray tasks on the cluster at `address`
    or a local head); results in task order. `progress(done, total, result)` is called once
    per task as it finishes."""
    from vlm_social_nav.eval.executors import make_executor

    runner = make_executor(executor, jobs, address, initializer=_init_worker)
    results: list[dict[str, Any] | None] = [None] * len(tasks)
    # the video tasks are the slowest: start them first so they do not finish last
    order = sorted(range(len(tasks)), key=lambda i: tasks[i].get("video") is None)
    # closing: a progress callback that raises still stops the workers (or the Ray head) now
    with closing(runner.run(run_task, [tasks[i] for i in order])) as finished:
        for done, (k, result) in enumerate(finished, 1):
            results[order[k]] = result
            if progress is not None:
                progress(done, len(tasks), result)
    return results  # type: ignore[return-value]


def run_bench(
    config: BenchConfig,
    out: str | Path,
    progress: Callable[[int, int, dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Run the benchmark and write every output file into `out`; returns results.json's data."""
    from vlm_social_nav.eval import report

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    jobs = config.jobs or os.cpu_count() or 1
    tasks = make_tasks(config, out)
    wall = time.perf_counter()
    done = run_tasks(tasks, jobs, progress, config.executor, config.ray_address)
    episodes = [d for d, t in zip(done, tasks, strict=True) if t.get("video") is None]
    rows = [d["row"] for d in episodes]
    results = aggregate(rows, config)
    write_json(results, out / "results.json")
    write_csv(rows, out / "episodes.csv")
    report.write_table(results, out / "table.md")
    files = report.scenario_files(results)
    for sc in results["scenarios"]:
        paths = {
            pol: [
                d["trajectory"]
                for d in episodes
                if d["row"]["scenario"] == sc and d["row"]["policy"] == pol
            ]
            for pol in config.policies
        }
        label = report.scenario_label(sc, files.get(sc))
        report.plot_trajectories(label, paths, out / f"trajectories_{sc}.png")
    timing = {
        "wall_s": round(time.perf_counter() - wall, 2),
        "jobs": jobs,
        "episodes": len(episodes),
        "videos": len(tasks) - len(episodes),
        "episode_wall_s_sum": round(sum(d["wall_s"] for d in episodes), 2),
        "cpu_count": os.cpu_count(),
    }
    write_json(timing, out / "timing.json")
    return results
