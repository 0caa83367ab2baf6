"""`vsn run` (one simulated episode) and `vsn scenarios` (the packaged scenarios)."""

from __future__ import annotations

import contextlib
import json
from collections import Counter
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from vlm_social_nav.cli.app import (
    app,
    check_out_dir,
    check_out_file,
    check_parent_writable,
    err_console,
    fail,
    one_line,
)
from vlm_social_nav.io import write_json_atomic
from vlm_social_nav.secrets import redact

if TYPE_CHECKING:
    from vlm_social_nav.eval.record import EpisodeRecord

VLM_SUMMARY_REASONS = 3  # failure kinds named in `vsn run`'s vlm line, most frequent first


def yaml_mapping(path: Path, option: str) -> dict:
    """A YAML file holding one mapping; a clear one-line error (and exit 2) otherwise."""
    from vlm_social_nav.io import InputError, load_yaml_mapping

    try:
        return load_yaml_mapping(path, f"{option} file")
    except InputError as exc:
        fail(f"{option}: {exc}")


@app.command("run")
def run_command(
    scenario: Annotated[
        str,
        typer.Option("--scenario", help="packaged scenario name (`vsn scenarios`) or a YAML path"),
    ],
    out: Annotated[Path, typer.Option("--out", help="output directory (created if missing)")],
    policy: Annotated[
        str, typer.Option("--policy", help="dwa | vlm_social_nav | bc (any registered policy)")
    ] = "dwa",
    vlm: Annotated[
        str | None,
        typer.Option(
            "--vlm",
            help="VLM spec for vlm_social_nav: oracle (default), openai:MODEL, hf:PATH, "
            "replay:FILE.jsonl",
        ),
    ] = None,
    rules: Annotated[
        str | None,
        typer.Option(
            "--rules",
            help="walking etiquette for vlm_social_nav: right-hand (default), left-hand or a "
            "rule YAML file (the oracle follows right-hand/left-hand)",
        ),
    ] = None,
    reflexes: Annotated[
        str | None,
        typer.Option(
            "--reflexes",
            help="vlm_social_nav's fast layer (beyond the paper: reflexes, pre-emption, eq. 3 "
            "at the answer's arrival, directions against the way): on (the default), or off "
            "(the paper's advisor exactly)",
        ),
    ] = None,
    policy_config: Annotated[
        Path | None,
        typer.Option(
            "--policy-config",
            help="YAML mapping of policy options (vlm, vlm_options, detector, advisor, prompt, "
            "planner; see docs/run.md); --vlm and --rules override it",
        ),
    ] = None,
    world_config: Annotated[
        Path | None,
        typer.Option(
            "--world-config", help="YAML mapping of WorldConfig fields (dt, camera, lidar, ...)"
        ),
    ] = None,
    seed: Annotated[
        int, typer.Option("--seed", min=0, help="episode seed (all random draws), >= 0")
    ] = 0,
    video: Annotated[
        bool, typer.Option("--video", help="also write DIR/episode.mp4 (Fig. 4 style)")
    ] = False,
    bag: Annotated[
        Path | None,
        typer.Option(
            "--bag",
            help="also record the episode as a rosbag2 directory BAG (must not exist): "
            "scan, odom, image, cmd_vel, advice (docs/ros.md)",
        ),
    ] = None,
    bag_format: Annotated[
        str,
        typer.Option(
            "--bag-format",
            help="storage of the --bag rosbag2: mcap (ROS 2's default since Iron) or sqlite3",
        ),
    ] = "mcap",
    rerun: Annotated[
        Path | None,
        typer.Option(
            "--rerun",
            help="also write a Rerun recording FILE.rrd: map, robot, people, lidar, camera "
            "frames that were rendered, DWA candidates, VLM prompts and answers (the viz "
            "extra; docs/run.md)",
        ),
    ] = None,
) -> None:
    """Run one episode and write DIR/episode.json (and DIR/episode.mp4 with --video).

    Wall-clock timing goes to DIR/timing.json, so episode.json is the same for the same
    (scenario, policy, vlm, seed).
    """
    from vlm_social_nav.eval.runner import EpisodeRunner
    from vlm_social_nav.policies.base import make_policy, policy_names, policy_options_model
    from vlm_social_nav.sim.scenario import load_scenario

    check_out_dir(out)
    try:
        scenario_obj = load_scenario(scenario)
    except (ValueError, FileNotFoundError, OSError) as exc:
        fail(exc)
    if policy not in policy_names():
        fail(f"--policy {policy!r} is unknown: allowed are {policy_names()}")
    if reflexes is not None and reflexes not in ("on", "off"):
        fail(f"--reflexes {reflexes!r}: allowed are 'on', 'off'")
    for flag, field, value in (
        ("--vlm", "vlm", vlm),
        ("--rules", "prompt", rules),
        ("--reflexes", "reflexes", reflexes),
    ):
        # a flag sets a policy option: accepted where the policy's options model has it
        if value is not None and field not in policy_options_model(policy).model_fields:
            having = [n for n in policy_names() if field in policy_options_model(n).model_fields]
            fail(f"{flag} applies to --policy {' or '.join(having)} only, not {policy!r}")
    if bag_format not in ("mcap", "sqlite3"):
        fail(f"--bag-format {bag_format!r}: allowed are 'mcap', 'sqlite3'")
    if bag is not None:
        check_parent_writable(bag.parent, "--bag", bag)
    if rerun is not None:
        check_rerun_path(rerun)
    world = None
    if world_config is not None:
        from vlm_social_nav.io import validate_model
        from vlm_social_nav.sim.world import WorldConfig

        mapping = yaml_mapping(world_config, "--world-config")
        try:
            world = validate_model(WorldConfig, mapping, f"--world-config {world_config}")
        except ValueError as exc:
            fail(exc)
    options = yaml_mapping(policy_config, "--policy-config") if policy_config else {}
    if vlm is not None:
        options["vlm"] = vlm
    if rules is not None:
        options["prompt"] = {**dict(options.get("prompt") or {}), "rules": rules}
    if reflexes is not None:
        options["reflexes"] = reflexes == "on"
    query_log = _default_query_log(policy, options, scenario_obj.name, seed, out)
    try:
        policy_obj = make_policy(policy, **options)
    except (TypeError, ValueError) as exc:
        where = f"--vlm {vlm!r}: " if vlm is not None else ""
        if policy_config is not None:
            where = f"--policy-config {str(policy_config)!r}: {where}"
        fail(f"{where}{one_line(exc)}")

    video_path = out / "episode.mp4" if video else None
    try:
        runner = EpisodeRunner(
            scenario_obj,
            policy_obj,
            world,
            render_video=video,
            video_path=video_path,
            policy_options=options,
        )
    except ValueError as exc:
        policy_obj.close()
        fail(exc)
    if bag is not None:
        from vlm_social_nav.ros.record import BagRecorder

        try:
            policy_obj = BagRecorder(policy_obj, bag, storage=bag_format)
        except ValueError as exc:
            policy_obj.close()
            fail(f"--bag {bag}: {one_line(exc)}")
        runner.policy = policy_obj
    out.mkdir(parents=True, exist_ok=True)
    with contextlib.ExitStack() as recordings:
        rerun_log = None
        if rerun is not None:
            from vlm_social_nav.viz.rerun_log import RerunLog

            rerun_log = recordings.enter_context(RerunLog(rerun))
            runner.observer = rerun_log
        try:
            record = runner.run(seed)
        except BaseException:
            if bag is not None:
                policy_obj.abort()  # no half-written bag
            raise
        finally:
            policy_obj.close()
        if rerun_log is not None:
            rerun_log.log_map(
                record.walls, record.doors, record.start, record.goal, record.robot_radius
            )
    record.save(out / "episode.json")
    write_json_atomic(out / "timing.json", runner.timing, newline=False)

    from vlm_social_nav.eval.judge import judge

    last = record.steps[-1]
    verdict = judge(record)
    if query_log is not None:
        typer.echo(f"queries of the non-deterministic VLM logged to {query_log} (replay:{out})")
    typer.echo(
        f"{record.scenario} policy={record.policy} seed={record.seed}: {verdict.reason} "
        f"(episode ended by {record.termination} at t={last.t:.1f} s, {len(record.steps)} "
        f"steps, {runner.timing['steps_per_s']:.0f} steps/s) -> {out / 'episode.json'}"
        + (f", {video_path}" if video_path else "")
        + (f", {rerun}" if rerun else "")
    )
    summary = vlm_summary(record)
    if summary is not None:
        line, every_query_failed = summary
        typer.echo(redact(line))
        if every_query_failed:
            err_console.print(
                "[bold yellow]warning:[/] every VLM query failed: the episode ran without the "
                "VLM's advice (plain DWA)",
                highlight=False,
                soft_wrap=True,
            )


def vlm_summary(record: EpisodeRecord) -> tuple[str, bool] | None:
    """`vlm: F of N queries failed (KIND: MESSAGE, ...)` from the episode's query events, and
    whether every query failed; None for a policy without a VLM (no query statistics). N counts
    the queries that finished (a query still in flight at the end is left out).

    The reasons are the failure kinds with the first message of each, most frequent first
    (at most `VLM_SUMMARY_REASONS`)."""
    stats = record.info.get("policy", {})
    if "queries" not in stats:
        return None
    failed = [q for step in record.steps for q in step.queries if q.event == "query_failed"]
    answered = [q for step in record.steps for q in step.queries if q.event == "query_answered"]
    n = len(failed) + len(answered)
    if n == 0:
        return "vlm: no queries (no social cue was seen)", False
    if not failed:
        return f"vlm: {n} queries, none failed", False
    kinds = Counter(q.kind or "error" for q in failed)
    first = {}
    for q in failed:
        first.setdefault(q.kind or "error", q.message or "")
    reasons = "; ".join(
        f"{count}x {kind}: {first[kind]}" if len(kinds) > 1 else f"{kind}: {first[kind]}"
        for kind, count in kinds.most_common(VLM_SUMMARY_REASONS)
    )
    return f"vlm: {len(failed)} of {n} queries failed ({reasons})", len(failed) == n


def check_rerun_path(path: Path) -> None:
    """--rerun FILE.rrd: rerun-sdk importable and FILE a new or replaceable .rrd file; one
    line and exit code 2 otherwise (before anything runs)."""
    from vlm_social_nav.io import InputError
    from vlm_social_nav.viz.rerun_log import import_rerun

    try:
        import_rerun()
    except InputError as exc:
        fail(exc)
    if path.suffix != ".rrd":
        fail(f"--rerun {str(path)!r}: a Rerun recording is a .rrd file (for example run.rrd)")
    if path.is_dir():
        fail(f"--rerun {str(path)!r} is a directory; give a .rrd file path")
    check_out_file(path, "--rerun")


def _default_query_log(
    policy: str, options: dict, scenario: str, seed: int, out: Path
) -> Path | None:
    """A run with a VLM that is not deterministic (`vlm.base.is_deterministic`: a real one)
    logs its queries to OUT/queries.jsonl unless the advisor options name a log: `--vlm
    replay:OUT` then reproduces the run exactly. `replay:DIR` becomes the episode's log in DIR.
    Sets the options in place; returns the log written by default, or None."""
    from vlm_social_nav.policies.base import policy_options_model
    from vlm_social_nav.vlm.base import is_deterministic
    from vlm_social_nav.vlm.replay import episode_log_name, resolve_replay_spec

    fields = policy_options_model(policy).model_fields
    if "vlm" not in fields:
        return None
    spec = options.get("vlm", fields["vlm"].default)
    try:
        options["vlm"] = resolve_replay_spec(spec, episode_log_name(scenario, policy, seed))
        if is_deterministic(options["vlm"]) or "advisor" not in fields:
            return None
    except ValueError as exc:
        fail(f"--vlm {spec!r}: {one_line(exc)}")
    advisor = dict(options.get("advisor") or {})
    if advisor.get("log_path"):
        return None
    log = out / "queries.jsonl"
    log.unlink(missing_ok=True)  # the log appends: a new run starts a new one
    options["advisor"] = {**advisor, "log_path": str(log)}
    return log


@app.command("scenarios")
def scenarios_command(
    as_json: Annotated[bool, typer.Option("--json", help="one JSON list, not a table")] = False,
    suite: Annotated[
        str | None,
        typer.Option("--suite", help="only this suite's: paper, francis or all (both)"),
    ] = None,
) -> None:
    """List the packaged scenarios: name, suite, expected social behaviour, timeout,
    description."""
    from rich.console import Console
    from rich.table import Table

    from vlm_social_nav.sim.scenario import load_scenario, scenario_names, suite_scenarios

    names = scenario_names()
    if suite is not None:
        try:
            names = suite_scenarios(suite)
        except ValueError as exc:
            fail(f"--suite: {exc}")
    rows = []
    for name in names:
        s = load_scenario(name)
        rows.append(
            {
                "name": s.name,
                "suite": s.suite,
                "expected": s.expected,
                "timeout": s.timeout,
                "pedestrians": len(s.pedestrians) + sum(g.members for g in s.groups),
                "description": s.description,
            }
        )
    if as_json:
        typer.echo(json.dumps(rows, indent=1))
        return
    table = Table()
    # names and expected values whole (a narrow terminal wraps the description instead)
    table.add_column("name", no_wrap=True)
    table.add_column("suite")
    table.add_column("expected", no_wrap=True)
    for header in ("timeout [s]", "people", "description"):
        table.add_column(header)
    for r in rows:
        table.add_row(
            r["name"],
            r["suite"],
            r["expected"],
            f"{r['timeout']:g}",
            str(r["pedestrians"]),
            r["description"],
        )
    Console().print(table)
