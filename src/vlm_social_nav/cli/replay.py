"""`vsn replay-bag`: the vlm_social_nav policy on a recorded ROS 1 / ROS 2 bag, beside the human."""

from __future__ import annotations

import contextlib
import math
from pathlib import Path
from typing import Annotated

import typer

from vlm_social_nav.cli.app import app, check_out_dir, fail, one_line


def _pct(value: float | None) -> str:
    return "n/a" if value is None else f"{100 * value:.1f} %"


@app.command("replay-bag")
def replay_bag_command(
    bag: Annotated[Path, typer.Argument(help="rosbag2 directory or ROS 1 .bag file")],
    vlm: Annotated[
        str, typer.Option("--vlm", help="VLM spec: openai:MODEL, hf:PATH, replay:FILE.jsonl, ...")
    ] = "",
    topics: Annotated[
        str | None,
        typer.Option(
            "--topics",
            help="KIND=/topic,... for image, scan, odom, cmd_vel (default /camera/image_raw, "
            "/scan, /odom, /cmd_vel)",
        ),
    ] = None,
    scand: Annotated[
        bool, typer.Option("--scand", help="SCAND Jackal topic names (--topics overrides)")
    ] = False,
    weights: Annotated[
        Path | None, typer.Option("--weights", help="YOLO detection weights for people (.pt)")
    ] = None,
    pose_weights: Annotated[
        Path | None, typer.Option("--pose-weights", help="YOLO pose weights: stop gestures")
    ] = None,
    out: Annotated[
        Path, typer.Option("--out", help="output dir: ticks.jsonl and summary.json")
    ] = Path("out/replay-bag"),
    dt: Annotated[float, typer.Option("--dt", help="tick period (s)")] = 0.1,
    lookahead: Annotated[
        float, typer.Option("--lookahead", help="goal = the recorded pose this much later (s)")
    ] = 3.0,
    start: Annotated[float, typer.Option("--start", help="skip the bag's first SECONDS")] = 0.0,
    duration: Annotated[
        float | None, typer.Option("--duration", help="replay at most SECONDS")
    ] = None,
    max_ticks: Annotated[int | None, typer.Option("--max-ticks", help="stop after N ticks")] = None,
    imgsz: Annotated[int, typer.Option("--imgsz", help="YOLO inference size (px)")] = 640,
    device: Annotated[
        str | None, typer.Option("--device", help="torch device (cpu, cuda:0); default: auto")
    ] = None,
    list_only: Annotated[
        bool, typer.Option("--list", help="only list the bag's topics and exit")
    ] = False,
    rerun: Annotated[
        Path | None,
        typer.Option(
            "--rerun",
            help="also write a Rerun recording FILE.rrd of the replay: pose, path, goal, "
            "lidar, looked-at frames with boxes, DWA candidates, VLM prompts and answers",
        ),
    ] = None,
) -> None:
    """Replay a teleoperated bag through perception, the VLM advisor and the DWA planner.

    Writes, per tick, the advice and the planner's command beside the recorded human command
    (OUT/ticks.jsonl) and the agreement of direction and speed (OUT/summary.json).
    """
    from vlm_social_nav.data.bags import TopicMap, list_topics
    from vlm_social_nav.replay.bag import SCAND_JACKAL_TOPICS, BagReplayConfig, replay_bag

    if not bag.exists():
        fail(f"bag {bag} does not exist")
    if list_only:
        try:
            listing = list_topics(bag)
        except Exception as exc:
            fail(f"cannot read bag {bag}: {one_line(exc)}")
        for name, (msgtype, count) in sorted(listing.items()):
            typer.echo(f"{name:50s} {msgtype:35s} {count}")
        return
    if rerun is not None:
        from vlm_social_nav.cli.sim import check_rerun_path

        check_rerun_path(rerun)
    if not vlm:
        fail("--vlm SPEC is required (for example openai:gpt-4o or replay:queries.jsonl)")
    check_out_dir(out)
    if weights is None and pose_weights is None:
        fail("a bag has no ground truth: give --weights (YOLO people) and/or --pose-weights")
    try:
        spec = ",".join(s for s in (SCAND_JACKAL_TOPICS if scand else "", topics or "") if s)
        topic_map = TopicMap.parse(spec or None)
        options = {"--dt": dt, "--lookahead": lookahead, "--start": start, "--duration": duration}
        for option, value in options.items():
            if value is not None and not math.isfinite(value):
                fail(f"{option} {value}: must be a finite number of seconds")
        config = BagReplayConfig(
            dt=dt, goal_lookahead_s=lookahead, start_s=start, duration_s=duration
        )
    except ValueError as exc:
        fail(exc)

    from vlm_social_nav.perception.offline import MissingWeightsError
    from vlm_social_nav.policies.base import make_policy

    detector_options = {
        k: v
        for k, v in {"weights": weights, "pose_weights": pose_weights, "imgsz": imgsz,
                     "device": device}.items()
        if v is not None
    }  # fmt: skip
    try:
        policy = make_policy(
            "vlm_social_nav", vlm=vlm, detector="yolo", detector_options=detector_options,
            mode="simulated", planner={"dt": dt},
        )  # fmt: skip
    except (MissingWeightsError, ValueError, ModuleNotFoundError) as exc:
        fail(exc)
    try:
        with contextlib.ExitStack() as recordings:
            observer = None
            if rerun is not None:
                from vlm_social_nav.viz.rerun_log import RerunLog

                observer = recordings.enter_context(RerunLog(rerun))
            ticks, summary = replay_bag(
                bag, policy, topic_map, config, max_ticks=max_ticks, observer=observer
            )
    except ValueError as exc:
        fail(exc)
    finally:
        policy.close()

    from vlm_social_nav.replay.bag import save_replay

    save_replay(ticks, summary, out)
    plan = summary["planner_vs_human"]
    advice = summary["advice_vs_human"]
    typer.echo(
        f"{summary['ticks']} ticks, {summary['ticks_with_human_command']} with a human command, "
        f"{summary['ticks_with_advice']} with advice; "
        f"VLM queries: {summary['policy'].get('queries')}"
    )
    typer.echo(
        f"planner vs human: direction {_pct(plan['direction_agreement'])}, speed within "
        f"{config.speed_tolerance} m/s {_pct(plan['speed_agreement'])}, speed class "
        f"{_pct(plan['speed_class_agreement'])}"
    )
    typer.echo(
        f"advice vs human ({advice['ticks']} ticks): direction "
        f"{_pct(advice['direction_agreement'])}, speed {_pct(advice['speed_class_agreement'])}"
    )
    typer.echo(
        f"written: {out / 'ticks.jsonl'}, {out / 'summary.json'}" + (f", {rerun}" if rerun else "")
    )
