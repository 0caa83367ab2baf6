"""`vsn detect`: a detector over one image or every frame of a video, as JSON-able results."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import Any

from vlm_social_nav.perception.base import Detector
from vlm_social_nav.replay.annotate import draw_detections
from vlm_social_nav.replay.video import (
    VideoWriter,
    is_image,
    is_video,
    read_frames,
    read_image,
    video_fps,
    write_image,
)
from vlm_social_nav.types import Detection


def detection_dict(det: Detection) -> dict[str, Any]:
    """A Detection as plain JSON values (box rounded to 0.1 px, score to 1e-4)."""
    d = asdict(det)
    d["box"] = [round(float(c), 1) for c in det.box]
    d["score"] = round(float(det.score), 4)
    return d


def detect_file(
    path: str | Path, detector: Detector, out: str | Path | None = None, every_s: float = 0.0
) -> dict[str, Any]:
    """Run `detector` on an image or a video; optionally write the annotated image / video.

    Returns {"source", "kind": "image"|"video", "width", "height", "frames": [{"frame",
    "t", "detections"}]} (an image is one frame at t = 0).
    """
    p = Path(path)
    if is_image(p):
        image = read_image(p)
        found = detector.detect_image(image)
        if out is not None:
            write_image(out, draw_detections(image, found))
        frames = [{"frame": 0, "t": 0.0, "detections": [detection_dict(d) for d in found]}]
        h, w = image.shape[:2]
        return {"source": str(p), "kind": "image", "width": w, "height": h, "frames": frames}
    if not is_video(p):
        raise ValueError(f"{p}: not an image or a video file (by its suffix)")
    fps = video_fps(p) if p.is_file() else 0.0
    frames, size = [], (0, 0)
    writer = None
    if out is not None:
        rate = fps if every_s <= 0 else 1.0 / every_s
        writer = VideoWriter(out, rate)
    ok = False
    try:
        for index, t, frame in read_frames(p, every_s):
            found = detector.detect_image(frame)
            size = frame.shape[1], frame.shape[0]
            frames.append(
                {"frame": index, "t": round(t, 4), "detections": [detection_dict(d) for d in found]}
            )
            if writer is not None:
                writer.append(draw_detections(frame, found, caption=f"t = {t:.1f} s"))
        ok = True
    finally:
        if writer is not None:
            writer.close(keep=ok)
    return {
        "source": str(p), "kind": "video", "fps": fps, "width": size[0], "height": size[1],
        "frames": frames,
    }  # fmt: skip
