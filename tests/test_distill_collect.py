"""`vlm_social_nav.distill.collect.collect`: the teacher's answers at the advisor's query
moments of real (short) vlm_social_nav episodes. Pins down: one sample per query the advisor
started (checked against a plain run's query events), the frames at the camera's shape,
determinism for a seed, no half-written dataset, the oracle agreeing with itself, and the
policy's `wrap_backend` hook."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from vlm_social_nav.distill.collect import CollectConfig, collect
from vlm_social_nav.distill.dataset import load_image, read_manifest
from vlm_social_nav.eval.runner import EpisodeRunner
from vlm_social_nav.policies.base import make_policy
from vlm_social_nav.sim.scenario import load_scenario
from vlm_social_nav.sim.world import WorldConfig

# narrow_doorway asks its first questions within 3 s of simulated time (2 per seed), so a
# 3 s episode is short (well under a second of wall time) and still has queries.
SCENARIO = "narrow_doorway"
TIMEOUT_S = 3.0
CAMERA = {"width": 96, "height": 64}  # not the default 320 x 240: the frames follow the config
CONFIG = CollectConfig(
    scenarios=[SCENARIO],
    seeds=[0, 1],
    timeout_s=TIMEOUT_S,
    world_config={"camera": CAMERA},
)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("distill") / "ds"
    return out, collect(out, CONFIG)


def reference_queries(seed: int) -> list[Any]:
    """The query_started events of the same episode run the plain way (no recorder)."""
    scenario = load_scenario(SCENARIO).model_copy(update={"timeout": TIMEOUT_S})
    policy = make_policy("vlm_social_nav")
    try:
        record = EpisodeRunner(scenario, policy, WorldConfig(camera=CAMERA)).run(seed)
    finally:
        policy.close()
    return [q for s in record.steps for q in s.queries if q.event == "query_started"], record


def test_one_sample_per_started_query(dataset: tuple[Path, dict[str, Any]]) -> None:
    """Episodes in seed order; per episode one sample per query_started event of a plain run
    of the same episode, with its time, cues and ego state, and the answer that run's advisor
    got for it."""
    out, data = dataset
    samples = read_manifest(out)
    assert [e["episode"] for e in data["episodes"]] == [
        "narrow_doorway-s0000",
        "narrow_doorway-s0001",
    ]
    for seed in (0, 1):
        starts, record = reference_queries(seed)
        mine = [s for s in samples if s.seed == seed]
        assert len(starts) > 0
        assert len(mine) == len(starts)
        assert [s.t for s in mine] == [q.t for q in starts]
        assert [s.cues for s in mine] == [sorted(q.cues) for q in starts]
        assert [(s.v, s.w) for s in mine] == [(q.v, q.w) for q in starts]
        answered = {
            q.t_start: q.answer
            for st in record.steps
            for q in st.queries
            if q.event == "query_answered"
        }
        for s in mine:
            if s.t in answered:
                assert s.answer == answered[s.t]
            assert s.episode == f"narrow_doorway-s000{seed}"
            assert s.teacher == "oracle" and s.scenario == "narrow_doorway"
            assert s.labelled and f"Move {s.direction} with {s.speed}" == s.answer
            assert s.scene is not None
            assert "- linear velocity: " in s.prompt
    assert data["queries"] == len(samples) and data["failed"] == 0
    assert data["counts"]["samples"] == len(samples)


def test_frames_have_the_cameras_shape(dataset: tuple[Path, dict[str, Any]]) -> None:
    """Every frame is readable, HxWx3 uint8 at the configured camera size (64 x 96), and a
    real render (not one flat colour)."""
    out, _ = dataset
    for s in read_manifest(out):
        image = load_image(out, s)
        assert image.shape == (CAMERA["height"], CAMERA["width"], 3)
        assert image.dtype == np.uint8
        assert image.std() > 0


def test_deterministic_for_a_seed(dataset: tuple[Path, dict[str, Any]], tmp_path: Path) -> None:
    """A second collect of the same config gives the same manifest and frames byte for
    byte, and the same dataset.json."""
    out, _ = dataset
    again = tmp_path / "again"
    collect(again, CONFIG)
    assert (again / "manifest.jsonl").read_bytes() == (out / "manifest.jsonl").read_bytes()
    assert (again / "dataset.json").read_bytes() == (out / "dataset.json").read_bytes()
    names = sorted(p.name for p in (out / "images").iterdir())
    assert names == sorted(p.name for p in (again / "images").iterdir())
    for name in names:
        assert (again / "images" / name).read_bytes() == (out / "images" / name).read_bytes()


def test_oracle_agrees_with_itself(dataset: tuple[Path, dict[str, Any]]) -> None:
    """The oracle re-asked (fresh per episode, in manifest order, scene from the JSON) gives
    every answer it gave during the collect."""
    from vlm_social_nav.distill.evaluate import evaluate

    out, data = dataset
    report = evaluate(out, "oracle")
    assert report["n"] == data["counts"]["labelled"] > 0
    assert (report["agreement"], report["direction"], report["speed"]) == (1.0, 1.0, 1.0)
    assert report["failed"] == report["unparsed"] == report["skipped"] == 0


def test_exception_leaves_nothing(tmp_path: Path) -> None:
    """An exception after the first episode (from the progress callback) leaves no dataset
    folder and no temp folder."""
    calls = []

    def progress(done: int, total: int, info: dict[str, Any]) -> None:
        calls.append((done, total, info["episode"]))
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        collect(tmp_path / "ds", CONFIG, progress=progress)
    assert calls == [(1, 2, "narrow_doorway-s0000")]
    assert list(tmp_path.iterdir()) == []


def test_refuses_existing_output(tmp_path: Path) -> None:
    """A non-empty output folder is refused before any episode runs unless force."""
    out = tmp_path / "ds"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    with pytest.raises(ValueError, match="exists and is not empty"):
        collect(out, CONFIG.model_copy(update={"seeds": [0]}))
    assert (out / "keep.txt").read_text() == "mine"
    collect(out, CONFIG.model_copy(update={"seeds": [0]}), force=True)
    assert not (out / "keep.txt").exists() and (out / "manifest.jsonl").is_file()


def test_wrap_backend_sees_every_query() -> None:
    """The vlm_social_nav policy's `wrap_backend` hook: the advisor asks the wrapper, which
    sees one call per started query (the advisor's own count)."""
    from vlm_social_nav.policies.vlm_social_nav import VLMSocialNavOptions, VLMSocialNavPolicy
    from vlm_social_nav.vlm.base import VLMReply, VLMRequest

    class Counting:
        name = "counting"

        def __init__(self, inner: Any) -> None:
            self.inner, self.calls = inner, 0

        def query(self, request: VLMRequest) -> VLMReply:
            self.calls += 1
            return self.inner.query(request)

    wrappers: list[Counting] = []

    def wrap(backend: Any) -> Counting:
        wrappers.append(Counting(backend))
        return wrappers[-1]

    policy = VLMSocialNavPolicy(VLMSocialNavOptions(), wrap_backend=wrap)
    assert policy.backend is wrappers[0] and policy.advisor.backend is wrappers[0]
    scenario = load_scenario(SCENARIO).model_copy(update={"timeout": TIMEOUT_S})
    try:
        EpisodeRunner(scenario, policy).run(0)
        queries = policy.stats()["queries"]
    finally:
        policy.close()
    assert queries > 0 and wrappers[0].calls == queries


# -- rosbags, through the replay-bag path ---------------------------------------------------


def test_collect_from_bags(tmp_path: Path, tiny_yolo_weights: dict[str, str]) -> None:
    """Two small bags (test_replay_bag's: frames at 4 Hz stamped i / 4 + 0.03 s; the first
    1.5 s replayed) with a `replay:` teacher: for the first, one sample per query_started
    tick event of a plain replay of the same bag; for both, each sample with the bag frame
    that was the newest at its time (raw frames: exact pixels), no scene, the bag's stem as
    episode."""
    from test_replay_bag import IMAGE_HZ, frame, make_test_policy, write_bag
    from vlm_social_nav.data.bags import TopicMap
    from vlm_social_nav.distill.collect import collect_bags
    from vlm_social_nav.replay.bag import BagReplayConfig, replay_bag

    log = tmp_path / "teacher.jsonl"
    log.write_text('{"key": "k", "answer": "Move right with slow down", "latency_s": 0.5}\n')
    bags = [tmp_path / "first", tmp_path / "second.bag"]
    write_bag(bags[0], "ros2", TopicMap(), compressed=False)
    write_bag(bags[1], "ros1", TopicMap(), compressed=False)
    replay = BagReplayConfig(dt=0.1, goal_lookahead_s=1.0, duration_s=1.5)
    detector = {
        "pose_weights": tiny_yolo_weights["pose"],
        "imgsz": 320,
        "conf": 1e-4,
        "device": "cpu",
    }  # fmt: skip  (make_test_policy's)
    options = {
        "vlm_options": {"match": "order"},
        "advisor": {"min_person_height_px": 0.0, "min_score": 0.0},
    }
    data = collect_bags(
        bags, tmp_path / "ds", f"replay:{log}", detector, replay=replay, policy_options=options
    )
    samples = read_manifest(tmp_path / "ds")
    policy = make_test_policy(tiny_yolo_weights, str(log))
    try:
        ticks, _ = replay_bag(bags[0], policy, TopicMap(), replay)
    finally:
        policy.close()
    starts = [q for k in ticks for q in k.queries if q["event"] == "query_started"]
    first = [s for s in samples if s.episode == "first"]
    assert len(starts) > 0 and len(first) == len(starts)
    assert [s.t for s in first] == [q["t"] for q in starts]
    assert [e["episode"] for e in data["episodes"]] == ["first", "second"]
    for path in bags:
        mine = [s for s in samples if s.episode == path.stem]
        assert len(mine) > 0
        for s in mine:
            assert s.scenario == f"bag:{path.stem}" and s.seed is None and s.scene is None
            assert (s.direction, s.speed) == ("right", "slow down")
            newest = int((s.t - 0.03) * IMAGE_HZ + 1e-9)  # the frame stamped newest / 4 + 0.03
            np.testing.assert_array_equal(load_image(tmp_path / "ds", s), frame(newest))
    assert data["source"] == "bags" and data["queries"] == len(samples)
    with pytest.raises(ValueError, match="same name 'first'"):
        collect_bags([bags[0], bags[0]], tmp_path / "ds2", f"replay:{log}", detector)
    assert not (tmp_path / "ds2").exists()


def test_thread_mode_refused(tmp_path: Path) -> None:
    """The advisor must run in simulated mode (every question asked inside its tick)."""
    config = CONFIG.model_copy(update={"policy_options": {"mode": "thread"}})
    with pytest.raises(ValueError, match="mode='thread': collect runs the advisor in mode"):
        collect(tmp_path / "ds", config)
    assert list(tmp_path.iterdir()) == []


def test_recorder_keeps_calls_and_errors() -> None:
    """RecordingBackend passes requests through, keeps each with its reply or the error
    (re-raised), and forwards other attributes to the wrapped backend."""
    from vlm_social_nav.distill.collect import RecordingBackend
    from vlm_social_nav.vlm.base import VLMError, VLMReply, VLMRequest

    class Inner:
        name = "inner"
        last_rule = "gesture"

        def query(self, request: VLMRequest) -> VLMReply:
            if request.prompt == "bad":
                raise VLMError("no")
            return VLMReply(text=f"echo {request.prompt}", latency_s=0.5)

    recorder = RecordingBackend(Inner())
    assert recorder.query(VLMRequest("a")).text == "echo a"
    with pytest.raises(VLMError, match="no"):
        recorder.query(VLMRequest("bad"))
    assert [(c.request.prompt, c.reply, type(c.error)) for c in recorder.calls] == [
        ("a", VLMReply("echo a", 0.5), type(None)),
        ("bad", None, VLMError),
    ]
    assert recorder.name == "inner" and recorder.last_rule == "gesture"


def test_failing_teacher(tmp_path: Path) -> None:
    """A teacher that fails some questions (HTTP 500) and talks nonsense on others: a failed
    question is no sample (its index is skipped in the ids) and is counted; a nonsense answer
    is an unlabelled sample. Checked against a plain run with the same faulty teacher."""
    teacher = "faulty:oracle?error_rate=0.4&nonsense_rate=0.4&seed=0"
    config = CONFIG.model_copy(update={"teacher": teacher, "seeds": [0], "timeout_s": 6.0})
    data = collect(tmp_path / "ds", config)
    samples = read_manifest(tmp_path / "ds")
    scenario = load_scenario(SCENARIO).model_copy(update={"timeout": 6.0})
    policy = make_policy("vlm_social_nav", vlm=teacher)
    try:
        record = EpisodeRunner(scenario, policy, WorldConfig(camera=CAMERA)).run(0)
    finally:
        policy.close()
    events = [q for s in record.steps for q in s.queries]
    started = [q.t for q in events if q.event == "query_started"]
    http = {q.t_start for q in events if q.event == "query_failed" and q.kind == "http_error"}
    nonsense = {q.t_start for q in events if q.event == "query_failed" and q.kind == "unparseable"}
    assert http and nonsense  # the seed gives both kinds here
    assert data["failed"] == len(http) and data["queries"] == len(started)
    kept = [k for k, t in enumerate(started) if t not in http]
    assert [s.id for s in samples] == [f"narrow_doorway-s0000-q{k:03d}" for k in kept]
    assert {s.t for s in samples if not s.labelled} == nonsense
    assert data["counts"]["unlabelled"] == len(nonsense)


def test_request_tracks_are_the_requests_people_in_the_robot_frame() -> None:
    """A robot at (2, 1) facing -x (theta = pi): a person at (0, 1) walking +x is 2 m ahead
    walking toward it; no people or no state: None (no tracker)."""
    import math

    from vlm_social_nav.distill.collect import request_tracks
    from vlm_social_nav.types import RobotState, TrackedPerson
    from vlm_social_nav.vlm.base import VLMRequest

    person = TrackedPerson(id=3, x=0.0, y=1.0, vx=1.0, vy=0.0, radius=0.3)
    state = RobotState(2.0, 1.0, math.pi, 0.5, 0.0)
    got = request_tracks(VLMRequest("p", people=(person,), state=state))
    np.testing.assert_allclose(got, [(2.0, 0.0, -1.0, 0.0, 0.3)], atol=1e-12)
    assert request_tracks(VLMRequest("p", people=(person,))) is None
    assert request_tracks(VLMRequest("p", state=state)) is None
    assert request_tracks(VLMRequest("p", people=(), state=state)) == []


def test_random_scenes_collect_with_the_trackers_people(tmp_path: Path) -> None:
    """`random_scenes` episodes come after the scenarios, named by the generated scene; each
    sample keeps the advisor's tracks in the robot frame: every person of the simulator's
    truth ahead within 5 m has a track within 0.3 m (the scan tracker's error is
    centimetres; a spurious extra track beside a person passing the robot can occur)."""
    from vlm_social_nav.sim.random_scenes import random_scenario

    index = next(i for i in range(100) if random_scenario(i).title.endswith("(oncoming)"))
    config = CollectConfig(scenarios=[], random_scenes=[index], seeds=[0], timeout_s=8.0)
    data = collect(tmp_path / "ds", config)
    assert data["scenarios"] == [f"random_0_{index}"]
    samples = read_manifest(tmp_path / "ds")
    assert samples and all(s.scenario == f"random_0_{index}" for s in samples)
    checked = 0
    for s in samples:
        tracks = s.track_array()
        for person in s.scene["people"]:
            if person["x"] > 0 and np.hypot(person["x"], person["y"]) < 5.0:
                gaps = np.hypot(tracks[:, 0] - person["x"], tracks[:, 1] - person["y"])
                assert len(gaps) and gaps.min() < 0.3
                checked += 1
    assert checked >= 2
    with pytest.raises(ValueError, match="no episodes"):
        CollectConfig(scenarios=[], seeds=[0])
    with pytest.raises(ValueError, match="indices must be >= 0"):
        CollectConfig(scenarios=[], random_scenes=[-1], seeds=[0])
