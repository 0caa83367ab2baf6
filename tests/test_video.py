"""Episode videos: map beside the camera frame, captioned, written atomically as MP4."""

from __future__ import annotations

import imageio.v2 as imageio
import numpy as np
import pytest

from vlm_social_nav.eval.record import EpisodeRecord, PedestrianStep, StepRecord
from vlm_social_nav.eval.video import (
    TITLE_SIZE_PX,
    EpisodeVideo,
    VideoConfig,
    door_rectangle,
    draw_title,
    latest_answer,
    map_extent,
    title_font,
    write_video,
)
from vlm_social_nav.types import Advice, DoorZone, QueryEvent


def make_record(n: int = 12) -> EpisodeRecord:
    steps = []
    for i in range(n):
        t = 0.1 * i
        steps.append(
            StepRecord(
                t=t,
                x=0.5 * t,
                y=0.0,
                theta=0.0,
                v=0.5,
                w=0.0,
                cmd_v=0.5,
                cmd_w=0.0,
                pedestrians=[PedestrianStep(7, 6.0 - t, 0.3, -1.0, 0.0, 0.25, gesturing=i > 8)],
                advice=Advice(0.2, -0.3, answer="Move right with slow down") if i >= 6 else None,
            )
        )
    return EpisodeRecord(
        scenario="toy",
        seed=3,
        policy="dwa",
        termination="timeout",
        dt=0.1,
        robot_radius=0.177,
        start=(0.0, 0.0),
        goal=(6.0, 0.0),
        goal_tolerance=0.3,
        timeout=1.2,
        expected="none",
        walls=[(-1.0, -1.4, 7.0, -1.4), (-1.0, 1.4, 7.0, 1.4)],
        doors=[DoorZone(0, (3.0, 1.4), width=1.0, yaw=0.0, zone_depth=1.0)],
        steps=steps,
    )


def test_write_video_one_frame_per_step(tmp_path):
    record = make_record()
    camera = [np.full((240, 320, 3), 40 * (i % 5), np.uint8) for i in range(len(record.steps))]
    path = write_video(record, camera, tmp_path / "episode.mp4")
    frames = list(imageio.get_reader(path).iter_data())
    assert len(frames) == len(record.steps)
    assert frames[0].shape == (400, 960, 3)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["episode.mp4"]
    # The right half shows the camera frame: a white frame makes it brighter than a black one.
    right = slice(500, 940)
    assert frames[1][60:380, right].mean() > frames[0][60:380, right].mean() + 10


def test_caption_shows_the_latest_answer(tmp_path):
    record = make_record()
    black = [np.zeros((240, 320, 3), np.uint8)] * len(record.steps)
    frames = list(imageio.get_reader(write_video(record, black, tmp_path / "v.mp4")).iter_data())
    caption_box = (slice(45, 70), slice(495, 760))
    # Before the first answer the caption is short; after it the longer text lights more pixels.
    assert frames[7][caption_box].mean() > frames[3][caption_box].mean()


def test_latest_answer_prefers_query_events():
    step = make_record().steps[8]
    assert latest_answer(step, None) == "Move right with slow down"
    step.queries = [QueryEvent(0.8, "query_answered", answer="Move straight with stop")]
    assert latest_answer(step, "x") == "Move straight with stop"
    empty = make_record().steps[0]
    assert latest_answer(empty, "Move left with constant") == "Move left with constant"


def test_failures_leave_nothing_behind(tmp_path):
    record = make_record()
    with pytest.raises(ValueError, match="frames"):
        write_video(record, [None], tmp_path / "v.mp4")
    with (
        pytest.raises(RuntimeError),
        EpisodeVideo(tmp_path / "w.mp4", record.walls, record.goal, record.start, 0.177) as video,
    ):
        video.add(record.steps[0], None)
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_geometry_helpers_and_config():
    assert map_extent([(0, 0, 4, 0)], [(1, 2)], 0.5) == (-0.5, 4.5, -0.5, 2.5)
    xs, ys = door_rectangle(DoorZone(0, (1.0, 1.0), width=2.0, yaw=0.0, zone_depth=0.5))
    assert (xs.min(), xs.max(), ys.min(), ys.max()) == (0.0, 2.0, 0.5, 1.5)
    assert (xs[0], ys[0]) == (xs[-1], ys[-1])  # closed
    with pytest.raises(ValueError, match="multiple of 16"):
        VideoConfig(width=1000)


def test_the_title_line_is_written_into_the_top_band_only():
    frame = np.full((96, 320, 3), 255, np.uint8)
    out = draw_title(frame, "frontal_approach   t =   1.0 s", title_font(TITLE_SIZE_PX))
    ink = np.any(out < 128, axis=2)
    rows, cols = np.nonzero(ink)
    assert len(rows) > 50  # letters, in black
    assert rows.max() <= TITLE_SIZE_PX + 4 and cols.min() >= 4  # in the top-left band
    assert np.all(out[TITLE_SIZE_PX + 6 :] == 255)  # below it, the frame is untouched
    longer = draw_title(frame, "frontal_approach   t =  12.0 s", title_font(TITLE_SIZE_PX))
    assert not np.array_equal(longer, out)  # the text, not a fixed stamp


def test_the_encoder_preset_reaches_ffmpeg(tmp_path):
    """libx264's ultrafast preset leaves out most of its compression tools (no B-frames, no
    CABAC): the same frames, a gradient sliding one pixel a step, come out much larger than
    with veryfast (the default). A preset that never reached ffmpeg would give one size."""
    record = make_record()
    ramp = np.add.outer(np.arange(240), np.arange(320 + len(record.steps))) % 256
    sliding = [np.repeat(ramp[:, i : i + 320, None], 3, axis=2).astype(np.uint8)
               for i in range(len(record.steps))]  # fmt: skip
    sizes = {}
    for preset in ("ultrafast", "veryfast"):
        config = VideoConfig(width=320, height=160, preset=preset)
        path = write_video(record, sliding, tmp_path / f"{preset}.mp4", config)
        sizes[preset] = path.stat().st_size
    assert sizes["ultrafast"] > 1.5 * sizes["veryfast"], sizes
    assert VideoConfig().preset == "veryfast"
    with pytest.raises(ValueError, match="preset"):
        VideoConfig(preset="warp")
