"""Pre-emption (beyond the paper): a more urgent cue asks at once beside the query in flight,
the older query's answer is dropped as superseded, at most `max_in_flight` queries; in
simulated and in thread mode (a fake slow backend, bounded waits)."""

from __future__ import annotations

import json
import threading
import time

from vlm_social_nav.social.advisor import AdvisorConfig, SocialAdvisor
from vlm_social_nav.types import Behavior, Detection, Observation, RobotState, TrackedPerson
from vlm_social_nav.vlm.base import VLMReply, VLMRequest

PERSON = Detection("person", (100, 20, 160, 200), score=0.9)
GESTURE = Detection("gesture", (130, 30, 150, 60), score=0.8)
ROBOT = RobotState(0.0, 0.0, 0.0, 0.5, 0.0)
APPROACHING = TrackedPerson(1, 4.0, 0.3, -1.0, 0.0)  # closest approach 0.3 m in 2.67 s


class SlowVLM:
    name = "slow"

    def __init__(self, answers, latency_s=3.0):
        self.answers = list(answers)
        self.latency_s = latency_s
        self.requests: list[VLMRequest] = []

    def query(self, request: VLMRequest) -> VLMReply:
        self.requests.append(request)
        text = self.answers[min(len(self.requests) - 1, len(self.answers) - 1)]
        return VLMReply(text=text, latency_s=self.latency_s)


def ticks(t0, t1, dt=0.1):
    return [round(t0 + i * dt, 6) for i in range(round((t1 - t0) / dt) + 1)]


def run(advisor, t_end, seen_at, people_at=lambda t: ()):
    """Per tick: (t, advice, events of that tick)."""
    out = []
    for t in ticks(0.0, t_end):
        obs = Observation(t=t, state=ROBOT, goal=(10.0, 0.0))
        advice = advisor.observe(obs, seen_at(t), ROBOT, list(people_at(t)))
        out.append((t, advice, advisor.drain_events()))
    return out


def gesture_from(t0):
    return lambda t: [PERSON, GESTURE] if t >= t0 else [PERSON]


def test_a_gesture_starts_its_own_query_in_the_same_tick_and_the_stale_answer_is_dropped():
    backend = SlowVLM(["Move right with slow down", "Move straight with stop"])
    advisor = SocialAdvisor(backend, AdvisorConfig(reflexes=True), mode="simulated")
    out = run(advisor, 4.0, gesture_from(0.7))
    started = [(t, e) for t, _, events in out for e in events if e.event == "query_started"]
    assert [t for t, _ in started] == [0.0, 0.7]  # 0.7: the gesture's tick, no 1 s wait
    assert "gesture" in started[1][1].cues
    superseded = [(t, e) for t, _, events in out for e in events if e.event == "query_superseded"]
    assert [(t, e.t_start) for t, e in superseded] == [(3.0, 0.0)]
    by_t = {t: a for t, a, _ in out}
    assert by_t[3.0].source == "reflex:gesture"  # not the dropped "right with slow down"
    assert by_t[3.7].source == "vlm" and by_t[3.7].behavior == Behavior("straight", "stop")
    assert advisor.stats()["superseded"] == 1


def test_no_preemption_by_a_cue_no_more_urgent():
    backend = SlowVLM(["Move right with slow down"])
    advisor = SocialAdvisor(backend, AdvisorConfig(reflexes=True), mode="simulated")
    out = run(advisor, 2.9, lambda t: [PERSON])
    started = [t for t, _, events in out for e in events if e.event == "query_started"]
    assert started == [0.0]


def test_at_most_max_in_flight_queries():
    # person (urgency 0) at 0.0, an approaching track (2) from 0.3, a gesture (3) from 0.6
    people = lambda t: [APPROACHING] if t >= 0.3 else []  # noqa: E731
    for limit, expected in ((2, [0.0, 0.3]), (3, [0.0, 0.3, 0.6]), (1, [0.0])):
        backend = SlowVLM(["Move right with slow down"])
        advisor = SocialAdvisor(
            backend, AdvisorConfig(reflexes=True, max_in_flight=limit), mode="simulated"
        )
        out = run(advisor, 2.9, gesture_from(0.6), people)
        started = [t for t, _, events in out for e in events if e.event == "query_started"]
        assert started == expected, limit


def test_the_query_log_names_the_superseded_query(tmp_path):
    log = tmp_path / "queries.jsonl"
    backend = SlowVLM(["Move right with slow down", "Move straight with stop"])
    advisor = SocialAdvisor(
        backend, AdvisorConfig(reflexes=True, log_path=str(log)), mode="simulated"
    )
    run(advisor, 4.0, gesture_from(0.7))
    advisor.close()
    records = [json.loads(line) for line in log.read_text().splitlines()]
    assert [(r["t"], r["error"]) for r in records[:2]] == [(0.0, "superseded"), (0.7, None)]
    assert records[1]["behavior"] == {"direction": "straight", "speed": "stop"}


class GatedVLM:
    """The first question waits for `release` (`entered` is set once it is in the backend);
    later ones answer at once."""

    name = "gated"

    def __init__(self):
        self.release = threading.Event()
        self.entered = threading.Event()
        self.calls = 0

    def query(self, request: VLMRequest) -> VLMReply:
        self.calls += 1
        if self.calls == 1:
            self.entered.set()
            assert self.release.wait(10.0), "never released"
            return VLMReply(text="Move right with speed up", latency_s=0.0)
        return VLMReply(text="Move straight with stop", latency_s=0.0)


def test_thread_mode_preempts_and_drops_the_late_stale_answer():
    backend = GatedVLM()
    config = AdvisorConfig(reflexes=True, query_timeout_s=100.0)
    advisor = SocialAdvisor(backend, config, mode="thread")
    events = []
    t = 0.0

    def tick(seen):
        nonlocal t
        obs = Observation(t=round(t, 6), state=ROBOT, goal=(10.0, 0.0))
        advice = advisor.observe(obs, seen, ROBOT)
        events.extend(advisor.drain_events())
        t += 0.1
        return advice

    try:
        tick([PERSON])  # the first query: stuck in the backend
        # its worker must be in the backend before the second query is handed over, or
        # (on a loaded machine) the second one's worker may call first and be the gated one
        assert backend.entered.wait(5.0)
        advice = tick([PERSON, GESTURE])
        assert [e.event for e in events] == ["query_started", "query_started"]
        assert advice.source == "reflex:gesture"
        deadline = time.monotonic() + 5.0
        while advice.source != "vlm" and time.monotonic() < deadline:
            time.sleep(0.01)
            advice = tick([PERSON, GESTURE])
        assert advice.source == "vlm" and advice.behavior == Behavior("straight", "stop")
        backend.release.set()  # the stale answer arrives now
        deadline = time.monotonic() + 5.0
        while not any(e.event == "query_superseded" for e in events):
            assert time.monotonic() < deadline, "the stale query never finished"
            time.sleep(0.01)
            advice = tick([PERSON, GESTURE])
        assert advice.behavior == Behavior("straight", "stop")  # "speed up" was dropped
        assert advisor.stats()["superseded"] == 1
    finally:
        backend.release.set()
        advisor.close()
