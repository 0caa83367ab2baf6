"""SocialAdvisor: gating, one query in flight, timeouts, decay, expiry, both modes, never blocks."""

from __future__ import annotations

import json
import math
import threading
import time

import numpy as np
import pytest

from vlm_social_nav.social.advisor import AdvisorConfig, SocialAdvisor, advice_weight, cue_kinds
from vlm_social_nav.types import Behavior, Detection, Observation, RobotState, TrackedPerson
from vlm_social_nav.vlm.base import VLMHTTPError, VLMReply, VLMRequest
from vlm_social_nav.vlm.faults import FaultyVLM

TALL_PERSON = Detection("person", (100, 20, 160, 200), score=0.9)  # 180 px tall
SMALL_PERSON = Detection("person", (100, 20, 120, 60), score=0.9)  # 40 px tall
GESTURE = Detection("gesture", (130, 30, 150, 60), score=0.8)
DOOR = Detection("door", (0, 0, 60, 200), score=0.7)


class ScriptedVLM:
    """Answers from a list (the last repeats), with a fixed reported latency."""

    name = "scripted"

    def __init__(self, answers=("Move right with slow down",), latency_s=0.0, error=None):
        self.answers = list(answers)
        self.latency_s = latency_s
        self.error = error
        self.requests: list[VLMRequest] = []

    def query(self, request: VLMRequest) -> VLMReply:
        self.requests.append(request)
        if self.error is not None:
            raise self.error
        text = self.answers[min(len(self.requests) - 1, len(self.answers) - 1)]
        return VLMReply(text=text, latency_s=self.latency_s)


def frame(t: float) -> np.ndarray:
    image = np.zeros((24, 32, 3), dtype=np.uint8)
    image[0, 0, 0] = int(t * 10) % 256
    return image


def obs_at(t: float, v: float = 0.4, w: float = 0.0, renders: list | None = None) -> Observation:
    def render() -> np.ndarray:
        if renders is not None:
            renders.append(t)
        return frame(t)

    return Observation(t=t, state=RobotState(0.0, 0.0, 0.0, v, w), goal=(5.0, 0.0), render=render)


def run(advisor, times, detections, v=0.4):
    out = []
    for t in times:
        obs = obs_at(t, v=v)
        out.append(
            advisor.observe(obs, detections(t) if callable(detections) else detections, obs.state)
        )
    return out


def ticks(t0, t1, dt=0.1):
    return [round(t0 + i * dt, 6) for i in range(round((t1 - t0) / dt) + 1)]


def test_gating_by_box_height_score_and_kind():
    config = AdvisorConfig()
    assert cue_kinds([SMALL_PERSON], config) == frozenset()
    assert cue_kinds([TALL_PERSON], config) == {"person"}
    assert cue_kinds([Detection("person", TALL_PERSON.box, score=0.1)], config) == frozenset()
    assert cue_kinds([SMALL_PERSON, GESTURE, DOOR], config) == {"gesture", "door"}
    assert cue_kinds([DOOR], AdvisorConfig(cue_kinds=["person"])) == frozenset()
    assert cue_kinds([SMALL_PERSON], AdvisorConfig(min_person_height_px=30)) == {"person"}
    with pytest.raises(ValueError, match="cue_kinds"):
        AdvisorConfig(cue_kinds=["dog"])


def test_no_cue_no_query_and_no_rendering():
    backend = ScriptedVLM()
    advisor = SocialAdvisor(backend, mode="simulated")
    renders: list[float] = []
    for t in ticks(0, 3):
        assert advisor.observe(obs_at(t, renders=renders), [SMALL_PERSON]) is None
    assert backend.requests == [] and renders == []
    assert advisor.stats()["queries"] == 0


class SceneOnlyVLM(ScriptedVLM):
    """A backend that declares it never looks at the frame (like the oracle)."""

    reads_image = False


@pytest.mark.parametrize(
    ("backend", "log", "rendered"),
    [
        (ScriptedVLM(), False, True),  # no declaration: it reads the frame
        (SceneOnlyVLM(), False, False),
        (SceneOnlyVLM(), True, True),  # the query log keeps the frame's hash
        (FaultyVLM(SceneOnlyVLM()), False, False),  # a wrapper reads what it wraps
        (FaultyVLM(ScriptedVLM()), False, True),
    ],
)
def test_the_frame_is_rendered_only_for_a_backend_that_reads_it(tmp_path, backend, log, rendered):
    config = AdvisorConfig(log_path=str(tmp_path / "q.jsonl") if log else None)
    advisor = SocialAdvisor(backend, config, mode="simulated")
    renders: list[float] = []
    advisor.observe(obs_at(0.0, renders=renders), [TALL_PERSON])
    advisor.close()
    inner = backend.inner if isinstance(backend, FaultyVLM) else backend
    assert len(inner.requests) == 1
    assert renders == ([0.0] if rendered else [])
    image = inner.requests[0].image
    assert (image is not None) == rendered
    if rendered:
        assert np.array_equal(image, frame(0.0))


def test_simulated_release_after_latency_with_query_time_velocity():
    backend = ScriptedVLM(["Move right with slow down"], latency_s=2.0)
    # the paper's advisor (reflexes off): eq. 3 from the velocity when asked
    config = AdvisorConfig(refresh_after_s=None, reflexes=False)
    advisor = SocialAdvisor(backend, config, mode="simulated")
    results = []
    for t in ticks(0, 2.5):
        v = 0.5 if t == 0 else 0.2  # the velocity when asked is the one that counts
        obs = obs_at(t, v=v)
        results.append((t, advisor.observe(obs, [TALL_PERSON], obs.state)))
    assert len(backend.requests) == 1
    request = backend.requests[0]
    assert request.simulated and "- linear velocity: 0.50" in request.prompt
    assert np.array_equal(request.image, frame(0.0))
    before = [a for t, a in results if t < 2.0]
    after = [(t, a) for t, a in results if t >= 2.0]
    assert all(a is None for a in before)
    assert all(a is not None for _, a in after)
    t, advice = after[0]
    assert advice.behavior == Behavior("right", "slow down")
    # eq. 3 from the velocity when asked, by hand: 0.5 - 0.15 (slow down), -0.3 (right)
    assert (advice.v_h, advice.w_h) == pytest.approx((0.35, -0.3))
    assert advice.issued_at == pytest.approx(2.0) and advice.age == pytest.approx(0.0)
    assert advice.latency_s == 2.0 and advice.weight == pytest.approx(1.0)
    assert advice.answer == "Move right with slow down"
    t, last = after[-1]
    assert last.weight == pytest.approx(advice_weight(t - 2.0, 2.5))
    assert last.weight < 1.0


def test_weight_halves_per_half_life_and_advice_expires():
    config = AdvisorConfig(half_life_s=1.0, ttl_s=3.0, refresh_after_s=None, min_interval_s=10)
    advisor = SocialAdvisor(ScriptedVLM(), config, mode="simulated")
    results = dict(zip(ticks(0, 4), run(advisor, ticks(0, 4), [TALL_PERSON]), strict=True))
    assert results[0.0].weight == pytest.approx(1.0)  # latency 0: usable at once
    assert results[1.0].weight == pytest.approx(0.5)
    assert results[2.0].weight == pytest.approx(0.25)
    assert results[2.9] is not None and results[3.0] is None  # ttl
    events = [e.event for e in advisor.drain_events()]
    assert events == ["query_started", "query_answered", "advice_expired"]
    assert advisor.drain_events() == []


def test_one_query_in_flight_and_min_interval():
    backend = ScriptedVLM(latency_s=3.0)
    config = AdvisorConfig(min_interval_s=1.0, refresh_after_s=1.0)
    advisor = SocialAdvisor(backend, config, mode="simulated")
    run(advisor, ticks(0, 2.9), [TALL_PERSON])
    assert len(backend.requests) == 1  # still in flight
    run(advisor, ticks(3.0, 3.9), [TALL_PERSON])
    assert len(backend.requests) == 1  # answered at 3.0, fresh until refresh_after_s
    run(advisor, ticks(4.0, 4.0), [TALL_PERSON])
    assert len(backend.requests) == 2
    starts = [e.t for e in advisor.drain_events() if e.event == "query_started"]
    assert starts == [0.0, 4.0]


def test_cue_change_asks_again():
    backend = ScriptedVLM(["Move right with slow down", "Move straight with stop"])
    config = AdvisorConfig(refresh_after_s=None, min_interval_s=0.5)
    advisor = SocialAdvisor(backend, config, mode="simulated")
    results = run(
        advisor, ticks(0, 2), lambda t: [TALL_PERSON, GESTURE] if t >= 1.0 else [TALL_PERSON]
    )
    assert len(backend.requests) == 2
    assert results[9].behavior == Behavior("right", "slow down")
    assert results[10].behavior == Behavior("straight", "stop")
    assert results[10].v_h == 0.0


def test_cues_gone_drops_the_advice():
    config = AdvisorConfig(cue_lost_s=0.5, refresh_after_s=None)
    advisor = SocialAdvisor(ScriptedVLM(), config, mode="simulated")
    results = dict(
        zip(
            ticks(0, 2),
            run(advisor, ticks(0, 2), lambda t: [TALL_PERSON] if t < 1 else []),
            strict=True,
        )
    )
    assert results[0.9] is not None
    assert results[1.4] is not None  # a flicker of the detector is tolerated
    assert results[1.5] is None
    assert "advice_dropped" in [e.event for e in advisor.drain_events()]


def test_simulated_timeout_and_failures_by_kind():
    config = AdvisorConfig(query_timeout_s=2.0, failure_backoff_s=1.0, min_interval_s=0.0)
    backend = ScriptedVLM(["Move right with slow down"], latency_s=5.0)
    advisor = SocialAdvisor(backend, config, mode="simulated")
    results = run(advisor, ticks(0, 3.9), [TALL_PERSON])
    assert all(a is None for a in results)
    stats = advisor.stats()
    assert stats["failures"]["timeout"] == 1
    assert stats["queries"] == 2  # the second started after the backoff, at 3.0
    failed = [e for e in advisor.drain_events() if e.event == "query_failed"]
    assert failed[0].t == pytest.approx(2.0) and failed[0].kind == "timeout"

    advisor = SocialAdvisor(ScriptedVLM(["I cannot tell."]), config, mode="simulated")
    run(advisor, ticks(0, 0.5), [TALL_PERSON])
    assert advisor.stats()["failures"]["unparseable"] == 1

    error = VLMHTTPError("HTTP 500")
    advisor = SocialAdvisor(ScriptedVLM(error=error), config, mode="simulated")
    run(advisor, ticks(0, 0.5), [TALL_PERSON])
    assert advisor.stats()["failures"]["http_error"] == 1

    advisor = SocialAdvisor(ScriptedVLM(error=RuntimeError("bug")), config, mode="simulated")
    assert run(advisor, ticks(0, 0.5), [TALL_PERSON])[-1] is None
    assert advisor.stats()["failures"]["error"] == 1


def test_failing_vlm_means_no_social_cost_in_the_planner():
    from vlm_social_nav.planner import DWAConfig, DWAPlanner

    backend = FaultyVLM(ScriptedVLM(), error_rate=1.0, seed=3)
    advisor = SocialAdvisor(backend, AdvisorConfig(failure_backoff_s=0.2), mode="simulated")
    planner = DWAPlanner(DWAConfig())
    obstacles = np.array([[3.0, 1.0]])
    for t in ticks(0, 2):
        obs = obs_at(t)
        advice = advisor.observe(obs, [TALL_PERSON], obs.state)
        assert advice is None
        plan = planner.plan(obs.state, obs.goal, obstacles, advice=advice)
        baseline = planner.plan(obs.state, obs.goal, obstacles, advice=None)
        assert plan.command == baseline.command
        assert not np.any(plan.costs["social"])
    stats = advisor.stats()
    assert stats["failures"]["http_error"] == stats["queries"] > 1
    assert stats["active_fraction"] == 0.0


class GatedVLM:
    """Blocks until the test releases it: proves observe() never waits for the VLM."""

    name = "gated"

    def __init__(self) -> None:
        self.started = threading.Event()
        self.release = threading.Event()
        self.finished = threading.Event()
        self.released_in_time = False

    def query(self, request: VLMRequest) -> VLMReply:
        self.started.set()
        self.released_in_time = self.release.wait(timeout=20.0)
        self.finished.set()
        return VLMReply(text="Move left with speed up", latency_s=1.0)


def test_thread_mode_never_blocks_and_advice_appears_only_after_the_answer():
    backend = GatedVLM()
    advisor = SocialAdvisor(backend, AdvisorConfig(query_timeout_s=100), mode="thread")
    for i in range(50):  # if observe() waited for the VLM, this loop would never end
        assert advisor.observe(obs_at(i * 0.1), [TALL_PERSON]) is None
    assert backend.started.wait(5.0)
    assert advisor.stats()["in_flight"] and advisor.stats()["queries"] == 1
    backend.release.set()
    assert backend.finished.wait(5.0) and backend.released_in_time
    advice = None
    for i in range(50, 100):
        advice = advisor.observe(obs_at(i * 0.1), [TALL_PERSON])
        if advice is not None:
            break
        time.sleep(0.01)
    assert advice is not None and advice.behavior == Behavior("left", "speed up")
    assert advice.issued_at >= 5.0  # issued at the tick that collected it
    advisor.close()


def test_thread_mode_with_a_3_s_vlm_on_a_real_clock():
    """FaultyVLM sleeps 3 s; the advice exists only once 3 s of clock have passed."""
    backend = FaultyVLM(ScriptedVLM(["Move right with constant"]), latency_s=3.0)
    advisor = SocialAdvisor(backend, AdvisorConfig(), mode="thread")
    t0 = time.monotonic()
    first = None
    while time.monotonic() - t0 < 6.0:
        t = time.monotonic() - t0
        advice = advisor.observe(obs_at(t), [TALL_PERSON])
        if advice is not None:
            first = (t, advice)
            break
        time.sleep(0.05)
    assert first is not None
    t, advice = first
    assert t >= 3.0 and advice.latency_s >= 3.0
    assert advice.behavior == Behavior("right", "constant")
    advisor.close()


class FirstCallStalls(GatedVLM):
    """The first query blocks until released; later ones answer at once."""

    def __init__(self) -> None:
        super().__init__()
        self.calls = 0

    def query(self, request: VLMRequest) -> VLMReply:
        self.calls += 1
        if self.calls == 1:
            return super().query(request)
        return VLMReply(text="Move straight with stop", latency_s=0.01)


def test_thread_mode_timeout_abandons_a_stalled_query():
    backend = FirstCallStalls()
    config = AdvisorConfig(query_timeout_s=1.0, failure_backoff_s=0.0, min_interval_s=0.0)
    advisor = SocialAdvisor(backend, config, mode="thread")
    assert advisor.observe(obs_at(0.0), [TALL_PERSON]) is None
    assert backend.started.wait(5.0)
    assert advisor.observe(obs_at(1.5), []) is None
    assert advisor.stats()["failures"]["timeout"] == 1
    assert not advisor.stats()["in_flight"]
    # The first query is still stuck; the next one runs on a fresh worker and is answered.
    advice = None
    for i in range(500):
        advice = advisor.observe(obs_at(1.6 + i * 0.01), [TALL_PERSON])
        if advice is not None:
            break
        time.sleep(0.01)
    assert not backend.finished.is_set()
    assert advice is not None and advice.behavior == Behavior("straight", "stop")
    backend.release.set()  # the late answer of the first query is ignored
    assert backend.finished.wait(5.0)
    time.sleep(0.05)
    later = advisor.observe(obs_at(advice.issued_at + 0.1), [TALL_PERSON])
    assert later is not None and later.behavior == Behavior("straight", "stop")
    assert advisor.stats()["answered"] == 1
    advisor.close()


def test_stats_and_reset():
    backend = ScriptedVLM(latency_s=0.5)
    advisor = SocialAdvisor(backend, mode="simulated")
    run(advisor, ticks(0, 1.9), [TALL_PERSON])
    stats = advisor.stats()
    assert stats["queries"] == 1 and stats["answered"] == 1
    assert stats["latency_p50_s"] == stats["latency_p95_s"] == 0.5
    assert stats["ticks"] == 20
    assert stats["active_fraction"] == pytest.approx(15 / 20)
    json.dumps(stats)
    advisor.reset()
    assert advisor.stats()["queries"] == 0 and advisor.drain_events() == []


def test_query_log_records_everything_but_secrets(tmp_path, monkeypatch):
    monkeypatch.setenv("OPENAI_API_KEY", "sk-test-secret-123")
    log = tmp_path / "q.jsonl"
    config = AdvisorConfig(log_path=str(log), log_images=True, failure_backoff_s=0.0)
    backend = ScriptedVLM(["Move right with slow down", "no idea"], latency_s=0.3)
    advisor = SocialAdvisor(backend, config, mode="simulated")
    run(advisor, ticks(0, 4), [TALL_PERSON])
    advisor.close()
    text = log.read_text()
    assert "sk-test-secret" not in text
    records = [json.loads(line) for line in text.splitlines()]
    assert len(records) >= 2
    first, second = records[0], records[1]
    assert first["prompt"] == backend.requests[0].prompt
    assert first["answer"] == "Move right with slow down" and first["error"] is None
    assert first["behavior"] == {"direction": "right", "speed": "slow down"}
    assert first["latency_s"] == 0.3 and first["t"] == 0.0 and math.isclose(first["t_done"], 0.3)
    assert second["error"] == "unparseable" and second["behavior"] is None
    image_file = tmp_path / first["image_file"]
    assert image_file.is_file() and first["image_sha256"] in image_file.name
    import imageio.v3 as iio

    assert np.array_equal(iio.imread(image_file), frame(0.0))


def test_bad_mode_is_a_clear_error():
    with pytest.raises(ValueError, match="'thread', 'simulated'"):
        SocialAdvisor(ScriptedVLM(), mode="async")


def test_a_tracked_person_near_the_robot_keeps_the_advice_beyond_the_camera_view():
    # the camera sees the person until t = 1.0; the lidar track stays within 3 m until t = 2.0
    near = [TrackedPerson(1, 1.5, 0.5, -1.0, 0.0)]
    far = [TrackedPerson(1, 3.5, 0.0, -1.0, 0.0)]  # 3.5 m > track_cue_range 3 m

    def advise(config, people_at):
        advisor = SocialAdvisor(ScriptedVLM(), config, mode="simulated")
        out = {}
        for t in ticks(0.0, 3.0):
            obs = obs_at(t)
            seen = [TALL_PERSON] if t <= 1.0 else []
            out[t] = advisor.observe(obs, seen, obs.state, people_at(t))
        return out

    people_at = lambda t: near if t <= 2.0 else far  # noqa: E731
    # reflexes off: the person walking at the robot would start the approach reflex
    tracked = advise(AdvisorConfig(reflexes=False), people_at)
    assert tracked[1.5] is not None and tracked[2.0] is not None
    # the last cue is the track at t = 2.0; the advice ends cue_lost_s = 0.5 s later
    assert tracked[2.5] is not None
    assert tracked[2.6] is None
    camera_only = advise(AdvisorConfig(track_cue_range=None, reflexes=False), people_at)
    assert camera_only[1.5] is not None  # last camera cue at t = 1.0, + cue_lost_s 0.5 s
    assert camera_only[1.6] is None


def test_the_prompt_lists_tracked_people_only_when_a_tracker_gives_them():
    vlm = ScriptedVLM()
    advisor = SocialAdvisor(vlm, AdvisorConfig(), mode="simulated")
    obs = obs_at(0.0)
    advisor.observe(obs, [TALL_PERSON], obs.state)  # no tracker: the paper's prompt
    assert "People around you" not in vlm.requests[-1].prompt
    assert vlm.requests[-1].people is None and vlm.requests[-1].state == obs.state
    advisor.reset()
    person = TrackedPerson(4, 2.0, 0.0, -1.0, 0.0)
    advisor.observe(obs, [TALL_PERSON], obs.state, [person])
    prompt = vlm.requests[-1].prompt
    assert "People around you:\n- 1 person\n- 2.0 m ahead, walking toward you\n" in prompt
    assert advisor.last_prompt == prompt
    # the same people in numbers, with the state the prompt was made at (the student's)
    assert vlm.requests[-1].people == (person,) and vlm.requests[-1].state == obs.state
