"""The video timeline of `vsn ask --video`: YOLO gating and the VLM over a recorded video."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vlm_social_nav.perception.yolo import YoloConfig, YoloDetector
from vlm_social_nav.replay.footage import (
    FootageConfig,
    TimelineRow,
    format_row,
    load_timeline,
    run_footage,
    save_timeline,
    timeline_row,
)
from vlm_social_nav.replay.video import VideoWriter, read_frames
from vlm_social_nav.social.advisor import AdvisorConfig
from vlm_social_nav.types import Advice, Behavior, QueryEvent
from vlm_social_nav.vlm.base import VLMReply, VLMRequest

FPS = 10.0
N_FRAMES = 30  # 3 s of video


class ScriptedVLM:
    """Answers in turn from a list, with a fixed reported latency; remembers its requests."""

    name = "scripted"

    def __init__(self, answers: list[str], latency_s: float) -> None:
        self.answers, self.latency_s = answers, latency_s
        self.requests: list[VLMRequest] = []

    def query(self, request: VLMRequest) -> VLMReply:
        self.requests.append(request)
        text = self.answers[min(len(self.requests) - 1, len(self.answers) - 1)]
        return VLMReply(text=text, latency_s=self.latency_s)


@pytest.fixture(scope="module")
def video(tmp_path_factory) -> str:
    """A 3 s, 10 fps mp4: a grey scene with a bright block drifting right."""
    path = tmp_path_factory.mktemp("video") / "walk.mp4"
    with VideoWriter(path, FPS) as writer:
        for i in range(N_FRAMES):
            frame = np.full((240, 320, 3), 90, np.uint8)
            frame[60:220, 40 + 5 * i : 100 + 5 * i] = (200, 180, 160)
            writer.append(frame)
    return str(path)


@pytest.fixture(scope="module")
def pose_detector(tiny_yolo_weights) -> YoloDetector:
    return YoloDetector(
        YoloConfig(pose_weights=tiny_yolo_weights["pose"], imgsz=320, conf=1e-4, device="cpu")
    )


def gating_everything() -> AdvisorConfig:
    """Random weights give low, small boxes: let every detection be a cue."""
    return AdvisorConfig(min_person_height_px=0.0, min_score=0.0, min_interval_s=1.0)


def test_frames_are_sampled_every_period(video):
    times = [t for _, t, _ in read_frames(video, every_s=0.5)]
    assert times == pytest.approx([0.0, 0.5, 1.0, 1.5, 2.0, 2.5])
    assert len(list(read_frames(video))) == N_FRAMES
    with pytest.raises(ValueError, match="not found"):
        list(read_frames(video + ".missing.mp4"))


def test_timeline_queries_and_releases_answers_on_video_time(video, pose_detector, tmp_path):
    vlm = ScriptedVLM(["Move right with slow down", "Move left with stop"], latency_s=0.9)
    config = FootageConfig(every_s=0.5, ego_v=0.4, advisor=gating_everything())
    out = tmp_path / "annotated.mp4"
    rows, stats = run_footage(video, pose_detector, vlm, config, out_video=out)

    assert [r.t for r in rows] == pytest.approx([0.0, 0.5, 1.0, 1.5, 2.0, 2.5])
    assert all(r.cues == ["person"] for r in rows)  # the tiny model always finds "people"
    queried = [r.t for r in rows if r.queried]
    assert queried[0] == 0.0 and len(vlm.requests) == len(queried) == stats["queries"]
    # the first answer arrives 0.9 s of video time later: at the first frame after that
    answered = [r for r in rows if r.answer]
    assert answered[0].t == pytest.approx(1.0)
    assert answered[0].answer == "Move right with slow down"
    assert all(r.behavior is None for r in rows if r.t < 1.0)
    first = answered[0]
    assert first.behavior == "Move right with slow down"
    assert first.w_h < 0 and first.v_h < 0.4  # right turn, slower than the assumed 0.4 m/s
    assert first.latency_s == pytest.approx(0.9)
    # the VLM saw the video frame and the assumed ego state
    assert vlm.requests[0].image.shape == (240, 320, 3)
    assert "0.4" in vlm.requests[0].prompt
    assert out.is_file() and len(list(read_frames(out))) == len(rows)


def test_no_cue_no_query(video, pose_detector):
    vlm = ScriptedVLM(["Move right with slow down"], latency_s=0.1)
    strict = AdvisorConfig(min_person_height_px=10_000.0)  # no box is that tall
    rows, stats = run_footage(video, pose_detector, vlm, FootageConfig(every_s=1.0, advisor=strict))
    assert stats["queries"] == 0 and vlm.requests == []
    assert not any(r.queried or r.behavior for r in rows)
    assert all(r.detections for r in rows)  # detections are still reported


def test_unparseable_answer_is_a_failure_row(video, pose_detector):
    vlm = ScriptedVLM(["I would rather not say"], latency_s=0.0)
    config = FootageConfig(every_s=1.0, advisor=gating_everything())
    rows, stats = run_footage(video, pose_detector, vlm, config)
    assert rows[0].queried and rows[0].failure == "unparseable" and rows[0].behavior is None
    assert stats["failures"]["unparseable"] >= 1


def test_timeline_row_and_files(tmp_path):
    advice = Advice(v_h=0.1, w_h=-0.3, weight=0.5, behavior=Behavior("right", "slow down"),
                    answer="Move right with slow down", latency_s=2.0)  # fmt: skip
    events = [
        QueryEvent(1.0, "query_started", cues=("person",)),
        QueryEvent(1.0, "query_answered", answer="Move right with slow down"),
    ]
    row = timeline_row(3, 1.0, [{"kind": "person"}], {"person"}, events, advice)
    assert row.queried and row.answer == "Move right with slow down"
    assert (row.behavior, row.v_h, row.w_h, row.weight) == ("Move right with slow down", 0.1,
                                                            -0.3, 0.5)  # fmt: skip
    assert "Move right" in format_row(row)
    path = tmp_path / "timeline.jsonl"
    save_timeline([row, TimelineRow(t=1.5, frame=4)], path)
    assert load_timeline(path) == [row, TimelineRow(t=1.5, frame=4)]
    assert json.loads(path.read_text().splitlines()[0])["queried"] is True


def test_cli_ask_video_writes_timeline_and_annotated_video(video, tiny_yolo_weights, tmp_path):
    from typer.testing import CliRunner

    from vlm_social_nav.cli import app

    log = tmp_path / "queries.jsonl"
    log.write_text(json.dumps({"key": "k", "answer": "Move left with stop"}) + "\n")
    out = tmp_path / "out"
    runner = CliRunner()
    args = ["ask", "--video", video, "--vlm", f"replay:{log}", "--every", "1.0",
            "--pose-weights", str(tiny_yolo_weights["pose"]), "--out", str(out)]  # fmt: skip
    result = runner.invoke(app, [*args, "--json"])
    assert result.exit_code == 0, result.output
    payload = json.loads(result.output.strip().splitlines()[-1])
    assert [r["t"] for r in payload["rows"]] == pytest.approx([0.0, 1.0, 2.0])
    assert len(load_timeline(out / "timeline.jsonl")) == 3
    assert len(list(read_frames(out / "annotated.mp4"))) == 3
    printed = runner.invoke(app, args)
    assert printed.exit_code == 0 and "t [s]" in printed.output

    no_detector = runner.invoke(app, ["ask", "--video", video, "--vlm", f"replay:{log}"])
    assert no_detector.exit_code == 2 and "--pose-weights" in no_detector.output
    missing = runner.invoke(app, ["ask", "--video", str(tmp_path / "none.mp4"), "--vlm",
                                  f"replay:{log}", "--weights", "x.pt"])  # fmt: skip
    assert missing.exit_code == 2 and "not found" in missing.output
