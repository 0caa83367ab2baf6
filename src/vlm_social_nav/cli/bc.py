"""`vsn bc collect`, `vsn bc train`, `vsn bc topics`: the behaviour-cloning baseline's data."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from vlm_social_nav.cli.app import app, check_out_dir, check_out_file, fail

bc_app = typer.Typer(
    help="Behaviour cloning: record demonstrations, train the MLP.", no_args_is_help=True
)
app.add_typer(bc_app, name="bc")


@bc_app.command("collect")
def collect_command(
    out: Annotated[Path, typer.Option("--out", help="directory for the demo_<seed> bags")],
    episodes: Annotated[int, typer.Option("--episodes", min=1, help="episodes to record")] = 30,
    seed: Annotated[int, typer.Option("--seed", help="first seed (episode i: seed + i)")] = 1000,
    scenario: Annotated[
        str, typer.Option("--scenario", help="randomised scene, not an evaluation scenario")
    ] = "open_crowd",
    keep_collisions: Annotated[
        bool, typer.Option("--keep-collisions", help="also keep episodes where the expert collided")
    ] = False,
) -> None:
    """Drive the human-like expert through randomised open crowd scenes and record one rosbag2
    bag per episode (/scan, /odom, /cmd_vel, /goal)."""
    from rich.progress import Progress

    from vlm_social_nav.bc.collect import CollectConfig, collect
    from vlm_social_nav.eval.suite import set_render_env

    set_render_env()
    check_out_dir(out)
    config = CollectConfig(
        scenario=scenario, episodes=episodes, seed=seed, keep_collisions=keep_collisions
    )
    try:
        with Progress() as bar:
            task = bar.add_task("collect", total=episodes)
            summary = collect(out, config, progress=lambda i, r: bar.update(task, completed=i + 1))
    except (ValueError, FileNotFoundError) as exc:
        fail(exc)
    typer.echo(
        json.dumps(
            {k: v for k, v in summary.items() if k != "kept"}
            | {"bags": len(summary["kept"]), "out": str(out)}
        )
    )


@bc_app.command("train")
def train_command(
    bags: Annotated[list[Path], typer.Argument(help="bags or directories of bags")],
    out: Annotated[Path, typer.Option("--out", help="weights file: .pt (torch) or .npz")],
    topics: Annotated[
        str | None,
        typer.Option(
            "--topics",
            help="topic map, e.g. 'scan=/front/scan,odom=/jackal_velocity_controller/"
            "odom' (defaults: /scan /cmd_vel /odom /goal)",
        ),
    ] = None,
    epochs: Annotated[int, typer.Option("--epochs", min=1)] = 40,
    seed: Annotated[int, typer.Option("--seed")] = 0,
    goal_lookahead: Annotated[
        float,
        typer.Option(
            "--goal-lookahead", help="without /goal: the pose this many seconds ahead [s]"
        ),
    ] = 5.0,
) -> None:
    """Train the BC MLP (downsampled scan + goal in the robot frame -> v, w) on bags."""
    from vlm_social_nav.bc.dataset import DatasetConfig
    from vlm_social_nav.bc.train import TrainConfig, train_bc
    from vlm_social_nav.data.bags import TopicMap

    if out.suffix not in (".pt", ".npz"):
        fail(f"--out {out}: the weights file must end in .pt or .npz")
    check_out_file(out)
    paths: list[Path] = []
    for b in bags:
        if not b.exists():
            fail(f"bag {b} does not exist")
        is_bag_dir = b.is_dir() and any(b.glob("metadata.yaml"))
        if b.is_dir() and not is_bag_dir:  # a directory of bags
            found = sorted(
                p
                for p in b.iterdir()
                if (p.is_dir() and (p / "metadata.yaml").exists()) or p.suffix == ".bag"
            )
            if not found:
                fail(f"{b} holds no rosbag2 directories or .bag files")
            paths += found
        else:
            paths.append(b)
    try:
        topic_map = TopicMap.parse(topics)
        summary = train_bc(
            paths,
            out,
            train=TrainConfig(epochs=epochs, seed=seed),
            topics=topic_map,
            dataset=DatasetConfig(goal_lookahead=goal_lookahead),
        )
    except ValueError as exc:
        fail(exc)
    typer.echo(
        json.dumps(
            {
                "out": str(out),
                "samples": summary["samples"],
                "bags": len(paths),
                "train_loss": round(summary["train_loss"], 5),
                "val_loss": round(summary["val_loss"], 5),
            }
        )
    )


@bc_app.command("topics")
def topics_command(
    bags: Annotated[list[Path], typer.Argument(help="bags (rosbag2 directories or .bag files)")],
) -> None:
    """List a bag's topics, message types and counts (to write a --topics map)."""
    from vlm_social_nav.data.bags import list_topics

    for b in bags:
        if not b.exists():
            fail(f"bag {b} does not exist")
    try:
        found = list_topics(bags)
    except Exception as exc:
        fail(f"cannot read {[str(b) for b in bags]}: {exc}")
    for topic, (msgtype, count) in sorted(found.items()):
        typer.echo(f"{topic}\t{msgtype}\t{count}")
