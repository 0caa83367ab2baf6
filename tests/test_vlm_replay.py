"""The query log replayed: a run re-runs exactly, failures included, by key or in order."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vlm_social_nav.social.advisor import AdvisorConfig, SocialAdvisor
from vlm_social_nav.types import Detection, Observation, RobotState
from vlm_social_nav.vlm.base import VLMHTTPError, VLMReply, VLMRequest, make_backend
from vlm_social_nav.vlm.faults import FaultyVLM
from vlm_social_nav.vlm.replay import ReplayMissError, image_sha256, query_key, read_log

PERSON = Detection("person", (100, 20, 160, 200))
GESTURE = Detection("gesture", (130, 30, 150, 60))


class Varied:
    """A different answer per call, so a replay that mixed them up would show."""

    name = "varied"
    ANSWERS = (
        "Move right with slow down",
        "Move left with constant",
        "Move straight with stop",
        "Move right with speed up",
    )

    def __init__(self) -> None:
        self.calls = 0

    def query(self, request: VLMRequest) -> VLMReply:
        self.calls += 1
        return VLMReply(text=self.ANSWERS[(self.calls - 1) % 4], latency_s=0.1 * self.calls)


def episode(backend, log_path=None, seconds=30.0):
    config = AdvisorConfig(
        log_path=log_path,
        query_timeout_s=5.0,
        min_interval_s=0.5,
        refresh_after_s=1.0,
        failure_backoff_s=0.5,
    )
    advisor = SocialAdvisor(backend, config, mode="simulated")
    events, advice = [], []
    for i in range(int(seconds * 10)):
        t = round(i * 0.1, 6)
        image = np.full((12, 16, 3), i // 7, dtype=np.uint8)  # the frame changes over time
        obs = Observation(
            t=t,
            state=RobotState(0, 0, 0, 0.3 + 0.01 * (i % 5), 0.1 * (i % 3 - 1)),
            goal=(9.0, 0.0),
            render=lambda image=image: image,
        )
        cues = [PERSON, GESTURE] if (i // 40) % 2 else [PERSON]
        a = advisor.observe(obs, cues, obs.state)
        advice.append(None if a is None else (a.v_h, a.w_h, a.weight, a.behavior))
        events.extend(e.to_dict() for e in advisor.drain_events())
    stats = advisor.stats()
    advisor.close()
    for e in events:
        e.pop("message", None)
    return events, advice, stats


def test_a_faulty_run_replays_exactly(tmp_path):
    log = tmp_path / "queries.jsonl"
    recorded = FaultyVLM(
        Varied(),
        latency_jitter_s=2.0,
        timeout_rate=0.15,
        error_rate=0.15,
        nonsense_rate=0.15,
        seed=11,
    )
    events, advice, stats = episode(recorded, str(log))
    failures = stats["failures"]
    assert stats["answered"] > 5 and failures["timeout"] and failures["http_error"]
    assert failures["unparseable"]

    replayed = make_backend(f"replay:{log}")
    events2, advice2, stats2 = episode(replayed, str(tmp_path / "again.jsonl"))
    assert events2 == events and advice2 == advice and stats2 == stats

    ordered = make_backend(f"replay:{log}", match="order")
    assert episode(ordered)[1] == advice


def test_log_records_are_keyed_by_prompt_and_image(tmp_path):
    log = tmp_path / "q.jsonl"
    episode(Varied(), str(log), seconds=3.0)
    records = read_log(log)
    assert records
    for r in records:
        assert r["key"] == query_key(r["prompt"], r["image_sha256"])
    image = np.full((12, 16, 3), 0, dtype=np.uint8)
    assert records[0]["image_sha256"] == image_sha256(image)


def test_replay_miss_and_logged_failures(tmp_path):
    log = tmp_path / "q.jsonl"
    failed = {
        "key": query_key("p", None),
        "answer": None,
        "error": "http_error",
        "message": "HTTP 500",
        "latency_s": 1.5,
    }
    log.write_text(json.dumps(failed) + "\n")
    vlm = make_backend(f"replay:{log}")
    with pytest.raises(VLMHTTPError, match="replayed failure") as info:
        vlm.query(VLMRequest(prompt="p"))
    assert info.value.latency_s == 1.5
    with pytest.raises(ReplayMissError):
        vlm.query(VLMRequest(prompt="another prompt"))


def test_bad_logs_are_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="not found"):
        make_backend(f"replay:{tmp_path / 'none.jsonl'}")
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"key": "a", "answer": "x"}\nnot json\n{"key": "b", "answer": "y"}\n')
    with pytest.raises(ValueError, match="line 2"):
        make_backend(f"replay:{bad}")
    truncated = tmp_path / "cut.jsonl"
    truncated.write_text('{"key": "a", "answer": "x"}\n{"key": "b", "ans')
    assert len(read_log(truncated)) == 1  # a crash mid-write loses only the last line
    with pytest.raises(ValueError, match="'key' and 'answer'"):
        bad.write_text('{"prompt": "p"}\n')
        make_backend(f"replay:{bad}")
    with pytest.raises(ValueError, match="match"):
        make_backend(f"replay:{truncated}", match="fuzzy")
