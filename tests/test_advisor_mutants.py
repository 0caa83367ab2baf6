"""SocialAdvisor: its events, log lines, boundaries and plumbing, exactly: the cases that tell
its mutants apart (make mutants MODULE=social/advisor.py).

Simulated mode with ticks of 0.25 s and latencies that are multiples of it, so every time is
exact in binary and each expected event is written out by hand.
"""

from __future__ import annotations

import json
import threading
import time

import numpy as np
import pytest

from vlm_social_nav.social.advisor import (
    AdvisorConfig,
    SocialAdvisor,
    advice_weight,
    cue_kinds,
    track_cues,
)
from vlm_social_nav.social.prompt import PromptConfig
from vlm_social_nav.social.scoring import ScoringConfig
from vlm_social_nav.types import (
    Behavior,
    Detection,
    Observation,
    QueryEvent,
    RobotLimits,
    RobotState,
    TrackedPerson,
)
from vlm_social_nav.vlm.base import VLMError, VLMHTTPError, VLMReply, VLMRequest

PERSON = Detection("person", (100, 20, 160, 200), score=0.9)  # 180 px tall
SCENE = object()  # stands for the simulator's SceneDescription: passed through untouched


class Scripted:
    """Answers from a list (the last repeats) with a fixed latency, or raises `error`."""

    name = "scripted"

    def __init__(self, answers=("Move right with slow down",), latency_s=0.5, error=None):
        self.answers, self.latency_s, self.error = list(answers), latency_s, error
        self.requests: list[VLMRequest] = []

    def query(self, request: VLMRequest) -> VLMReply:
        self.requests.append(request)
        if self.error is not None:
            raise self.error
        text = self.answers[min(len(self.requests), len(self.answers)) - 1]
        return VLMReply(text=text, latency_s=self.latency_s)


class Nameless:
    """A backend with no `name` attribute."""

    def query(self, request: VLMRequest) -> VLMReply:
        return VLMReply(text="Move left with stop", latency_s=0.25)


def obs(t: float, v: float = 0.4, w: float = 0.0, x: float = 0.0) -> Observation:
    state = RobotState(x, 0.0, 0.0, v, w)
    image = np.zeros((8, 8, 3), dtype=np.uint8)
    return Observation(t=t, state=state, goal=(9.0, 0.0), render=lambda: image, scene=SCENE)


def tick(advisor: SocialAdvisor, t: float, cues=(PERSON,), **kwargs):
    o = obs(t, **kwargs)
    return advisor.observe(o, list(cues), o.state)


def quarter_ticks(t0: float, t1: float) -> list[float]:
    return [t0 + 0.25 * i for i in range(round((t1 - t0) / 0.25) + 1)]


# -- pure helpers -----------------------------------------------------------------------------


def test_advice_weight_by_hand() -> None:
    assert advice_weight(2.0, 4.0) == pytest.approx(2**-0.5)  # half a half-life
    assert advice_weight(8.0, 4.0) == 0.25
    assert advice_weight(-1.0, 4.0) == 1.0  # a negative age counts as fresh


def test_cue_thresholds_are_inclusive_and_every_detection_is_read() -> None:
    config = AdvisorConfig()  # min_score 0.25, min_person_height_px 80
    exact = Detection("person", (0, 0, 10, 80), score=0.25)  # 80 px tall, score 0.25
    assert cue_kinds([exact], config) == {"person"}
    weak = Detection("person", (0, 0, 10, 200), score=0.125)
    door = Detection("door", (0, 0, 60, 200), score=0.5)
    assert cue_kinds([weak, door], config) == {"door"}  # the weak one does not end the loop


def test_track_cue_range_is_inclusive_around_the_robots_position() -> None:
    config = AdvisorConfig(track_cue_range=3.0)
    state = RobotState(2.0, 3.0, 0.0, 0.0, 0.0)
    at_range = TrackedPerson(1, 2.0 + 1.8, 3.0 + 2.4, 0.0, 0.0)  # hypot(1.8, 2.4) = 3.0
    assert track_cues([at_range], state, config) == {"person"}
    beyond = TrackedPerson(2, 2.0 + 1.0, 3.0 + 3.0, 0.0, 0.0)  # hypot(1, 3) = 3.16
    assert track_cues([beyond], state, config) == frozenset()
    # (4.5, 3.0): 2.5 m from the robot at (2, 3), 4.5 m from the origin
    assert track_cues([TrackedPerson(3, 4.5, 3.0, 0.0, 0.0)], state, config) == {"person"}
    assert track_cues([TrackedPerson(4, 2.0, 5.5, 0.0, 0.0)], state, config) == {"person"}


# -- construction -----------------------------------------------------------------------------


def test_defaults_of_a_new_advisor() -> None:
    backend = Scripted()
    advisor = SocialAdvisor(backend)
    try:
        assert advisor.mode == "thread" and advisor.backend is backend
        assert advisor.limits == RobotLimits()
        assert advisor.last_prompt is None
        stats = advisor.stats()
        assert stats["ticks"] == 0 and stats["active_fraction"] == 0.0
    finally:
        advisor.close()


# -- the events of one advice, exactly --------------------------------------------------------


def test_the_events_of_an_answer_its_expiry_and_the_advice() -> None:
    # asked at t = 0 (v = 0.4, w = 0.125), answered 0.5 s later; ttl 1.0 s from the answer
    config = AdvisorConfig(ttl_s=1.0, refresh_after_s=None, min_interval_s=10.0)
    advisor = SocialAdvisor(Scripted(latency_s=0.5), config, mode="simulated")
    advices = {t: tick(advisor, t, w=0.125) for t in quarter_ticks(0.0, 1.75)}
    assert [t for t, a in advices.items() if a is not None] == [0.5, 0.75, 1.0, 1.25]
    advice = advices[1.0]
    # "right with slow down" from v_t = 0.4: v_h = 0.4 - 0.15 = 0.25, w_h = -0.3
    assert advice.behavior == Behavior("right", "slow down")
    assert advice.v_h == pytest.approx(0.25) and advice.w_h == pytest.approx(-0.3)
    assert advice.issued_at == 0.5 and advice.age == 0.5 and advice.latency_s == 0.5
    assert advice.weight == pytest.approx(0.5 ** (0.5 / 2.5))
    assert advisor.drain_events() == [
        QueryEvent(t=0.0, event="query_started", cues=("person",), v=0.4, w=0.125),
        QueryEvent(
            t=0.5,
            event="query_answered",
            t_start=0.0,
            answer="Move right with slow down",
            behavior=Behavior("right", "slow down"),
            v_h=advices[0.5].v_h,
            w_h=advices[0.5].w_h,
            latency_s=0.5,
        ),
        QueryEvent(t=1.5, event="advice_expired"),
    ]
    stats = advisor.stats()
    assert stats["answered"] == 1 and stats["queries"] == 1 and stats["ticks"] == 8
    assert stats["active_fraction"] == 4 / 8


def test_the_advice_dropped_event_when_the_cues_go() -> None:
    # answered at 0.25; cues until 0.5; cue_lost_s 0.5: dropped at 1.25 (0.75 > 0.5)
    config = AdvisorConfig(cue_lost_s=0.5, refresh_after_s=None)
    advisor = SocialAdvisor(Scripted(latency_s=0.25), config, mode="simulated")
    for t in quarter_ticks(0.0, 1.5):
        tick(advisor, t, cues=(PERSON,) if t <= 0.5 else ())
    assert advisor.drain_events()[-1] == QueryEvent(
        t=1.25, event="advice_dropped", reason="cues_gone"
    )


def test_the_events_of_failures_by_kind() -> None:
    # unparseable after 0.5 s (answer and latency kept), then the backoff of 1.0 s from t = 0.5
    config = AdvisorConfig(failure_backoff_s=1.0, min_interval_s=0.0)
    advisor = SocialAdvisor(Scripted(["no idea"], latency_s=0.5), config, mode="simulated")
    for t in quarter_ticks(0.0, 1.5):
        tick(advisor, t)
    drained = advisor.drain_events()
    events = [e for e in drained if e.event != "query_started"]
    assert events[0] == QueryEvent(
        t=0.5,
        event="query_failed",
        t_start=0.0,
        kind="unparseable",
        message="no single 'Move X with Y' answer",
        answer="no idea",
        latency_s=0.5,
    )
    # the next query starts exactly 1.0 s after the failure (0.5 + 1.0 = 1.5)
    assert [e.t for e in drained if e.event == "query_started"] == [0.0, 1.5]
    assert advisor.stats()["queries"] == 2 and advisor.stats()["failures"]["unparseable"] == 1


@pytest.mark.parametrize(
    ("error", "kind", "message"),
    [
        (VLMHTTPError("HTTP 500\nbody"), "http_error", "HTTP 500"),  # first line only
        (RuntimeError("boom"), "error", "boom"),  # not a VLMError: kind "error"
        (RuntimeError(""), "error", "RuntimeError"),  # no text: the exception's type
    ],
)
def test_an_error_is_one_failure_of_its_kind_with_a_one_line_message(error, kind, message) -> None:
    advisor = SocialAdvisor(Scripted(error=error), mode="simulated")
    tick(advisor, 0.0)
    failed = [e for e in advisor.drain_events() if e.event == "query_failed"]
    assert failed == [
        QueryEvent(t=0.0, event="query_failed", t_start=0.0, kind=kind, message=message)
    ]
    assert advisor.stats()["failures"][kind] == 1


def test_a_vlm_error_of_an_unknown_kind_counts_as_error() -> None:
    class Odd(VLMError):
        kind = "odd"

    advisor = SocialAdvisor(Scripted(error=Odd("strange")), mode="simulated")
    tick(advisor, 0.0)
    assert advisor.stats()["failures"]["error"] == 1
    assert [e.kind for e in advisor.drain_events() if e.event == "query_failed"] == ["error"]


def test_a_timeout_event_carries_the_executions_message() -> None:
    # latency 2.0 s against a 1.0 s timeout: a timeout at t_start + 1.0
    config = AdvisorConfig(query_timeout_s=1.0)
    advisor = SocialAdvisor(Scripted(latency_s=2.0), config, mode="simulated")
    for t in quarter_ticks(0.0, 1.0):
        tick(advisor, t)
    failed = [e for e in advisor.drain_events() if e.event == "query_failed"]
    assert failed == [
        QueryEvent(
            t=1.0,
            event="query_failed",
            t_start=0.0,
            kind="timeout",
            message="no answer within 1 s (latency 2 s)",
            answer="Move right with slow down",
            latency_s=2.0,
        )
    ]


# -- timing boundaries ------------------------------------------------------------------------


def started(advisor: SocialAdvisor) -> list[float]:
    return [e.t for e in advisor.drain_events() if e.event == "query_started"]


def test_the_min_interval_is_inclusive() -> None:
    # instant answers refreshed after 0.25 s: a query every min_interval_s = 1.0 s exactly
    config = AdvisorConfig(min_interval_s=1.0, refresh_after_s=0.25)
    advisor = SocialAdvisor(Scripted(latency_s=0.0), config, mode="simulated")
    for t in quarter_ticks(0.0, 2.0):
        tick(advisor, t)
    assert started(advisor) == [0.0, 1.0, 2.0]


def test_the_failure_backoff_is_inclusive() -> None:
    config = AdvisorConfig(min_interval_s=0.0, failure_backoff_s=1.0)
    advisor = SocialAdvisor(Scripted(["?"], latency_s=0.0), config, mode="simulated")
    for t in quarter_ticks(0.0, 2.0):
        tick(advisor, t)
    assert started(advisor) == [0.0, 1.0, 2.0]


# -- the configuration reaches each part ------------------------------------------------------


def test_limits_scoring_prompt_and_answer_cap_are_the_configs() -> None:
    # v_t = 0.4, "speed up" with delta 0.25: 0.65, clamped to max_speed 0.5
    limits = RobotLimits(max_speed=0.5)
    scoring = ScoringConfig(speed_delta={"slow down": -0.1, "speed up": 0.25, "constant": 0.0})
    prompt = PromptConfig(task="Drive with care.", people_range=1.0)
    answer = "Move left with speed up. " + "x" * 100
    config = AdvisorConfig(scoring=scoring, prompt=prompt, max_answer_chars=64)
    backend = Scripted([answer], latency_s=0.0)
    advisor = SocialAdvisor(backend, config, limits=limits, mode="simulated")
    o = obs(0.0)
    far = TrackedPerson(1, 2.0, 0.0, 0.0, 0.0)  # 2 m away: beyond the prompt's 1 m range
    advice = advisor.observe(o, [PERSON], o.state, people=[far])
    assert advice.v_h == 0.5 and advice.w_h == pytest.approx(0.3)
    request = backend.requests[0]
    assert "Drive with care." in request.prompt and "- no people tracked" in request.prompt
    assert advisor.last_prompt == request.prompt
    assert request.scene is SCENE and request.timeout_s == config.query_timeout_s
    assert advice.answer == answer[:64]
    # an unclamped case of the same scoring: 0.1 + 0.25 = 0.35
    advisor = SocialAdvisor(
        Scripted([answer], latency_s=0.0), config, limits=limits, mode="simulated"
    )
    assert tick(advisor, 0.0, v=0.1).v_h == pytest.approx(0.35)


def test_answered_counts_every_answer_and_latency_percentiles() -> None:
    config = AdvisorConfig(min_interval_s=0.0, refresh_after_s=0.25)
    advisor = SocialAdvisor(Scripted(latency_s=0.0), config, mode="simulated")
    for t in quarter_ticks(0.0, 0.5):
        tick(advisor, t)
    assert advisor.stats()["answered"] == 3
    # two latencies 1.0 and 2.0: p50 = 1.5, p95 = 1.0 + 0.95 * 1.0 = 1.95 (linear)
    advisor = SocialAdvisor(
        Scripted(latency_s=1.0),
        AdvisorConfig(min_interval_s=0.0, refresh_after_s=0.25),
        mode="simulated",
    )
    tick(advisor, 0.0)
    tick(advisor, 1.0)
    advisor.backend.latency_s = 2.0
    for t in quarter_ticks(1.25, 3.25):
        tick(advisor, t)
    stats = advisor.stats()
    assert stats["answered"] == 2
    assert stats["latency_p50_s"] == pytest.approx(1.5)
    assert stats["latency_p95_s"] == pytest.approx(1.95)


# -- reset and close --------------------------------------------------------------------------


def test_reset_and_close_leave_nothing_in_flight(tmp_path) -> None:
    advisor = SocialAdvisor(Scripted(latency_s=1.0), mode="simulated")
    tick(advisor, 0.0)
    assert advisor.last_prompt is not None and advisor.stats()["in_flight"]
    advisor.reset()
    assert advisor.last_prompt is None and not advisor.stats()["in_flight"]
    tick(advisor, 0.0)
    advisor.close()
    assert not advisor.stats()["in_flight"]
    advisor = SocialAdvisor(
        Scripted(), AdvisorConfig(log_path=str(tmp_path / "q.jsonl")), mode="simulated"
    )
    advisor.close()
    advisor.close()  # a second close is harmless


def log_lines(path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_the_log_names_the_backend_and_each_failure(tmp_path) -> None:
    path = tmp_path / "q.jsonl"
    config = AdvisorConfig(log_path=str(path), failure_backoff_s=0.0, min_interval_s=0.0)
    advisor = SocialAdvisor(Scripted(["?"], latency_s=0.5), config, mode="simulated")
    for t in quarter_ticks(0.0, 0.5):
        tick(advisor, t)
    advisor.close()
    first = log_lines(path)[0]
    assert first["backend"] == "scripted" and first["t"] == 0.0 and first["t_done"] == 0.5
    assert first["error"] == "unparseable"
    assert first["message"] == "no single 'Move X with Y' answer"
    path = tmp_path / "nameless.jsonl"
    advisor = SocialAdvisor(Nameless(), AdvisorConfig(log_path=str(path)), mode="simulated")
    tick(advisor, 0.0)
    advisor.close()
    assert log_lines(path)[0]["backend"] == "Nameless"


def test_a_query_cut_off_by_reset_or_close_is_logged_in_flight(tmp_path) -> None:
    path = tmp_path / "q.jsonl"
    # simulated: the answer (latency 1.0) is known, its release time 1.0 is the end logged
    advisor = SocialAdvisor(
        Scripted(latency_s=1.0), AdvisorConfig(log_path=str(path)), mode="simulated"
    )
    tick(advisor, 0.0)
    advisor.reset()
    tick(advisor, 0.25)
    advisor.close()
    lines = log_lines(path)
    assert [(r["t"], r["t_done"], r["error"], r["message"]) for r in lines] == [
        (0.0, 1.0, "in_flight", "cut off by reset() or close()"),
        (0.25, 1.25, "in_flight", "cut off by reset() or close()"),
    ]


def test_thread_mode_a_stuck_query_is_logged_at_its_start_and_reset_abandons_it(tmp_path) -> None:
    release, entered = threading.Event(), threading.Event()

    class Stuck:
        name = "stuck"

        def __init__(self) -> None:
            self.calls = 0

        def query(self, request: VLMRequest) -> VLMReply:
            self.calls += 1
            if self.calls == 1:
                entered.set()
                release.wait(30.0)  # the first query hangs until the test ends
            return VLMReply(text="Move left with stop", latency_s=0.0)

    path = tmp_path / "q.jsonl"
    config = AdvisorConfig(log_path=str(path), query_timeout_s=30.0)
    advisor = SocialAdvisor(Stuck(), config, mode="thread")
    try:
        tick(advisor, 0.0)
        assert entered.wait(5.0)  # the worker is in the first query
        advisor.reset()  # abandons the stuck query: a fresh worker answers the next one
        tick(advisor, 0.0)
        deadline = time.monotonic() + 5.0
        advice = None
        while advice is None and time.monotonic() < deadline:
            time.sleep(0.01)
            advice = tick(advisor, 0.25)
        assert advice is not None and advice.behavior == Behavior("left", "stop")
    finally:
        release.set()
        advisor.close()
    first = log_lines(path)[0]  # no release time in thread mode: the start is its end
    assert (first["t"], first["t_done"], first["error"]) == (0.0, 0.0, "in_flight")


# -- the fast layer (reflexes, pre-emption): events, counts and eq. 3 of a reflex -------------

GESTURE = Detection("gesture", (130, 30, 150, 60), score=0.8)
DOOR = Detection("door", (0, 0, 60, 200), score=0.7)
# 4 m ahead, 0.3 m left, walking at the robot (0.4 m/s) at 1 m/s: relative -1.4 m/s, closest
# approach 0.3 m (<= clearance 1) in 4 / 1.4 = 2.86 s (<= ttca 4): the approach rule fires;
# 4.01 m away, beyond track_cue_range 3: no track cue
APPROACHING = TrackedPerson(1, 4.0, 0.3, -1.0, 0.0)


def fast_tick(advisor: SocialAdvisor, t: float, cues=(PERSON,), people=(), **kwargs):
    o = obs(t, **kwargs)
    return advisor.observe(o, list(cues), o.state, list(people))


def test_superseded_answers_are_events_counts_and_log_lines_exactly(tmp_path) -> None:
    """Person at 0 (urgency 0), the approaching track from 0.25 (2), a gesture from 0.5 (3):
    three queries in flight (max_in_flight 3), each older one superseded. All answer 3 s
    after their start: 3.0 and 3.25 are dropped, each an event with its own answer and
    latency, counted (2) and logged with its finish time; 3.5 is the advice."""
    path = tmp_path / "q.jsonl"
    answers = ["Move right with slow down", "Move left with slow down", "Move straight with stop"]
    config = AdvisorConfig(max_in_flight=3, log_path=str(path))
    advisor = SocialAdvisor(Scripted(answers, latency_s=3.0), config, mode="simulated")
    advice = None
    for t in quarter_ticks(0.0, 3.5):
        cues = (PERSON, GESTURE) if t >= 0.5 else (PERSON,)
        advice = fast_tick(advisor, t, cues, [APPROACHING] if t >= 0.25 else [])
    events = advisor.drain_events()
    assert [e.t for e in events if e.event == "query_started"] == [0.0, 0.25, 0.5]
    reason = "a newer, more urgent query was asked"
    assert [e for e in events if e.event == "query_superseded"] == [
        QueryEvent(3.0, "query_superseded", t_start=0.0, answer=answers[0], latency_s=3.0,
                   reason=reason),
        QueryEvent(3.25, "query_superseded", t_start=0.25, answer=answers[1], latency_s=3.0,
                   reason=reason),
    ]  # fmt: skip
    assert advice.source == "vlm" and advice.answer == answers[2]
    assert advisor.stats()["superseded"] == 2
    advisor.close()
    lines = log_lines(path)
    assert [(r["t"], r["t_done"], r["error"], r["message"]) for r in lines[:2]] == [
        (0.0, 3.0, "superseded", "a newer query was asked"),
        (0.25, 3.25, "superseded", "a newer query was asked"),
    ]


def test_a_door_is_more_urgent_than_a_person() -> None:
    """A door box (urgency 1) seen while the person's query (0) is in flight asks at once,
    though nobody comes through it (no reflex fires: the urgency is the cue kind's)."""
    advisor = SocialAdvisor(Scripted(latency_s=3.0), AdvisorConfig(), mode="simulated")
    fast_tick(advisor, 0.0)
    fast_tick(advisor, 0.25, (PERSON, DOOR))
    assert started(advisor) == [0.0, 0.25]


def test_of_two_stopping_reflexes_the_more_urgent_acts() -> None:
    """A gesture and a door in use at once: both reflexes ask "straight with stop" (v_h 0);
    the tie goes to the more urgent, the gesture (3 > 1). The person 5.5 m ahead walks at the
    robot at 1 m/s: closing 1 + 0.4 m/s, met in 3.9 s <= the door's horizon 4 s."""
    config = AdvisorConfig(reflex_rules={"door": {}, "gesture": {}})
    advisor = SocialAdvisor(Scripted(latency_s=3.0), config, mode="simulated")
    coming = TrackedPerson(1, 5.5, 0.0, -1.0, 0.0)
    advice = fast_tick(advisor, 0.0, (PERSON, GESTURE, DOOR), [coming])
    assert advice.source == "reflex:gesture" and advice.v_h == 0.0


def test_a_gesture_seen_again_after_its_hold_is_a_new_reflex_and_the_counts() -> None:
    """The gesture is seen at 0.25 and 0.5, held (hold_s 1.0) until 1.5, and seen again from
    1.75 (1.25 s after it was last seen: the old reflex is over), a new onset. The VLM
    answers after 9 s: every advice here is a reflex. Of the 10 ticks (0 to 2.25) the first
    has no advice (the person's query in flight), the 9 others are reflex ticks."""
    config = AdvisorConfig(reflex_rules={"gesture": {}})
    advisor = SocialAdvisor(Scripted(latency_s=9.0), config, mode="simulated")
    fresh = advisor.stats()
    assert fresh["superseded"] == 0 and fresh["reflex_fraction"] == 0.0  # no tick yet
    seen = {0.25, 0.5, 1.75, 2.0, 2.25}
    advices = {}
    for t in quarter_ticks(0.0, 2.25):
        advices[t] = fast_tick(advisor, t, (PERSON, GESTURE) if t in seen else (PERSON,))
    assert advices[0.0] is None
    held = advices[1.5]
    assert held.source == "reflex:gesture" and (held.issued_at, held.age) == (0.25, 1.25)
    again = advices[1.75]
    assert again.source == "reflex:gesture" and (again.issued_at, again.age) == (1.75, 0.0)
    later = advices[2.25]
    assert (later.issued_at, later.age) == (1.75, 0.5)
    stats = advisor.stats()
    assert stats["ticks"] == 10
    assert stats["reflex_fraction"] == pytest.approx(0.9)
    assert stats["active_fraction"] == pytest.approx(0.9)


def test_a_reflexs_eq3_uses_the_advisors_limits_and_scoring() -> None:
    """The approach reflex, "right with slow down" at v = 0.4, with slow down -0.1 and the
    yaw rate limited to 0.2 rad/s: v_h = 0.4 - 0.1 = 0.3, w_h = -0.3 clamped to -0.2."""
    scoring = ScoringConfig(speed_delta={"slow down": -0.1, "speed up": 0.15, "constant": 0.0})
    config = AdvisorConfig(reflex_rules={"approach": {}}, scoring=scoring)
    limits = RobotLimits(max_yaw_rate=0.2)
    advisor = SocialAdvisor(Scripted(latency_s=9.0), config, limits=limits, mode="simulated")
    advice = fast_tick(advisor, 0.0, (PERSON,), [APPROACHING])
    assert advice.source == "reflex:approach"
    assert (advice.v_h, advice.w_h) == pytest.approx((0.3, -0.2))


def test_an_answer_asked_later_in_the_same_clock_tick_is_newer() -> None:
    """Two observations at the same clock time t = 1 (min_interval_s 0): the first asks (a
    person) and is answered at once; the second sees a door too (the cues changed) and asks
    again. Its answer is the newer one although both queries started at t = 1."""
    answers = ["Move right with slow down", "Move straight with stop"]
    config = AdvisorConfig(min_interval_s=0.0, reflex_rules={})
    advisor = SocialAdvisor(Scripted(answers, latency_s=0.0), config, mode="simulated")
    assert fast_tick(advisor, 1.0).answer == answers[0]
    assert fast_tick(advisor, 1.0, (PERSON, DOOR)).answer == answers[1]


def test_the_thread_mode_starts_a_worker_per_query_in_flight() -> None:
    """With reflexes, max_in_flight workers (3) are started with the advisor; without, one."""
    for reflexes, expected in ((True, 3), (False, 1)):
        before = vlm_workers()
        config = AdvisorConfig(reflexes=reflexes, max_in_flight=3)
        advisor = SocialAdvisor(Scripted(), config, mode="thread")
        try:
            assert len(vlm_workers() - before) == expected, reflexes
        finally:
            advisor.close()


def vlm_workers() -> set[threading.Thread]:
    return {t for t in threading.enumerate() if t.name == "vsn-vlm-worker" and t.is_alive()}


def test_an_unvalidated_reflex_rule_is_named_by_the_advisor() -> None:
    """model_copy(update=...) (as the policy's shorthands do) skips validation: the advisor
    itself refuses an unknown rule, naming the field."""
    config = AdvisorConfig().model_copy(update={"reflex_rules": {"sneeze": {}}})
    with pytest.raises(ValueError, match=r"^AdvisorConfig\.reflex_rules has reflex 'sneeze'"):
        SocialAdvisor(Scripted(), config, mode="simulated")


def test_the_advisor_goes_on_after_close() -> None:
    """close() ends the query in flight; observing afterwards asks again (min_interval_s 1
    after the query at 0: at 1.0) and uses the answer (latency 0.25: at 1.25)."""
    advisor = SocialAdvisor(Scripted(latency_s=0.25), mode="simulated")
    tick(advisor, 0.0)
    advisor.close()
    assert tick(advisor, 0.5) is None and tick(advisor, 1.0) is None
    assert tick(advisor, 1.25).answer == "Move right with slow down"
    assert [e.t for e in advisor.drain_events() if e.event == "query_started"] == [0.0, 1.0]


def test_thread_mode_reset_replaces_the_worker_stuck_in_a_query() -> None:
    """Without reflexes one worker; it hangs in the first query. reset() retires it (it ends
    once its query returns) and starts a fresh one at once: two new workers alive."""
    release, entered = threading.Event(), threading.Event()

    class Stuck:
        name = "stuck"

        def query(self, request: VLMRequest) -> VLMReply:
            entered.set()
            release.wait(30.0)
            return VLMReply(text="Move left with stop", latency_s=0.0)

    before = vlm_workers()
    config = AdvisorConfig(reflexes=False, query_timeout_s=30.0)
    advisor = SocialAdvisor(Stuck(), config, mode="thread")
    try:
        tick(advisor, 0.0)
        assert entered.wait(5.0)
        advisor.reset()
        assert len(vlm_workers() - before) == 2  # the stuck one and its replacement
    finally:
        release.set()
        advisor.close()


def test_the_approach_reflex_acts_on_the_tracks_alone() -> None:
    """Nothing in the camera's view and the approaching person 4.01 m away (beyond
    track_cue_range 3): no cue, so no query; the approach rule fires from the track all the
    same, and its advice ("right with slow down" at 0.4: v_h 0.25) is returned."""
    advisor = SocialAdvisor(Scripted(latency_s=3.0), AdvisorConfig(), mode="simulated")
    advice = fast_tick(advisor, 0.0, (), [APPROACHING])
    assert advice is not None and advice.source == "reflex:approach"
    assert advice.v_h == pytest.approx(0.25)
    assert started(advisor) == []
