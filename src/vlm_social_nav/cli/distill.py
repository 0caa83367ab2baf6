"""`vsn distill collect`, `vsn distill train`, `vsn distill eval`: the student advisor's data,
training and agreement with its teacher (issue 12, docs/distill.md)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Any

import typer

from vlm_social_nav.cli.app import app, check_out_dir, check_out_file, fail

distill_app = typer.Typer(
    help="Distil a VLM into a small student advisor: collect a teacher's answers, train, "
    "measure agreement.",
    no_args_is_help=True,
)
app.add_typer(distill_app, name="distill")


def parse_seeds(text: str, option: str = "--seeds") -> list[int]:
    """'A..B' (both included), 'A,B,C' or 'A' -> the seeds; ValueError naming `option`."""
    try:
        if ".." in text:
            first, _, last = text.partition("..")
            a, b = int(first), int(last)
            if b < a:
                raise ValueError
            return list(range(a, b + 1))
        seeds = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise ValueError(
            f"{option} {text!r}: give A..B (both included), A,B,C or A, whole numbers"
        ) from None
    if not seeds:
        raise ValueError(f"{option} {text!r}: none given")
    return seeds


def parse_names(text: str, option: str) -> list[str]:
    """'a,b' -> ['a', 'b']; ValueError naming `option` for an empty list."""
    names = [s.strip() for s in text.split(",") if s.strip()]
    if not names:
        raise ValueError(f"{option} {text!r}: no name given")
    return names


@distill_app.command("collect")
def collect_command(
    out: Annotated[Path, typer.Option("--out", help="dataset folder to write (must be new)")],
    teacher: Annotated[
        str, typer.Option("--teacher", help="the teacher's VLM spec (simulator: oracle)")
    ] = "oracle",
    scenarios: Annotated[
        str | None,
        typer.Option("--scenarios", help="comma-separated scenarios; default every packaged one"),
    ] = None,
    seeds: Annotated[
        str, typer.Option("--seeds", help="episode seeds: A..B (both included), A,B,C or A")
    ] = "0..5",
    random_scenes: Annotated[
        str | None,
        typer.Option(
            "--random-scenes",
            help="generated scenes A..B, A,B,C or A (sim.random_scenes), each at every seed; "
            "alone, instead of the packaged scenarios",
        ),
    ] = None,
    timeout: Annotated[
        float | None,
        typer.Option("--timeout", help="end each episode after SECONDS of simulated time"),
    ] = None,
    bag: Annotated[
        list[Path] | None,
        typer.Option(
            "--bag",
            help="a rosbag (rosbag2 folder or ROS 1 .bag; repeat for more): its frames "
            "through the replay-bag path, people by YOLO (--weights / --pose-weights)",
        ),
    ] = None,
    topics: Annotated[
        str | None,
        typer.Option("--topics", help="--bag: KIND=/topic,... for image, scan, odom, cmd_vel"),
    ] = None,
    scand: Annotated[
        bool, typer.Option("--scand", help="--bag: SCAND Jackal topic names (--topics wins)")
    ] = False,
    weights: Annotated[
        Path | None, typer.Option("--weights", help="--bag: YOLO detection weights (.pt)")
    ] = None,
    pose_weights: Annotated[
        Path | None, typer.Option("--pose-weights", help="--bag: YOLO pose weights (.pt)")
    ] = None,
    imgsz: Annotated[int, typer.Option("--imgsz", help="--bag: YOLO inference size [px]")] = 640,
    device: Annotated[
        str | None, typer.Option("--device", help="--bag: torch device (cpu, cuda:0)")
    ] = None,
    dt: Annotated[float, typer.Option("--dt", help="--bag: replay tick period [s]")] = 0.1,
    query_log: Annotated[
        Path | None,
        typer.Option(
            "--query-log",
            help="an advisor query log (JSONL written with advisor.log_images) instead of episodes",
        ),
    ] = None,
    policy_config: Annotated[
        Path | None,
        typer.Option(
            "--policy-config",
            help="YAML mapping of vlm_social_nav policy options (advisor, prompt, "
            "vlm_options, ...; not vlm: that is --teacher)",
        ),
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="replace an existing non-empty --out folder")
    ] = False,
) -> None:
    """Record the teacher's answer at every moment the advisor asks, as a dataset: the frame,
    the prompt, the ego state, the cues, the raw and parsed answer (docs/distill.md)."""
    from vlm_social_nav.distill.dataset import check_output

    sources = [name for name, given in (("--scenarios", scenarios is not None),
               ("--bag", bool(bag)), ("--query-log", query_log is not None)) if given]  # fmt: skip
    if len(sources) > 1:
        fail(f"{' and '.join(sources)}: give one source")
    check_out_dir(out)
    try:
        check_output(out, force)
        options = {} if policy_config is None else _policy_options(policy_config)
    except ValueError as exc:
        fail(exc)
    if bag:
        _collect_bags(bag, out, teacher, topics, scand, weights, pose_weights, imgsz, device, dt,
                      options, force)  # fmt: skip
        return
    if query_log is not None:
        from vlm_social_nav.distill.collect import collect_query_log

        try:
            data = collect_query_log(query_log, out, force=force)
        except ValueError as exc:
            fail(exc)
        typer.echo(json.dumps({"out": str(out), **data["counts"]}))
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    from vlm_social_nav.eval.suite import set_render_env

    set_render_env()

    from vlm_social_nav.distill.collect import CollectConfig, collect
    from vlm_social_nav.sim.scenario import load_scenario

    try:
        names = None if scenarios is None else parse_names(scenarios, "--scenarios")
        for name in names or ():
            load_scenario(name)  # a bad name is one line before the bar starts
        fields: dict[str, Any] = {
            "teacher": teacher,
            "seeds": parse_seeds(seeds),
            "policy_options": options,
        }
        if names is not None:
            fields["scenarios"] = names
        if random_scenes is not None:
            fields["random_scenes"] = parse_seeds(random_scenes, "--random-scenes")
            if min(fields["random_scenes"]) < 0:
                raise ValueError(f"--random-scenes {random_scenes!r}: indices must be >= 0")
            fields.setdefault("scenarios", [])
        if timeout is not None:
            if not (math.isfinite(timeout) and timeout > 0):
                raise ValueError(f"--timeout {timeout}: must be a positive number of seconds")
            fields["timeout_s"] = timeout
        config = CollectConfig(**fields)
    except ValueError as exc:
        fail(exc)
    columns = (TextColumn("collect"), BarColumn(), MofNCompleteColumn())
    try:
        with Progress(*columns, TextColumn("{task.description}")) as bar:
            scenes = len(config.scenarios) + len(config.random_scenes)
            task = bar.add_task("", total=scenes * len(config.seeds))

            def progress(done: int, total: int, info: dict[str, Any]) -> None:
                what = f"{info['episode']}: {info['samples']} samples"
                bar.update(task, completed=done, description=what)

            data = collect(out, config, force=force, progress=progress)
    except ValueError as exc:
        fail(exc)
    counts = data["counts"]
    typer.echo(
        json.dumps(
            {
                "out": str(out),
                "episodes": len(data["episodes"]),
                "samples": counts["samples"],
                "labelled": counts["labelled"],
                "failed": data["failed"],
                "wall_s": round(data["wall_s"], 1),
            }
        )
    )


def _policy_options(path: Path) -> dict[str, Any]:
    """The vlm_social_nav options of a --policy-config file; InputError naming the file and
    field for one the policy rejects, or for a 'vlm' key."""
    from vlm_social_nav.eval.overrides import check_policy_options
    from vlm_social_nav.io import InputError, load_yaml_mapping

    options = load_yaml_mapping(path, "vlm_social_nav policy options")
    if "vlm" in options:
        raise InputError(f"{path}: field 'vlm': the teacher is --teacher, not a policy option")
    check_policy_options("vlm_social_nav", options, str(path))
    return options


def _collect_bags(
    bags: list[Path],
    out: Path,
    teacher: str,
    topics: str | None,
    scand: bool,
    weights: Path | None,
    pose_weights: Path | None,
    imgsz: int,
    device: str | None,
    dt: float,
    options: dict[str, Any],
    force: bool,
) -> None:
    """`vsn distill collect --bag ...`: the replay-bag path with the teacher recorded."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    from vlm_social_nav.data.bags import TopicMap
    from vlm_social_nav.distill.collect import collect_bags
    from vlm_social_nav.perception.offline import MissingWeightsError
    from vlm_social_nav.replay.bag import SCAND_JACKAL_TOPICS, BagReplayConfig

    for path in bags:
        if not path.exists():
            fail(f"--bag {path} does not exist")
    if weights is None and pose_weights is None:
        fail("--bag: a bag has no ground truth: give --weights (YOLO people) and/or --pose-weights")
    if teacher == "oracle":
        fail("--bag with --teacher oracle: the oracle needs the simulator's scene; give a VLM "
             "(for example openai:gpt-4o)")  # fmt: skip
    if not math.isfinite(dt):
        fail(f"--dt {dt}: must be a finite number of seconds")
    flags = {"weights": weights, "pose_weights": pose_weights, "imgsz": imgsz, "device": device}
    # the flags over the --policy-config file's detector_options (e.g. conf)
    detector = {**dict(options.pop("detector_options", None) or {}),
                **{k: v for k, v in flags.items() if v is not None}}  # fmt: skip
    columns = (TextColumn("collect"), BarColumn(), MofNCompleteColumn())
    try:
        spec = ",".join(s for s in (SCAND_JACKAL_TOPICS if scand else "", topics or "") if s)
        topic_map = TopicMap.parse(spec or None)
        replay = BagReplayConfig(dt=dt)
        with Progress(*columns, TextColumn("{task.description}")) as bar:
            task = bar.add_task("", total=len(bags))

            def progress(done: int, total: int, info: dict[str, Any]) -> None:
                bar.update(task, completed=done, description=f"{info['episode']}: "
                           f"{info['samples']} samples")  # fmt: skip

            data = collect_bags(
                bags, out, teacher, detector,
                topics=topic_map, replay=replay, policy_options=options, force=force,
                progress=progress,
            )  # fmt: skip
    except (MissingWeightsError, ValueError, ModuleNotFoundError) as exc:
        fail(exc)
    counts = data["counts"]
    typer.echo(json.dumps({"out": str(out), "bags": len(bags), "samples": counts["samples"],
                           "labelled": counts["labelled"], "failed": data["failed"]}))  # fmt: skip


@distill_app.command("train")
def train_command(
    datasets: Annotated[
        list[Path], typer.Argument(help="dataset folder(s) (vsn distill collect), one or more")
    ],
    out: Annotated[Path, typer.Option("--out", help="student weights file to write")],
    epochs: Annotated[int | None, typer.Option("--epochs", min=1, help="training epochs")] = None,
    seed: Annotated[int | None, typer.Option("--seed", help="seed of the split and init")] = None,
    val_scenarios: Annotated[
        str | None,
        typer.Option(
            "--val-scenarios",
            help="comma-separated scenarios held out for validation; default a seeded "
            "fraction of the episodes",
        ),
    ] = None,
    val_dir: Annotated[
        list[Path] | None,
        typer.Option(
            "--val-dir",
            help="a dataset folder for validation only (repeat for more): its scenarios are "
            "held out whole, e.g. the packaged scenarios beside generated training scenes",
        ),
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="overwrite an existing --out")] = False,
) -> None:
    """Train the student CNN on the labelled samples of one or more datasets; prints the
    validation report."""
    for dataset in [*datasets, *(val_dir or ())]:
        if not dataset.is_dir():
            fail(f"dataset {dataset} is not a folder")
    check_out_file(out)
    from vlm_social_nav.distill.train import TrainConfig, train

    fields: dict[str, Any] = {}
    if epochs is not None:
        fields["epochs"] = epochs
    if seed is not None:
        fields["seed"] = seed
    try:
        if val_scenarios is not None:
            fields["val_scenarios"] = parse_names(val_scenarios, "--val-scenarios")
        config = TrainConfig(**fields)
        report = train(
            datasets, out, config, overwrite=force, progress=typer.echo, val_dirs=val_dir or ()
        )
    except ValueError as exc:
        fail(exc)
    typer.echo(json.dumps(report, default=str))


@distill_app.command("eval")
def eval_command(
    dataset: Annotated[Path, typer.Argument(help="dataset folder (vsn distill collect)")],
    vlm: Annotated[str, typer.Option("--vlm", help="the VLM spec to compare with the teacher")],
    out: Annotated[
        Path | None, typer.Option("--out", help="also write the JSON report to FILE.json")
    ] = None,
) -> None:
    """Agreement of a VLM with the dataset's teacher answers (direction and speed both equal,
    each alone, per teacher class), as JSON on stdout."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    from vlm_social_nav.distill.evaluate import evaluate
    from vlm_social_nav.io import write_json_atomic

    if out is not None:
        check_out_file(out)
    columns = (TextColumn("eval"), BarColumn(), MofNCompleteColumn())
    try:
        # the bar on stderr: stdout is the JSON report
        with Progress(*columns, console=Console(stderr=True), transient=True) as bar:
            task = bar.add_task("", total=None)
            report = evaluate(
                dataset, vlm, progress=lambda i, n: bar.update(task, completed=i, total=n)
            )
    except ValueError as exc:
        fail(exc)
    if out is not None:
        write_json_atomic(out, report)
    typer.echo(json.dumps(report, indent=1))
