"""`vsn ask --video`: perception gating and the VLM over a recorded video, as a timeline.

Every `every_s` seconds of video a frame goes through the detector and the `SocialAdvisor`,
exactly as on the robot: the advisor decides from the detections whether to ask the VLM
(gating, cooldown, one query in flight), and its answer becomes advice. The advisor runs in
its "simulated" mode on video time: the VLM is called when a query starts and its answer is
released `latency_s` of video time later, as a robot driving through this footage would have
received it. The result is reproducible for a deterministic backend.

A video has no odometry, so the prompt's ego state is an assumed constant (`ego_v`, `ego_w`).

One `TimelineRow` per processed frame: time, detections, whether a query started, the answer
that arrived (or the failure), the advice in force (behaviour, preferred action, weight) and
its latency. Saved as JSON lines; an annotated video shows boxes and the advice.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ConfigDict, Field

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.io import write_lines_atomic
from vlm_social_nav.perception.base import Detector
from vlm_social_nav.replay.annotate import draw_detections
from vlm_social_nav.replay.detect import detection_dict
from vlm_social_nav.replay.video import VideoWriter, read_frames
from vlm_social_nav.social.advisor import AdvisorConfig, SocialAdvisor, cue_kinds
from vlm_social_nav.types import Advice, Observation, QueryEvent, RobotLimits, RobotState
from vlm_social_nav.vlm.base import VLMBackend


class FootageConfig(FiniteModel):
    """How a video is stepped through and what the prompt assumes of the (absent) robot."""

    model_config = ConfigDict(extra="forbid")

    every_s: float = Field(0.5, ge=0, description="video time between processed frames [s]; 0: all")
    ego_v: float = Field(0.28, description="assumed linear velocity for the prompt [m/s]")
    ego_w: float = Field(0.0, description="assumed angular velocity for the prompt [rad/s]")
    advisor: AdvisorConfig = Field(default_factory=AdvisorConfig, description="gating, timing")


@dataclass
class TimelineRow:
    """What happened at one processed frame of the video."""

    t: float  # video time [s]
    frame: int  # frame index in the file
    detections: list[dict[str, Any]] = field(default_factory=list)
    cues: list[str] = field(default_factory=list)  # kinds that passed the advisor's gating
    queried: bool = False  # a VLM query started at this frame
    answer: str | None = None  # raw answer that arrived at this frame
    failure: str | None = None  # failure kind of a query that ended at this frame
    behavior: str | None = None  # advice in force: "Move DIRECTION with SPEED"
    v_h: float | None = None  # its preferred action [m/s]
    w_h: float | None = None  # [rad/s]
    weight: float | None = None  # its weight in [0, 1]
    latency_s: float | None = None  # the VLM latency of the advice in force [s]


def timeline_row(
    index: int,
    t: float,
    detections: list[dict[str, Any]],
    cues: Iterable[str],
    events: list[QueryEvent],
    advice: Advice | None,
) -> TimelineRow:
    """One row from a tick's detections, the advisor's events and the advice it returned."""
    row = TimelineRow(t=round(t, 4), frame=index, detections=detections, cues=sorted(cues))
    for e in events:
        if e.event == "query_started":
            row.queried = True
        elif e.event == "query_answered":
            row.answer = e.answer
        elif e.event == "query_failed":
            row.failure = e.kind
            row.answer = e.answer
    if advice is not None:
        row.behavior = advice.behavior.as_text() if advice.behavior else None
        row.v_h, row.w_h = round(advice.v_h, 4), round(advice.w_h, 4)
        row.weight = round(advice.weight, 4)
        row.latency_s = advice.latency_s
    return row


def caption(row: TimelineRow) -> str:
    """The two lines drawn on the annotated frame."""
    if row.behavior is not None:
        advice = f"{row.behavior} (v_h {row.v_h:.2f} m/s, w_h {row.w_h:+.2f} rad/s)"
    else:
        advice = "no advice"
    status = "querying VLM" if row.queried else ("" if row.failure is None else row.failure)
    return f"t = {row.t:.1f} s  {status}\n{advice}"


def iter_timeline(
    frames: Iterable[tuple[int, float, np.ndarray]],
    detector: Detector,
    advisor: SocialAdvisor,
    config: FootageConfig,
) -> Iterator[tuple[TimelineRow, np.ndarray, list[Any]]]:
    """Yield (row, frame, detections) per frame; `frames` as from `read_frames`."""
    state = RobotState(0.0, 0.0, 0.0, v=config.ego_v, w=config.ego_w)
    for index, t, frame in frames:
        obs = Observation(t=t, state=state, goal=(0.0, 0.0), render=lambda f=frame: f)
        detections = detector.detect(obs)
        advice = advisor.observe(obs, detections, state)
        cues = cue_kinds(detections, advisor.config)
        row = timeline_row(
            index, t, [detection_dict(d) for d in detections], cues, advisor.drain_events(), advice
        )
        yield row, frame, detections


def run_footage(
    video: str | Path,
    detector: Detector,
    backend: VLMBackend,
    config: FootageConfig | None = None,
    out_video: str | Path | None = None,
    limits: RobotLimits | None = None,
) -> tuple[list[TimelineRow], dict[str, Any]]:
    """The timeline of a whole video, the advisor's statistics; the annotated video if asked."""
    config = config or FootageConfig()
    advisor = SocialAdvisor(backend, config.advisor, limits=limits, mode="simulated")
    frames = read_frames(video, config.every_s)
    rows: list[TimelineRow] = []
    writer = None
    ok = False
    try:
        for row, frame, detections in iter_timeline(frames, detector, advisor, config):
            rows.append(row)
            if out_video is not None:
                if writer is None:
                    fps = 1.0 / config.every_s if config.every_s > 0 else _fps(video)
                    writer = VideoWriter(out_video, fps)
                writer.append(draw_detections(frame, detections, caption=caption(row)))
        ok = True
    finally:
        if writer is not None:
            writer.close(keep=ok)
        stats = advisor.stats()
        advisor.close()
    return rows, stats


def _fps(video: str | Path) -> float:
    from vlm_social_nav.replay.video import video_fps

    return video_fps(video)


def save_timeline(rows: list[TimelineRow], path: str | Path) -> None:
    """One JSON object per row (JSON lines), written atomically."""
    write_lines_atomic(path, [json.dumps(asdict(row)) for row in rows])


def load_timeline(path: str | Path) -> list[TimelineRow]:
    with open(path) as f:
        return [TimelineRow(**json.loads(line)) for line in f if line.strip()]


def format_row(row: TimelineRow) -> str:
    """One printed line of the timeline."""
    kinds = [d["kind"] for d in row.detections]
    dets = ",".join(f"{kinds.count(k)}{k[0]}" for k in ("person", "gesture", "door") if k in kinds)
    answer = row.answer or (f"[{row.failure}]" if row.failure else "")
    pref = "" if row.v_h is None else f"({row.v_h:.2f}, {row.w_h:+.2f})"
    latency = "" if row.latency_s is None else f"{row.latency_s:.2f}s"
    return (
        f"{row.t:8.2f}  {dets or '-':10s} {'Q' if row.queried else ' '}  {answer[:30]:30s}  "
        f"{row.behavior or '-':28s} {pref:15s} {latency}"
    )


TIMELINE_HEADER = (
    f"{'t [s]':>8s}  {'detections':10s} Q  {'answer':30s}  {'advice':28s} "
    f"{'(v_h, w_h)':15s} latency"
)
