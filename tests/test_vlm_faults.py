"""FaultyVLM: seeded latency, stalls, errors, nonsense; reported on simulated time, else slept."""

from __future__ import annotations

import time

import pytest

from vlm_social_nav.social.answer import parse_answer
from vlm_social_nav.vlm.base import VLMHTTPError, VLMReply, VLMRequest, VLMTimeout, make_backend
from vlm_social_nav.vlm.faults import FaultyVLM

SIM = VLMRequest(prompt="p", simulated=True)
REAL = VLMRequest(prompt="p", simulated=False)


class Fixed:
    name = "fixed"

    def __init__(self) -> None:
        self.calls = 0

    def query(self, request: VLMRequest) -> VLMReply:
        self.calls += 1
        return VLMReply(text="Move right with slow down", latency_s=0.25)


def outcomes(vlm: FaultyVLM, n: int) -> list[tuple[str, float]]:
    out = []
    for _ in range(n):
        try:
            reply = vlm.query(SIM)
            out.append((reply.text, reply.latency_s))
        except VLMHTTPError as exc:
            out.append(("<500>", exc.latency_s))
    return out


def test_simulated_latency_is_reported_not_slept():
    vlm = FaultyVLM(Fixed(), latency_s=3.0, latency_jitter_s=1.0, seed=4)
    start = time.monotonic()
    latencies = [vlm.query(SIM).latency_s for _ in range(50)]
    assert time.monotonic() - start < 3.0  # 50 queries of >= 3.25 s each were not slept
    assert all(3.25 <= x < 4.25 for x in latencies)
    assert len(set(latencies)) == 50  # drawn, not fixed


def test_real_clock_sleeps_the_latency():
    vlm = FaultyVLM(Fixed(), latency_s=0.2)
    start = time.monotonic()
    reply = vlm.query(REAL)
    assert time.monotonic() - start >= 0.2
    assert reply.latency_s == pytest.approx(0.45)


def test_same_seed_same_faults_other_seed_other_faults():
    options = {"latency_jitter_s": 1.0, "error_rate": 0.3, "nonsense_rate": 0.3}
    a = outcomes(FaultyVLM(Fixed(), seed=7, **options), 40)
    b = outcomes(FaultyVLM(Fixed(), seed=7, **options), 40)
    c = outcomes(FaultyVLM(Fixed(), seed=8, **options), 40)
    assert a == b and a != c


def test_rates_are_respected_and_nonsense_does_not_parse():
    inner = Fixed()
    vlm = FaultyVLM(inner, error_rate=0.2, nonsense_rate=0.5, seed=1)
    results = outcomes(vlm, 2000)
    errors = sum(text == "<500>" for text, _ in results)
    answers = [text for text, _ in results if text != "<500>"]
    nonsense = sum(parse_answer(text) is None for text in answers)
    assert 0.17 < errors / 2000 < 0.23
    assert 0.45 < nonsense / len(answers) < 0.55
    assert inner.calls == len(answers)  # a failed query never reaches the inner backend


def test_stall_reported_on_simulated_time_and_raised_on_a_real_clock():
    vlm = FaultyVLM(Fixed(), timeout_rate=1.0, stall_s=45.0)
    reply = vlm.query(SIM)
    assert reply.latency_s == 45.0 and parse_answer(reply.text) is None
    vlm = FaultyVLM(Fixed(), timeout_rate=1.0, stall_s=0.1)
    with pytest.raises(VLMTimeout, match="stall"):
        vlm.query(REAL)


def test_spec_string_and_its_errors():
    vlm = make_backend("faulty:oracle?latency_s=3&error_rate=0.5&seed=2")
    assert isinstance(vlm, FaultyVLM) and vlm.inner.name == "oracle"
    assert (vlm.config.latency_s, vlm.config.error_rate, vlm.config.seed) == (3.0, 0.5, 2)
    assert make_backend("faulty:oracle", nonsense_rate=1.0).config.nonsense_rate == 1.0
    with pytest.raises(ValueError, match="key=value"):
        make_backend("faulty:oracle?speed=3")
    with pytest.raises(ValueError, match="error_rate"):
        FaultyVLM(Fixed(), error_rate=1.5)


def test_wrong_answers_parse_to_a_different_behavior_at_the_rate():
    vlm = FaultyVLM(Fixed(), wrong_rate=0.3, seed=2)
    right = parse_answer("Move right with slow down")
    behaviors = [parse_answer(text) for text, _ in outcomes(vlm, 2000)]
    assert all(b is not None for b in behaviors)  # wrong, but always well formed
    wrong = [b for b in behaviors if b != right]
    assert 0.26 < len(wrong) / 2000 < 0.34
    assert len(set(wrong)) == 11  # every other answer occurs
