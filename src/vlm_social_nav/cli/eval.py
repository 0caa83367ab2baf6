"""`vsn bench` (the Table I benchmark) and `vsn sweep` (VLM latency / wrong-answer sweep)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from vlm_social_nav.cli.app import app, check_out_dir, err_console, fail


def _split(value: str, option: str) -> tuple[str, ...]:
    items = tuple(v.strip() for v in value.split(",") if v.strip())
    if not items:
        fail(f"{option} needs at least one comma-separated value")
    return items


def _floats(value: str, option: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in _split(value, option))
    except ValueError:
        fail(f"{option}={value!r}: expected comma-separated numbers, e.g. 0,1,2")


REFLEX_SETTINGS = {"on": True, "off": False}


def _reflexes_axis(value: str) -> tuple[bool, ...]:
    """--reflexes on|off|on,off -> the settings, in the order given, each once."""
    names = _split(value, "--reflexes")
    if any(n not in REFLEX_SETTINGS for n in names) or len(set(names)) != len(names):
        fail(f"--reflexes={value!r}: allowed: on, off or on,off (each once)")
    return tuple(REFLEX_SETTINGS[n] for n in names)


def _scenario_list(suite: str, scenarios: str | None) -> tuple[str, ...]:
    """The scenarios a bench or sweep runs: an explicit --scenarios list, else the suite's
    packaged scenarios (`sim.scenario.suite_scenarios`); an unknown suite is one line."""
    from vlm_social_nav.sim.scenario import suite_scenarios

    try:
        names = suite_scenarios(suite)
    except ValueError as exc:
        fail(f"--suite: {exc}")
    return _split(scenarios, "--scenarios") if scenarios is not None else tuple(names)


SuiteOption = Annotated[
    str,
    typer.Option(
        "--suite",
        help="the packaged scenarios to run: paper (the paper's four), francis (after Francis "
        "et al. 2023) or all (both); --scenarios replaces the list",
    ),
]


def _check_names(scenarios: tuple[str, ...], policies: tuple[str, ...] | None) -> None:
    from vlm_social_nav.policies.base import policy_names
    from vlm_social_nav.sim.scenario import load_scenario

    for sc in scenarios:
        try:
            load_scenario(sc)
        except (ValueError, FileNotFoundError) as exc:
            fail(f"--scenarios: {sc!r}: {exc}")
    if policies is not None:
        allowed = policy_names()
        for p in policies:
            if p not in allowed:
                fail(f"--policies: unknown policy {p!r}; allowed are {allowed}")


PolicyConfigOption = Annotated[
    list[str] | None,
    typer.Option(
        "--policy-config",
        help="POLICY=FILE: a YAML mapping of that policy's options (repeatable; see docs/eval.md)",
    ),
]
WorldConfigOption = Annotated[
    Path | None,
    typer.Option("--world-config", help="YAML mapping of WorldConfig fields (dt, camera, ...)"),
]
SetOption = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        help="KEY=VALUE override (repeatable): POLICY.FIELD... into a policy's options, e.g. "
        "vlm_social_nav.planner.gamma=0, or world.FIELD..., e.g. world.dt=0.1",
    ),
]
ResumeOption = Annotated[
    bool,
    typer.Option(
        "--resume",
        help="keep the episodes already in OUT/episodes (same configuration) and run the rest: "
        "finishes an interrupted bench or sweep",
    ),
]
# the two options `vsn bench` and `vsn sweep` share (eval/executors.py)
ExecutorOption = Annotated[
    str, typer.Option("--executor", help="where episodes run: local (processes) or ray")
]
RayAddressOption = Annotated[
    str | None, typer.Option("--ray-address", help="HOST:PORT of a Ray head; default: a local one")
]


def _check_executor(executor: str, ray_address: str | None) -> None:
    """Fail before anything is written: an unknown executor, an address the executor cannot
    take, Ray missing, or a Ray address where nothing answers (within a few seconds)."""
    from vlm_social_nav.eval import executors

    if executor not in executors.EXECUTORS:
        fail(
            f"--executor: unknown executor {executor!r}; allowed are {executors.EXECUTORS.names()}"
        )
    if ray_address is not None and executor != "ray":
        fail(f"--ray-address {ray_address}: needs --executor ray")
    try:
        if ray_address is not None:
            executors.check_address(ray_address)
        if executor == "ray":
            executors.import_ray(local_head=ray_address is None)
    except ValueError as exc:
        fail(exc)


class _Progress:
    """A rich progress bar fed by the bench's per-episode callback."""


def settings(
    policies: tuple[str, ...],
    policy_config: list[str] | None,
    world_config: Path | None,
    assignments: list[str] | None,
) -> tuple[dict[str, dict[str, Any]], dict[str, Any]]:
    """(policy options, world config) from --policy-config, --world-config and --set; a
    one-line error (exit 2) naming the file or --set, the field and the allowed fields."""
    from vlm_social_nav.eval.overrides import load_settings

    try:
        return load_settings(policies, policy_config or (), world_config, assignments or ())
    except ValueError as exc:
        fail(exc)


class _Progress:
    """The bench's per-episode callback: rich's progress bar on a terminal; plain lines
    otherwise (output redirected to a file or a pipe), one per finished episode, or one per
    `every` episodes when there are many (PLAIN_LINES lines in all)."""

    PLAIN_LINES = 100  # at most about this many progress lines when stdout is not a terminal

    def __init__(self, label: str, plain: bool | None = None):
        import sys

        self.label = label
        self.plain = not sys.stdout.isatty() if plain is None else plain
        self.bar: Any = None
        self.task = None
        if self.plain:
            return
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self.bar = Progress(
            TextColumn(label),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            TimeRemainingColumn(),
            TextColumn("{task.description}"),
        )

    def __enter__(self) -> _Progress:
        import time

        self.start = time.monotonic()
        if self.bar is not None:
            self.bar.__enter__()
        return self

    def __exit__(self, *exc: Any) -> None:
        if self.bar is not None:
            self.bar.__exit__(*exc)

    def __call__(self, done: int, total: int, result: dict[str, Any]) -> None:
        import time

        row = result["row"]
        what = f"{row['scenario']} {row['policy']} seed {row['seed']}: {row['outcome']}"
        if result.get("video"):
            what += " (video)"
        if self.plain:
            every = max(1, total // self.PLAIN_LINES)
            if done % every == 0 or done == total:
                elapsed = time.monotonic() - self.start
                typer.echo(f"{self.label} {done}/{total} {elapsed:.0f} s  {what}")
            return
        if self.task is None:
            self.task = self.bar.add_task("", total=total)
        self.bar.update(self.task, completed=done, description=what)


def _resume_command() -> str:
    """The command line that was run, with --resume: what finishes an interrupted run."""
    import shlex
    import sys

    args = [a for a in sys.argv[1:] if a != "--resume"]
    return "vsn " + " ".join(shlex.quote(a) for a in args) + " --resume"


def _run_survivably(run: Any, label: str) -> None:
    """Run a bench or sweep (`run(progress)`); an interrupt or a dying worker is one line on
    stderr naming what was kept and how to resume (exit 130 for SIGINT, 143 for SIGTERM, 2
    for a dead worker); a bad configuration is one line and exit 2."""
    from vlm_social_nav.eval.episodes import Interrupted, WorkerDied

    try:
        with _Progress(label) as progress:
            run(progress)
    except Interrupted as stop:
        err_console.print(
            f"interrupted ({stop.signal_name}): {stop.finished} of {stop.total} episodes "
            f"finished, kept in {stop.folder}; no results written. Resume with: "
            f"{_resume_command()}",
            highlight=False,
            soft_wrap=True,
            markup=False,
        )
        raise typer.Exit(143 if stop.signal_name == "SIGTERM" else 130) from None
    except WorkerDied as dead:
        fail(
            f"{dead} (killed, or out of memory); {dead.finished} of {dead.total} episodes "
            f"finished, kept in {dead.folder}; no results written. Resume with: "
            f"{_resume_command()}"
        )
    except ValueError as exc:
        fail(exc)


@app.command("bench")
def bench_command(
    out: Annotated[Path, typer.Option("--out", help="output directory (created if missing)")],
    suite: SuiteOption = "paper",
    scenarios: Annotated[
        str | None,
        typer.Option(
            "--scenarios", help="comma-separated scenario names or YAML paths (default: --suite's)"
        ),
    ] = None,
    policies: Annotated[
        str, typer.Option("--policies", help="comma-separated policies")
    ] = "dwa,bc,vlm_social_nav,vlm_social_nav_student",
    runs: Annotated[int, typer.Option("--runs", min=1, help="seeds 0..runs-1 per cell")] = 21,
    vlm: Annotated[str, typer.Option("--vlm", help="VLM spec for vlm_social_nav")] = "oracle",
    bc_weights: Annotated[
        Path | None,
        typer.Option("--bc-weights", help="BC weights (.npz/.pt); default: the shipped model"),
    ] = None,
    jobs: Annotated[int, typer.Option("--jobs", min=0, help="processes; 0 = CPU cores")] = 0,
    video: Annotated[
        bool, typer.Option("--video/--no-video", help="one vlm_social_nav video per scenario")
    ] = True,
    show: Annotated[bool, typer.Option("--print/--no-print", help="print table.md")] = True,
    resume: ResumeOption = False,
    policy_config: PolicyConfigOption = None,
    world_config: WorldConfigOption = None,
    assignments: SetOption = None,
    executor: ExecutorOption = "local",
    ray_address: RayAddressOption = None,
) -> None:
    """Run every scenario x policy x seed and write results.json, episodes.csv, table.md,
    trajectories_<scenario>.png and video_<scenario>.mp4 into OUT (timing in timing.json).

    Each episode is kept in OUT/episodes/ as it finishes (--resume finishes an interrupted
    bench); with a VLM that is not deterministic each episode's queries go to OUT/queries/,
    which --vlm replay:OUT replays."""
    from vlm_social_nav.eval.suite import BenchConfig, run_bench

    check_out_dir(out)
    sc, pol = _scenario_list(suite, scenarios), _split(policies, "--policies")
    _check_names(sc, pol)
    if bc_weights is not None and not bc_weights.is_file():
        fail(f"--bc-weights {bc_weights}: no such file")
    options, world = settings(pol, policy_config, world_config, assignments)
    _check_executor(executor, ray_address)
    config = BenchConfig(
        scenarios=sc,
        policies=pol,
        runs=runs,
        vlm=vlm,
        jobs=jobs,
        bc_weights=str(bc_weights) if bc_weights else None,
        video=video,
        policy_options=options,
        world_config=world,
        executor=executor,
        ray_address=ray_address,
    )
    _run_survivably(lambda progress: run_bench(config, out, progress, resume=resume), "bench")
    if show:
        typer.echo((out / "table.md").read_text())
    typer.echo(
        f"wrote {out}/results.json, episodes.csv, table.md, trajectories_*.png"
        + (", video_*.mp4" if video and config.video_policy in pol else "")
    )


@app.command("sweep")
def sweep_command(
    out: Annotated[Path, typer.Option("--out", help="output directory (created if missing)")],
    suite: SuiteOption = "paper",
    scenarios: Annotated[
        str | None,
        typer.Option("--scenarios", help="comma-separated scenarios (default: --suite's)"),
    ] = None,
    latencies: Annotated[
        str,
        typer.Option(
            "--latencies",
            help="VLM latencies, comma-separated: seconds, lognormal:MEDIAN_S:SIGMA or "
            "uniform:LO_S:HI_S (drawn per query), e.g. 3,lognormal:2.5:0.4",
        ),
    ] = "0,1,2,3,5",
    wrong_rates: Annotated[
        str, typer.Option("--wrong-rates", help="wrong-answer rates in [0, 1], comma-separated")
    ] = "0,0.1,0.3",
    reflexes: Annotated[
        str | None,
        typer.Option(
            "--reflexes",
            help="the reflexes axis: on, off or on,off (the policy option `reflexes` per "
            "cell); default: no axis, the policy's own default",
        ),
    ] = None,
    runs: Annotated[int, typer.Option("--runs", min=1, help="seeds per cell and scenario")] = 10,
    vlm: Annotated[str, typer.Option("--vlm", help="the VLM spec the faults wrap")] = "oracle",
    jobs: Annotated[int, typer.Option("--jobs", min=0, help="processes; 0 = CPU cores")] = 0,
    resume: ResumeOption = False,
    policy_config: PolicyConfigOption = None,
    world_config: WorldConfigOption = None,
    assignments: SetOption = None,
    executor: ExecutorOption = "local",
    ray_address: RayAddressOption = None,
) -> None:
    """vlm_social_nav's success and collision versus VLM latency and wrong-answer rate:
    OUT/sweep.json, sweep.csv, sweep.md, sweep.png."""
    from vlm_social_nav.eval.sweep import SweepConfig, canonical_latency, run_sweep

    check_out_dir(out)
    sc = _scenario_list(suite, scenarios)
    _check_names(sc, None)
    try:
        lat = tuple(canonical_latency(v) for v in _split(latencies, "--latencies"))
    except ValueError as exc:
        fail(f"--latencies={latencies!r}: {exc}")
    rates = _floats(wrong_rates, "--wrong-rates")
    for option, given, values in (
        ("--latencies", latencies, lat),
        ("--wrong-rates", wrong_rates, rates),
    ):
        if len(set(values)) != len(values):
            fail(f"{option}={given!r}: names a value twice")
    axis = None if reflexes is None else _reflexes_axis(reflexes)
    if any(not 0 <= r <= 1 for r in rates):
        fail(f"--wrong-rates={wrong_rates!r}: rates must be in [0, 1]")
    options, world = settings(("vlm_social_nav",), policy_config, world_config, assignments)
    _check_executor(executor, ray_address)
    config = SweepConfig(
        scenarios=sc,
        latencies=lat,
        wrong_rates=rates,
        reflexes=axis,
        runs=runs,
        inner=vlm,
        jobs=jobs,
        policy_options=options,
        world_config=world,
        executor=executor,
        ray_address=ray_address,
    )
    _run_survivably(lambda progress: run_sweep(config, out, progress, resume=resume), "sweep")
    typer.echo((out / "sweep.md").read_text())
    typer.echo(f"wrote {out}/sweep.json, sweep.csv, sweep.md, sweep.png")
