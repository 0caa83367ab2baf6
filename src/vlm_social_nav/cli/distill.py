"""`vsn distill collect`, `vsn distill train`, `vsn distill eval`: the student advisor's data,
training and agreement with its teacher (issue 12, docs/distill.md)."""

from __future__ import annotations

import json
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


def parse_seeds(text: str) -> list[int]:
    """'A..B' (both included), 'A,B,C' or 'A' -> the seeds; ValueError naming --seeds."""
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
            f"--seeds {text!r}: give A..B (both included), A,B,C or A, whole numbers"
        ) from None
    if not seeds:
        raise ValueError(f"--seeds {text!r}: no seed given")
    return seeds


def parse_names(text: str, option: str) -> list[str]:
    """'a,b' -> ['a', 'b']; ValueError naming `option` for an empty list."""
    names = [s.strip() for s in text.split(",") if s.strip()]
    if not names:
        raise ValueError(f"{option} {text!r}: no name given")
    return names


def _render_env() -> None:
    import os

    from vlm_social_nav.eval.suite import RENDER_ENV

    for key, value in RENDER_ENV.items():
        os.environ.setdefault(key, value)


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
    timeout: Annotated[
        float | None,
        typer.Option("--timeout", help="end each episode after SECONDS of simulated time"),
    ] = None,
    bag: Annotated[
        list[Path] | None,
        typer.Option("--bag", help="frames of a rosbag through the replay-bag path (not yet)"),
    ] = None,
    query_log: Annotated[
        Path | None,
        typer.Option(
            "--query-log",
            help="an advisor query log (JSONL written with advisor.log_images) instead of episodes",
        ),
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="replace an existing non-empty --out folder")
    ] = False,
) -> None:
    """Record the teacher's answer at every moment the advisor asks, as a dataset: the frame,
    the prompt, the ego state, the cues, the raw and parsed answer (docs/distill.md)."""
    from vlm_social_nav.distill.dataset import check_output

    if bag:
        fail("--bag: collecting from rosbag frames is not implemented yet; use --query-log")
    check_out_dir(out)
    try:
        check_output(out, force)
    except ValueError as exc:
        fail(exc)
    if query_log is not None:
        if scenarios is not None:
            fail("--query-log and --scenarios: give one source")
        from vlm_social_nav.distill.collect import collect_query_log

        try:
            data = collect_query_log(query_log, out, force=force)
        except ValueError as exc:
            fail(exc)
        typer.echo(json.dumps({"out": str(out), **data["counts"]}))
        return
    _render_env()
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    from vlm_social_nav.distill.collect import CollectConfig, collect
    from vlm_social_nav.sim.scenario import load_scenario

    try:
        names = None if scenarios is None else parse_names(scenarios, "--scenarios")
        for name in names or ():
            load_scenario(name)  # a bad name is one line before the bar starts
        fields: dict[str, Any] = {"teacher": teacher, "seeds": parse_seeds(seeds)}
        if names is not None:
            fields["scenarios"] = names
        if timeout is not None:
            fields["timeout_s"] = timeout
        config = CollectConfig(**fields)
    except ValueError as exc:
        fail(exc)
    columns = (TextColumn("collect"), BarColumn(), MofNCompleteColumn())
    try:
        with Progress(*columns, TextColumn("{task.description}")) as bar:
            task = bar.add_task("", total=len(config.scenarios) * len(config.seeds))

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


@distill_app.command("train")
def train_command(
    dataset: Annotated[Path, typer.Argument(help="dataset folder (vsn distill collect)")],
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
    force: Annotated[bool, typer.Option("--force", help="overwrite an existing --out")] = False,
) -> None:
    """Train the student CNN on a dataset's labelled samples; prints the validation report."""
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
        report = train(dataset, out, config, overwrite=force, progress=typer.echo)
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
