"""`vsn detect`: YOLO perception (people, stop gestures, doors) on an image or a video."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer

from vlm_social_nav.cli.app import app, fail


def build_yolo(
    weights: Path | None,
    pose_weights: Path | None,
    gesture_weights: Path | None = None,
    door_weights: Path | None = None,
    imgsz: int = 640,
    conf: float = 0.25,
    device: str | None = None,
):  # -> YoloDetector (imported lazily, so `vsn --help` stays fast)
    """The YOLO detector from CLI options; one-line fail() on a bad option or a missing file."""
    from vlm_social_nav.perception.offline import MissingWeightsError
    from vlm_social_nav.perception.yolo import YoloConfig, YoloDetector

    if weights is None and pose_weights is None:
        fail("give --weights (a person detection model, e.g. yolov8m.pt) or --pose-weights")
    try:
        config = YoloConfig(
            weights=weights, pose_weights=pose_weights, gesture_weights=gesture_weights,
            door_weights=door_weights, imgsz=imgsz, conf=conf, device=device,
        )  # fmt: skip
        return YoloDetector(config)
    except (MissingWeightsError, ValueError, ModuleNotFoundError) as exc:
        fail(exc)


@app.command("detect")
def detect_command(
    source: Annotated[Path, typer.Argument(help="an image (.png, .jpg, ...) or a video (.mp4)")],
    weights: Annotated[
        Path | None, typer.Option("--weights", help="YOLO detection weights for people (.pt)")
    ] = None,
    pose_weights: Annotated[
        Path | None, typer.Option("--pose-weights", help="YOLO pose weights: stop gestures")
    ] = None,
    gesture_weights: Annotated[
        Path | None, typer.Option("--gesture-weights", help="custom gesture model (.pt)")
    ] = None,
    door_weights: Annotated[
        Path | None, typer.Option("--door-weights", help="model with a door class (.pt)")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print the results as JSON")] = False,
    out: Annotated[
        Path | None,
        typer.Option("--out", help="annotated copy: .png/.jpg for an image, .mp4/.gif for a video"),
    ] = None,
    every: Annotated[
        float, typer.Option("--every", help="video: one frame every SECONDS (0: every frame)")
    ] = 0.0,
    imgsz: Annotated[int, typer.Option("--imgsz", help="inference size (px)")] = 640,
    conf: Annotated[float, typer.Option("--conf", help="least box confidence, 0 to 1")] = 0.25,
    device: Annotated[
        str | None, typer.Option("--device", help="torch device (cpu, cuda:0); default: auto")
    ] = None,
) -> None:
    """Detect people, stop gestures and doors with YOLO; print them, optionally annotate."""
    from vlm_social_nav.replay.detect import detect_file
    from vlm_social_nav.replay.video import is_image, is_video

    if not source.is_file():
        fail(f"{source}: file not found")
    if not (is_image(source) or is_video(source)):
        fail(f"{source}: not an image or a video (by its suffix)")
    out_ok = out is None or (is_image(out) if is_image(source) else out.suffix in (".mp4", ".gif"))
    if not out_ok:
        fail(f"--out {out}: use an image suffix for an image, .mp4 or .gif for a video")
    detector = build_yolo(weights, pose_weights, gesture_weights, door_weights, imgsz, conf, device)
    try:
        result = detect_file(source, detector, out=out, every_s=every)
    except ValueError as exc:
        fail(exc)
    if as_json:
        typer.echo(json.dumps(result, indent=1))
        return
    for frame in result["frames"]:
        dets = frame["detections"]
        counts = {k: sum(d["kind"] == k for d in dets) for k in ("person", "gesture", "door")}
        summary = ", ".join(f"{n} {k}" for k, n in counts.items())
        tallest = max((d["box"][3] - d["box"][1] for d in dets if d["kind"] == "person"), default=0)
        typer.echo(f"t={frame['t']:7.2f} s  {summary}  (tallest person {tallest:.0f} px)")
    if out is not None:
        typer.echo(f"annotated: {out}")


def ask_video(
    video: Path,
    backend: Any,
    every: float,
    weights: Path | None,
    pose_weights: Path | None,
    out: Path,
    velocity: float,
    angular: float,
    rules: str,
    as_json: bool,
) -> None:
    """`vsn ask --video`: the timeline of gating + VLM over a video (replay.footage).

    Prints one line per processed frame (or one JSON object with --json) and writes
    OUT/timeline.jsonl and OUT/annotated.mp4.
    """
    from vlm_social_nav.replay.footage import (
        TIMELINE_HEADER,
        FootageConfig,
        format_row,
        run_footage,
        save_timeline,
    )
    from vlm_social_nav.replay.video import is_video
    from vlm_social_nav.social.advisor import AdvisorConfig
    from vlm_social_nav.social.prompt import PromptConfig

    if not video.is_file():
        fail(f"video file {str(video)!r} not found")
    if not is_video(video):
        fail(f"--video {video}: not a video file (.mp4, .avi, .mov, .mkv, .webm, .gif)")
    if weights is None and pose_weights is None:
        fail("--video needs a detector: give --weights (YOLO people) and/or --pose-weights")
    detector = build_yolo(weights, pose_weights)
    try:
        config = FootageConfig(
            every_s=every, ego_v=velocity, ego_w=angular,
            advisor=AdvisorConfig(prompt=PromptConfig(rules=rules)),
        )  # fmt: skip
        rows, stats = run_footage(video, detector, backend, config, out_video=out / "annotated.mp4")
    except ValueError as exc:
        fail(exc)
    save_timeline(rows, out / "timeline.jsonl")
    if as_json:
        from dataclasses import asdict

        typer.echo(json.dumps({"video": str(video), "rows": [asdict(r) for r in rows],
                               "stats": stats}))  # fmt: skip
        return
    typer.echo(TIMELINE_HEADER)
    for row in rows:
        typer.echo(format_row(row))
    typer.echo(
        f"{stats['queries']} queries, {stats['answered']} answered; "
        f"written: {out / 'timeline.jsonl'}, {out / 'annotated.mp4'}"
    )
