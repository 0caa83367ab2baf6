"""`vsn run --rerun` and `vsn replay-bag --rerun`: recordings read back with Rerun's own reader.

Counts are what the episode or the replay did, per tick: one robot pose per step, one set of
candidate rollouts per planned tick (the runner's final step has no plan: cleared there), one
camera frame per tick the camera was rendered (the advisor renders at each query start), one
text entry per VLM query event.
"""

from __future__ import annotations

import math
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

try:  # the viz extra: `make test` installs it (in .[all]); these tests are never skipped
    from rerun.chunk import RrdReader
except ModuleNotFoundError as exc:
    raise ImportError("tests/test_rerun.py needs rerun-sdk: pip install -e '.[viz]'") from exc

from vlm_social_nav.cli import app
from vlm_social_nav.data.bags import BagWriter
from vlm_social_nav.eval.runner import EpisodeRunner
from vlm_social_nav.perception.base import register_detector
from vlm_social_nav.policies.base import make_policy
from vlm_social_nav.replay.bag import BagReplayConfig, replay_bag
from vlm_social_nav.sim.scenario import load_scenario
from vlm_social_nav.types import (
    Command,
    Detection,
    DoorZone,
    LaserScan,
    Observation,
    RobotState,
)
from vlm_social_nav.viz.rerun_log import RERUN_MISSING, RerunLog, cost_colors
from vlm_social_nav.vlm.base import VLMReply, VLMRequest, register_backend

K_DEFAULT = 21 * 41  # the default planner's candidates (v_samples x w_samples)


def read_rrd(path: Path) -> tuple[Counter, dict, dict]:
    """(entity, component) -> non-null cells, temporal and static; and each temporal
    component's cells in tick order."""
    temporal: Counter = Counter()
    static: Counter = Counter()
    cells: dict[tuple[str, str], list] = {}
    for chunk in RrdReader(path).stream():
        batch = chunk.to_record_batch()
        ticks = batch.column("tick").to_pylist() if "tick" in batch.schema.names else None
        for name in batch.schema.names:
            if ":" not in name:
                continue  # row ids and timelines
            values = batch.column(name).to_pylist()
            present = [(i, v) for i, v in enumerate(values) if v is not None]
            key = (chunk.entity_path, name)
            (static if chunk.is_static else temporal)[key] += len(present)
            if ticks is not None:
                cells.setdefault(key, []).extend((ticks[i], v) for i, v in present)
    ordered = {k: [v for _, v in sorted(c, key=lambda tv: tv[0])] for k, c in cells.items()}
    return temporal, static, ordered


# -- pure parts ---------------------------------------------------------------------------------


def test_cost_colours_run_green_to_red_over_the_admissible_totals():
    colors = cost_colors(np.array([1.0, 2.0, 3.0, np.inf]), np.array([True, True, True, False]))
    # (total - 1) / (3 - 1) = 0, 0.5, 1: red 255 * share, green 255 * (1 - share); 127.5 -> 128
    assert colors.tolist() == [[0, 255, 0], [128, 128, 0], [255, 0, 0], [160, 160, 160]]
    assert cost_colors(np.array([5.0, 5.0]), np.array([True, True])).tolist() == [[0, 255, 0]] * 2


def test_the_map_is_static_and_a_failed_run_leaves_no_file(tmp_path):
    path = tmp_path / "map.rrd"
    door = DoorZone(id=0, center=(2.0, 0.0), width=1.0, yaw=0.0, zone_depth=0.5)
    with RerunLog(path) as log:
        log.log_map([(0.0, 1.0, 4.0, 1.0), (0.0, -1.0, 4.0, -1.0)], [door], (0.0, 0.0),
                    (4.0, 0.0), robot_radius=0.25)  # fmt: skip
    temporal, static, _ = read_rrd(path)
    assert not temporal
    assert static[("/world/walls", "LineStrips2D:strips")] == 1
    assert static[("/world/doors", "LineStrips2D:strips")] == 1
    assert static[("/world/robot", "Points2D:radii")] == 1
    strips = next(
        c.to_record_batch().column("LineStrips2D:strips").to_pylist()[0]
        for c in RrdReader(path).stream()
        if c.entity_path == "/world/doors"
    )
    # the zone: +-0.5 m along the wall (x), +-0.5 m across (y), closed
    corners = [(2.5, 0.5), (1.5, 0.5), (1.5, -0.5), (2.5, -0.5), (2.5, 0.5)]
    np.testing.assert_allclose(np.array(strips[0]), corners, atol=1e-6)

    failed = tmp_path / "failed.rrd"
    with pytest.raises(RuntimeError), RerunLog(failed):
        raise RuntimeError("the episode failed")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["map.rrd"]  # no partial file left


# -- an episode ---------------------------------------------------------------------------------


def test_an_episode_recording_has_every_tick(tmp_path):
    scenario = load_scenario("frontal_gesture").model_copy(update={"timeout": 2.0})
    # every visible person is a cue: the student (which reads the frame, so one is rendered
    # per question; the oracle gets none) is asked at t = 0 and then every 1 s; the
    # simulator's tracks: the scan tracker sees the person only from 10 m
    policy = make_policy(
        "vlm_social_nav",
        vlm="student",
        advisor={"min_person_height_px": 0.0},
        tracker="ground_truth",
    )
    path = tmp_path / "episode.rrd"
    with RerunLog(path) as log:
        record = EpisodeRunner(scenario, policy, observer=log).run(0)
        log.log_map(record.walls, record.doors, record.start, record.goal, record.robot_radius)
    policy.close()

    assert record.termination == "timeout"
    n = len(record.steps)
    assert n == 21  # t = 0.0, 0.1, ..., 2.0 s: 20 ticks and the final state
    events = [q for s in record.steps for q in s.queries]
    started = [q for q in events if q.event == "query_started"]
    answered = [q for q in events if q.event == "query_answered"]
    assert started and answered

    temporal, static, cells = read_rrd(path)
    assert temporal[("/world/robot", "Points2D:positions")] == n
    assert temporal[("/world/robot/heading", "Arrows2D:vectors")] == n
    assert temporal[("/world/robot/path", "LineStrips2D:strips")] == n
    assert temporal[("/plots/cmd_v", "Scalars:scalars")] == n
    assert temporal[("/world/people", "Points2D:positions")] == n  # someone in every step
    tracked = sum(1 for s in record.steps if s.tracks)
    assert tracked >= n - 1  # every tick the policy acted at
    assert temporal[("/world/tracks", "Points2D:positions")] == tracked
    assert temporal[("/world/tracks/velocity", "Arrows2D:vectors")] == tracked
    assert temporal[("/world/lidar", "Points2D:positions")] == n
    assert temporal[("/world/plan/candidates", "LineStrips2D:strips")] == n - 1
    assert temporal[("/world/plan/chosen", "LineStrips2D:strips")] == n - 1
    assert temporal[("/world/plan/candidates", "Clear:is_recursive")] == 1  # at the final step
    assert temporal[("/camera/image", "EncodedImage:blob")] == len(started)
    assert temporal[("/vlm/events", "TextLog:text")] == len(events)
    with_boxes = sum(1 for s in record.steps if s.detections)
    assert with_boxes > 0
    assert temporal[("/camera/image/detections", "Boxes2D:centers")] == with_boxes
    assert static[("/world/walls", "LineStrips2D:strips")] == 1
    assert static[("/world/goal", "Points2D:positions")] == 1

    # the values: poses, the path so far, the candidates (6 points each), the texts
    poses = cells[("/world/robot", "Points2D:positions")]
    np.testing.assert_allclose([p[0] for p in poses], [(s.x, s.y) for s in record.steps],
                               atol=1e-5)  # fmt: skip
    paths = cells[("/world/robot/path", "LineStrips2D:strips")]
    assert [len(p[0]) for p in paths] == list(range(1, n + 1))
    candidates = cells[("/world/plan/candidates", "LineStrips2D:strips")]
    assert all(len(c) == K_DEFAULT and all(len(s) == 6 for s in c) for c in candidates)
    first = np.array(candidates[0])
    start = [[record.steps[0].x, record.steps[0].y]] * K_DEFAULT
    np.testing.assert_allclose(first[:, 0], start, atol=1e-5)  # every rollout starts at the robot
    texts = [t[0] for t in cells[("/vlm/events", "TextLog:text")]]
    prompts = [t for t in texts if t.startswith("query started")]
    assert len(prompts) == len(started)
    assert all("prompt:" in t and "Answer Format:" in t for t in prompts)
    answers = [t for t in texts if t.startswith("answer")]
    assert [a.split(": ", 1)[1].split(" -> ")[0] for a in answers] == [
        repr(q.answer) for q in answered
    ]


# -- a bag replay -------------------------------------------------------------------------------


class Instant:
    name = "rerun_test_instant"

    def query(self, request: VLMRequest) -> VLMReply:
        return VLMReply(text="Move right with slow down", latency_s=0.0)


class LooksAndSeesOne:
    """A detector that looks at the camera and finds one tall person (track 7) in any frame."""

    def detect(self, obs: Observation) -> list[Detection]:
        if obs.image() is None:
            return []
        return [Detection("person", (100.0, 40.0, 160.0, 190.0), 0.9, track_id=7)]


register_backend("rerun_test_instant")(lambda arg="", **options: Instant())
register_detector("rerun_test_looks")(lambda **options: LooksAndSeesOne())


def write_replay_bag(path: Path) -> None:
    """2 s: odometry, scan and command at 10 Hz, a camera frame at 2.5 Hz (every 0.4 s)."""
    scan = LaserScan(ranges=np.full(90, 2.0), angle_min=-math.pi / 4,
                     angle_increment=(math.pi / 2) / 89, range_max=10.0)  # fmt: skip
    with BagWriter(path, storage="mcap") as bag:
        for i in range(20):
            t = 0.1 * i
            bag.write_odom(t, RobotState(0.3 * t, 0.0, 0.0, v=0.3))
            bag.write_scan(t + 0.01, scan)
            bag.write_cmd(t + 0.01, Command(0.3, 0.0))
            if i % 4 == 0:
                bag.write_image(t + 0.02, np.full((240, 320, 3), 90, np.uint8))


def test_a_bag_replay_recording_has_every_tick(tmp_path):
    bag = tmp_path / "bag"
    write_replay_bag(bag)
    policy = make_policy("vlm_social_nav", vlm="rerun_test_instant", detector="rerun_test_looks",
                         mode="simulated")  # fmt: skip
    path = tmp_path / "replay.rrd"
    try:
        with RerunLog(path) as log:
            ticks, _ = replay_bag(bag, policy, config=BagReplayConfig(dt=0.1), observer=log)
    finally:
        policy.close()
    n = len(ticks)
    assert n == 21  # t = 0.0 ... 1.9 s, and t = 2.0 s for the bag's last messages (1.91 s)
    temporal, static, cells = read_rrd(path)
    assert temporal[("/world/robot", "Points2D:positions")] == n
    assert temporal[("/world/goal", "Points2D:positions")] == n  # the goal moves in a replay
    assert temporal[("/world/plan/candidates", "LineStrips2D:strips")] == n  # a plan every tick
    assert ("/world/people", "Points2D:positions") not in temporal  # a bag has no truth
    # frames at 0.02, 0.42, ... 1.62 s, each fresh for max_staleness_s = 0.5 s: every tick but
    # the first (t = 0, before the first frame) sees one, and the detector looks at it
    assert [k.has_image for k in ticks] == [False] + [True] * (n - 1)
    assert temporal[("/camera/image", "EncodedImage:blob")] == n - 1
    assert temporal[("/camera/image/detections", "Boxes2D:centers")] == n - 1
    assert temporal[("/camera/image/detections", "Clear:is_recursive")] == 0  # none before
    labels = cells[("/camera/image/detections", "Boxes2D:labels")]
    assert labels[0] == ["person 7"]
    events = sum(len(k.queries) for k in ticks)
    assert events > 0 and temporal[("/vlm/events", "TextLog:text")] == events
    assert not static.get(("/world/walls", "LineStrips2D:strips"))  # a bag has no map


# -- the CLI ------------------------------------------------------------------------------------


def short_scenario(tmp_path: Path, timeout: float) -> Path:
    data = load_scenario("frontal_approach").model_dump(mode="json")
    data["timeout"] = timeout
    path = tmp_path / "short.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_cli_run_writes_the_recording(tmp_path):
    out, rrd = tmp_path / "out", tmp_path / "run.rrd"
    result = CliRunner().invoke(app, ["run", "--scenario", str(short_scenario(tmp_path, 1.0)),
                                      "--out", str(out), "--rerun", str(rrd)])  # fmt: skip
    assert result.exit_code == 0, result.output
    temporal, _, _ = read_rrd(rrd)
    assert temporal[("/world/robot", "Points2D:positions")] == 11  # t = 0.0 ... 1.0 s
    assert temporal[("/world/plan/candidates", "LineStrips2D:strips")] == 10  # dwa plans too
    assert ("/camera/image", "EncodedImage:blob") not in temporal  # dwa never looks
    assert str(rrd) in result.output


def test_cli_refuses_rerun_without_the_extra_or_a_bad_path(tmp_path, monkeypatch):
    runner = CliRunner()
    scenario = str(short_scenario(tmp_path, 1.0))
    bad = runner.invoke(app, ["run", "--scenario", scenario, "--out", str(tmp_path / "o"),
                              "--rerun", str(tmp_path / "run.txt")])  # fmt: skip
    assert bad.exit_code == 2 and ".rrd file" in bad.output
    assert not (tmp_path / "o").exists()

    monkeypatch.setitem(sys.modules, "rerun", None)  # as if rerun-sdk were not installed
    for args in (["run", "--scenario", scenario, "--out", str(tmp_path / "o")],
                 ["replay-bag", str(tmp_path), "--vlm", "oracle"]):  # fmt: skip
        result = runner.invoke(app, [*args, "--rerun", str(tmp_path / "x.rrd")])
        assert result.exit_code == 2, result.output
        assert result.output.strip().splitlines() == [f"error: {RERUN_MISSING}"]
        assert "Traceback" not in result.output
    assert not (tmp_path / "o").exists() and not (tmp_path / "x.rrd").exists()


def test_cli_replay_bag_writes_the_recording(tmp_path, tiny_yolo_weights):
    bag, rrd = tmp_path / "bag", tmp_path / "replay.rrd"
    write_replay_bag(bag)
    log = tmp_path / "queries.jsonl"
    log.write_text('{"key": "k", "answer": "Move right with slow down", "latency_s": 0.5}\n')
    args = ["replay-bag", str(bag), "--vlm", f"replay:{log}",
            "--pose-weights", str(tiny_yolo_weights["pose"]), "--imgsz", "320",
            "--device", "cpu", "--max-ticks", "5", "--out", str(tmp_path / "out"),
            "--rerun", str(rrd)]  # fmt: skip
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    temporal, _, _ = read_rrd(rrd)
    assert temporal[("/world/robot", "Points2D:positions")] == 5
    assert temporal[("/world/plan/candidates", "LineStrips2D:strips")] == 5
    # YOLO looks at every fresh frame: ticks 0.1 ... 0.4 s (the first frame is at 0.02 s)
    assert temporal[("/camera/image", "EncodedImage:blob")] == 4
    assert str(rrd) in result.output
