"""The scenario suite behind Table I (`vsn bench`): every scenario x policy x seed, in parallel
processes.

    for scenario in scenarios, policy in policies, seed in 0..runs-1:
        record = run_episode(scenario, fresh policy, seed)     # in a worker process
        row = the judge's verdict, metrics + questionnaire proxy of the record
    results.json, episodes.csv, table.md, trajectories_<scenario>.png, video_<scenario>.mp4

Each finished episode is kept at once in OUT/episodes/ (`eval/episodes.py`: `--resume`, a
clean stop on Ctrl-C, a dying worker named); with a VLM that is not deterministic
(`vlm.base.is_deterministic`) each episode's queries go to OUT/queries/NAME.jsonl, which
`--vlm replay:OUT` replays. results.json's layout and units are `eval/results_schema.py`'s.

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
from functools import partial
from pathlib import Path
from typing import Any

from pydantic import ConfigDict, Field

from vlm_social_nav.eval import episodes as ep
from vlm_social_nav.eval import metrics as m
from vlm_social_nav.eval import questionnaire as q
from vlm_social_nav.eval.config import MetricsConfig
from vlm_social_nav.eval.judge import collision_step
from vlm_social_nav.eval.stats import mean_ci, wilson_ci
from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.io import write_json_atomic, write_text_atomic

SCENARIOS = ("frontal_approach", "frontal_gesture", "intersection", "narrow_doorway")
# the student (issue 12) reads the camera at query moments: the one column that looks at pixels
POLICIES = ("dwa", "bc", "vlm_social_nav", "vlm_social_nav_student")
RENDER_ENV = {  # offscreen rendering, no hubs: set in every worker before mujoco is imported
    "MUJOCO_GL": "egl",
    "PYOPENGL_PLATFORM": "egl",
    "HF_HUB_OFFLINE": "1",
    "TRANSFORMERS_OFFLINE": "1",
    "YOLO_OFFLINE": "1",
    "YOLO_AUTOINSTALL": "0",
}


class BenchConfig(FiniteModel):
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
    policy_options: dict[str, dict[str, Any]] = Field(
        default_factory=dict,
        description="per policy, options merged over the bench's (`vlm`, `bc_weights`; a key "
        "given here wins): POLICY -> a mapping of its options model's fields, e.g. "
        "{vlm_social_nav: {planner: {gamma: 0}}} (--policy-config, --set); default {} (none)",
    )
    world_config: dict[str, Any] = Field(
        default_factory=dict,
        description="WorldConfig fields of every episode, e.g. {dt: 0.1} (--world-config, "
        "--set world.*); default {} (WorldConfig())",
    )

    executor: str = Field(
        "local", description="where episodes run: local (processes here) or ray (Ray tasks)"
    )
    ray_address: str | None = Field(
        None, description="HOST:PORT of a Ray head (executor ray); None: a local head"
    )


# The metrics that hold only for some expected behaviours (the scenario file's `expected`):
# reported there and left out (None in episodes.csv, absent from results.json) elsewhere.
PROTOCOL_METRICS: dict[str, tuple[str, ...]] = {
    "passing_side": ("pass_right", "stop_on_gesture"),
    "kept_right": ("pass_right", "stop_on_gesture"),
    "crossing_order": ("pass_behind_or_stop",),
    "passed_behind": ("pass_behind_or_stop",),
    "yielded_at_door": ("yield_at_door",),
    "door_conflict_time": ("yield_at_door",),
    "overtaking_side": ("overtake_left",),
    "overtook_left": ("overtake_left",),
    "overtaken_side": ("let_pass",),
    "between_group": ("avoid_group",),
    "went_first": ("proceed_on_gesture",),
}
# Yes/no metrics (0/1 per episode): summarized as `<name>_rate` in % with a Wilson interval.
RATE_METRICS = (
    *("success", "collision", "timeout", "kept_right", "passed_behind", "yielded_at_door"),
    *("overtook_left", "between_group", "went_first"),
)
# episodes.csv's columns, grouped; a column in no group (a new metric) comes last
COLUMN_GROUPS: dict[str, tuple[str, ...]] = {
    "identifiers": ("scenario", "policy", "seed"),
    "outcome": ("outcome", "success", "collision", "timeout", "termination", "steps"),
    "safety": ("min_person_distance", "min_time_to_collision", "intimate_space_percent"),
    "efficiency": (
        "time_to_goal",
        "path_length",
        "path_length_ratio",
        "path_irregularity",
        "cumulative_heading_change",
        "jerk",
        "time_not_moving",
    ),
    "social": (
        *("avg_person_distance", "personal_space_percent", "personal_space_time"),
        "pedestrian_delay",
    ),
    "protocol": tuple(PROTOCOL_METRICS),
    "vlm": ("vlm_queries", "advice_latency"),
    "questionnaire": (*(f"q{item.number}" for item in q.ITEMS), "questionnaire_proxy"),
}


def defined_for(name: str, expected: str | None) -> bool:
    """Whether metric `name` is reported for a scenario expecting `expected` (None: unknown,
    every metric)."""
    return expected is None or name not in PROTOCOL_METRICS or expected in PROTOCOL_METRICS[name]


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


def task_options(config: BenchConfig, policy: str, bc_weights: str | None) -> dict[str, Any]:
    """The make_policy options of `policy`'s episodes: the bench's (policy_options()) with the
    config's `policy_options[policy]` merged over them; ValueError, one line, when the
    policy's options model rejects them (before any episode runs)."""
    from vlm_social_nav.eval.overrides import check_policy_options

    options = {**policy_options(policy, config.vlm, bc_weights)}
    options.update(config.policy_options.get(policy, {}))
    check_policy_options(policy, options, f"policy_options of {policy}")
    return options


# -- the worker side --------------------------------------------------------------------------


def set_render_env() -> None:
    """RENDER_ENV into os.environ, each key only where the user has not set it (before mujoco
    is imported: the CLI commands that render, and every bench worker)."""
    for key, value in RENDER_ENV.items():
        os.environ.setdefault(key, value)


def _init_worker() -> None:
    """A worker's environment, before mujoco is imported: offscreen rendering, no hubs, one
    BLAS thread (the workers are the parallelism). Run once per local worker process and at the
    start of every Ray task (idempotent: setdefault keeps what the user set)."""
    ep.install_worker_signals()
    set_render_env()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("MESA_SHADER_CACHE_DIR", str(Path.home() / ".cache" / "vsn-mesa"))


def episode_row(record: Any, config: MetricsConfig) -> dict[str, Any]:
    """The CSV row of one episode: identifiers, the world's termination, every metric (the
    judged outcome first; a protocol check the scenario does not ask for is None), the
    questionnaire proxy."""
    row: dict[str, Any] = {
        "scenario": record.scenario,
        "policy": record.policy,
        "seed": record.seed,
        "termination": record.termination,
        "steps": len(record.steps),
    }
    for name, value in m.compute_metrics(record, config).items():
        row[name] = value if defined_for(name, record.expected) else None
    row.update(q.score_items(record))
    row["questionnaire_proxy"] = q.questionnaire_score(record)
    return row


def trajectory(record: Any, config: MetricsConfig | None = None) -> dict[str, Any]:
    """What the trajectory plot needs: the robot's path and the people's, the map, and the
    judge's marks: the outcome and the first collision (its step and kind: "person",
    "near_miss", "wall" or "simulator"; eval/judge.py first_collision)."""
    from vlm_social_nav.eval import judge

    config = config or MetricsConfig()
    people: dict[int, list[list[float]]] = {}
    for s in record.steps:
        for p in s.pedestrians:
            people.setdefault(p.id, []).append([p.x, p.y])
    hit = judge.first_collision(record, config)
    return {
        "robot": [[s.x, s.y] for s in record.steps],
        "people": list(people.values()),
        "walls": [list(w) for w in record.walls],
        "doors": record.doors,
        "start": list(record.start),
        "goal": list(record.goal),
        "outcome": judge.judge(record, config).outcome,
        "collision_at": None if hit is None else hit.step,
        "collision_kind": None if hit is None else hit.kind,
    }


def run_task(task: dict[str, Any]) -> dict[str, Any]:
    """One episode in a worker: returns its row and trajectory (and writes a video if asked)."""
    _init_worker()
    from vlm_social_nav.eval.runner import EpisodeRunner
    from vlm_social_nav.eval.video import VideoConfig
    from vlm_social_nav.policies.base import make_policy
    from vlm_social_nav.sim.world import WorldConfig

    ep.mark_started(task)
    tick = time.perf_counter()
    policy = make_policy(task["policy"], **task["options"])
    video = task.get("video")
    try:
        width, height = task.get("video_size", (640, 272))
        runner = EpisodeRunner(
            task["scenario"],
            policy,
            world_config=WorldConfig(**task.get("world", {})),
            policy_options=task["options"],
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
    ep.mark_finished(task)
    return {
        "key": task.get("key"),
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


def _defined(value: Any) -> bool:
    return value is not None and not (isinstance(value, float) and math.isnan(value))


def summarize(rows: Sequence[dict[str, Any]], expected: str | None = None) -> dict[str, Any]:
    """One scenario x policy cell of results.json (`eval/results_schema.py`): n; each yes/no
    metric (RATE_METRICS) as `<name>_rate` in % of the episodes where it is defined, with its
    Wilson 95% interval (and `<name>_n` for the protocol checks, defined in fewer episodes);
    every other numeric metric's mean with its Student-t 95% interval. A protocol metric the
    scenario's `expected` behaviour does not ask for is left out."""
    n = len(rows)
    out: dict[str, Any] = {"n": n}
    for name in (*m.NUMERIC_METRICS, "questionnaire_proxy"):
        if not defined_for(name, expected):
            continue
        if name in RATE_METRICS:
            values = [r.get(name) for r in rows if _defined(r.get(name))]
            k = sum(int(v) for v in values)
            lo, hi = wilson_ci(k, len(values))
            out[f"{name}_rate"] = _clean(100.0 * k / len(values) if values else math.nan)
            out[f"{name}_rate_ci95"] = [_clean(100 * lo), _clean(100 * hi)]
            if name in PROTOCOL_METRICS:
                out[f"{name}_n"] = len(values)
            continue
        mean, lo, hi = mean_ci([math.nan if r.get(name) is None else r[name] for r in rows])
        out[name] = _clean(mean)
        out[f"{name}_ci95"] = [_clean(lo), _clean(hi)]
    return out


def config_identity(config: BenchConfig) -> dict[str, Any]:
    """What decides a bench's results, hashed into its provenance: the config (less `jobs`,
    `executor`, `ray_address`, which change only where and how fast episodes run, and the video
    settings, which change only the videos) and each policy's resolved options."""
    return {
        "config": config.model_dump(
            mode="json",
            exclude={"jobs", "executor", "ray_address", "video", "video_size", "video_policy"},
        ),
        "policy_options": {p: task_options(config, p, config.bc_weights) for p in config.policies},
    }


def aggregate(rows: Sequence[dict[str, Any]], config: BenchConfig) -> dict[str, Any]:
    """results.json: {"scenarios": {SCENARIO: {POLICY: summary}}, "config": ...,
    "provenance": ...} (vlm_social_nav.provenance: no wall-clock value, so a rerun gives the
    same bytes)."""
    from vlm_social_nav.provenance import provenance
    from vlm_social_nav.sim.scenario import load_scenario

    scenarios: dict[str, dict[str, Any]] = {}
    for sc in config.scenarios:
        scenario = load_scenario(sc)
        name = scenario.name
        scenarios[name] = {}
        for pol in config.policies:
            cell = [r for r in rows if r["scenario"] == name and r["policy"] == pol]
            cell.sort(key=lambda r: r["seed"])
            scenarios[name][pol] = summarize(cell, scenario.expected)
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
            "policy_options": config.policy_options,
            "world_config": config.world_config,
        },
        "questionnaire": q.LABEL,
        "provenance": provenance(config_identity(config)),
    }


def csv_columns(rows: Sequence[dict[str, Any]], identifiers: Sequence[str] = ()) -> list[str]:
    """The columns of `rows` in COLUMN_GROUPS order, `identifiers` (a sweep's cell) first,
    then any column in no group, in the order first seen."""
    present = {k for r in rows for k in r}
    grouped = [*identifiers, *(k for group in COLUMN_GROUPS.values() for k in group)]
    keys = [k for k in dict.fromkeys(grouped) if k in present]
    for r in rows:
        keys += [k for k in r if k not in keys]
    return keys


def write_csv(rows: Sequence[dict[str, Any]], path: Path, identifiers: Sequence[str] = ()) -> None:
    """episodes.csv, one row per episode in (identifiers, scenario, policy, seed) order, the
    columns grouped (`csv_columns`), atomically; undefined values are empty."""
    keys = csv_columns(rows, identifiers)
    order = sorted(
        rows, key=lambda r: (*(r[k] for k in identifiers), r["scenario"], r["policy"], r["seed"])
    )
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


def episode_options(
    options: dict[str, Any], name: str, out: Path
) -> tuple[dict[str, Any], str | None]:
    """A policy's options for episode `name`, and its query log (None: none is written).

    `replay:DIR` becomes the episode's own log in DIR (`vlm.replay.resolve_replay_spec`); a
    VLM that is not deterministic (`vlm.base.is_deterministic`: a real one) gets the advisor's
    query log OUT/queries/NAME.jsonl, so the paid run can be replayed exactly.
    """
    from vlm_social_nav.vlm.base import is_deterministic
    from vlm_social_nav.vlm.replay import resolve_replay_spec

    spec = options.get("vlm")
    if spec is None:
        return options, None
    options = {**options, "vlm": resolve_replay_spec(spec, name)}
    if is_deterministic(options["vlm"]):
        return options, None
    log = out / ep.QUERIES_DIR / f"{name}.jsonl"
    options["advisor"] = {**dict(options.get("advisor") or {}), "log_path": str(log)}
    return options, str(log)


def make_tasks(config: BenchConfig, out: Path) -> list[dict[str, Any]]:
    """One task per episode, each with its policy's options (task_options) and the world
    config; with config.video, the seed-0 episode of `video_policy` in each scenario is
    filmed as it runs (its task has "video": the MP4's path; filming changes no episode: the
    camera frame of a step is the same whoever asks for it). Each task's "key" names its
    files: SCENARIO__POLICY__SEED. ValueError, one line, for options or a world config their
    models reject."""
    from vlm_social_nav.eval.overrides import check_world_config

    check_world_config(config.world_config, "world_config")
    tasks = []
    for sc in config.scenarios:
        name = scenario_name(sc)
        for pol in config.policies:
            opts = task_options(config, pol, config.bc_weights)
            for seed in range(config.runs):
                key = f"{name}__{pol}__{seed}"
                options, log = episode_options(opts, key, out)
                task = {
                    "key": key,
                    "scenario": sc,
                    "policy": pol,
                    "seed": seed,
                    "options": options,
                    "world": dict(config.world_config),
                    "metrics": config.metrics.model_dump(),
                    "query_log": log,
                }
                if config.video and pol == config.video_policy and seed == 0:
                    task["video"] = str(out / f"video_{name}.mp4")
                    task["video_size"] = list(config.video_size)
                tasks.append(task)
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
    # the filmed tasks are the slowest: start them first so they do not finish last
    order = sorted(range(len(tasks)), key=lambda i: tasks[i].get("video") is None)
    # closing: a progress callback that raises still stops the workers (or the Ray head) now
    with closing(runner.run(run_task, [tasks[i] for i in order])) as finished:
        for done, (k, result) in enumerate(finished, 1):
            results[order[k]] = result
            if progress is not None:
                progress(done, len(tasks), result)
    return results  # type: ignore[return-value]


BENCH_OUTPUTS = ("results.json", "episodes.csv", "table.md", "timing.json")


def run_bench(
    config: BenchConfig,
    out: str | Path,
    progress: Callable[[int, int, dict[str, Any]], None] | None = None,
    resume: bool = False,
) -> dict[str, Any]:
    """Run the benchmark and write every output file into `out`; returns results.json's data.

    Episodes are kept in OUT/episodes/ as they finish; `resume` skips those already there
    (same configuration). The files of BENCH_OUTPUTS are removed first and written only at
    the end. Raises episodes.Interrupted (SIGINT/SIGTERM), episodes.WorkerDied, and
    ValueError for a bad configuration or a resume over another one.
    """
    from vlm_social_nav.eval import report

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    jobs = config.jobs or os.cpu_count() or 1
    tasks = make_tasks(config, out)
    plots = tuple(f"trajectories_{scenario_name(sc)}.png" for sc in config.scenarios)
    session = ep.EpisodeSession(tasks, out, (*BENCH_OUTPUTS, *plots), resume=resume)
    wall = time.perf_counter()
    run = partial(run_tasks, executor=config.executor, address=config.ray_address)
    session.run(run, jobs, progress)
    with session.finishing():
        episodes = session.all_results()
        rows = [d["row"] for d in episodes]
        results = aggregate(rows, config)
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
            "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "wall_s": round(time.perf_counter() - wall, 2),
            "jobs": jobs,
            "episodes": len(episodes),
            "resumed": session.resumed,
            "videos": sum(t.get("video") is not None for t in tasks),
            "episode_wall_s_sum": round(sum(d["wall_s"] for d in episodes), 2),
            "cpu_count": os.cpu_count(),
        }
        write_json(timing, out / "timing.json")
        write_json(results, out / "results.json")  # last: its presence means complete
    return results
