"""`vsn run` (one simulated episode) and `vsn scenarios` (the packaged scenarios)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from vlm_social_nav.cli.app import app, fail, one_line


def yaml_mapping(path: Path, option: str) -> dict:
    """A YAML file holding one mapping; a clear one-line error (and exit 2) otherwise."""
    import yaml

    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        fail(f"{option} {str(path)!r}: cannot read it ({exc.strerror or exc})")
    except yaml.YAMLError as exc:
        fail(f"{option} {str(path)!r}: not valid YAML: {one_line(exc)}")
    if data is None:
        return {}
    if not isinstance(data, dict):
        fail(f"{option} {str(path)!r}: expected a mapping of option names to values")
    return data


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
    seed: Annotated[int, typer.Option("--seed", help="episode seed (all random draws)")] = 0,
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
) -> None:
    """Run one episode and write DIR/episode.json (and DIR/episode.mp4 with --video).

    Wall-clock timing goes to DIR/timing.json, so episode.json is the same for the same
    (scenario, policy, vlm, seed).
    """
    from vlm_social_nav.eval.runner import EpisodeRunner
    from vlm_social_nav.policies.base import make_policy, policy_names, policy_options_model
    from vlm_social_nav.sim.scenario import load_scenario

    try:
        scenario_obj = load_scenario(scenario)
    except (ValueError, FileNotFoundError, OSError) as exc:
        fail(exc)
    if policy not in policy_names():
        fail(f"--policy {policy!r} is unknown: allowed are {policy_names()}")
    for flag, field, value in (("--vlm", "vlm", vlm), ("--rules", "prompt", rules)):
        # a flag sets a policy option: accepted where the policy's options model has it
        if value is not None and field not in policy_options_model(policy).model_fields:
            having = [n for n in policy_names() if field in policy_options_model(n).model_fields]
            fail(f"{flag} applies to --policy {' or '.join(having)} only, not {policy!r}")
    if bag_format not in ("mcap", "sqlite3"):
        fail(f"--bag-format {bag_format!r}: allowed are 'mcap', 'sqlite3'")
    world = None
    if world_config is not None:
        from vlm_social_nav.sim.world import WorldConfig

        try:
            world = WorldConfig(**yaml_mapping(world_config, "--world-config"))
        except (TypeError, ValueError) as exc:
            fail(f"--world-config {str(world_config)!r}: {one_line(exc)}")
    options = yaml_mapping(policy_config, "--policy-config") if policy_config else {}
    if vlm is not None:
        options["vlm"] = vlm
    if rules is not None:
        options["prompt"] = {**dict(options.get("prompt") or {}), "rules": rules}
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
    try:
        record = runner.run(seed)
    except BaseException:
        if bag is not None:
            policy_obj.abort()  # no half-written bag
        raise
    finally:
        policy_obj.close()
    record.save(out / "episode.json")
    timing = out / "timing.json"
    tmp = timing.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(runner.timing, indent=1, sort_keys=True))
    tmp.replace(timing)

    from vlm_social_nav.eval.judge import judge

    last = record.steps[-1]
    verdict = judge(record)
    typer.echo(
        f"{record.scenario} policy={record.policy} seed={record.seed}: {verdict.reason} "
        f"(episode ended by {record.termination} at t={last.t:.1f} s, {len(record.steps)} "
        f"steps, {runner.timing['steps_per_s']:.0f} steps/s) -> {out / 'episode.json'}"
        + (f", {video_path}" if video_path else "")
    )


@app.command("scenarios")
def scenarios_command(
    as_json: Annotated[bool, typer.Option("--json", help="one JSON list, not a table")] = False,
) -> None:
    """List the packaged scenarios: name, expected social behaviour, timeout, description."""
    from rich.console import Console
    from rich.table import Table

    from vlm_social_nav.sim.scenario import load_scenario, scenario_names

    rows = []
    for name in scenario_names():
        s = load_scenario(name)
        rows.append(
            {
                "name": s.name,
                "expected": s.expected,
                "timeout": s.timeout,
                "pedestrians": len(s.pedestrians),
                "description": s.description,
            }
        )
    if as_json:
        typer.echo(json.dumps(rows, indent=1))
        return
    table = Table("name", "expected", "timeout [s]", "people", "description")
    for r in rows:
        table.add_row(
            r["name"], r["expected"], f"{r['timeout']:g}", str(r["pedestrians"]), r["description"]
        )
    Console().print(table)
