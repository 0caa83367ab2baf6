"""The query log replayed: a run re-runs exactly, failures included, by key or in order."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vlm_social_nav.social.advisor import AdvisorConfig, SocialAdvisor
from vlm_social_nav.types import Detection, Observation, RobotState
from vlm_social_nav.vlm.base import (
    VLMHTTPError,
    VLMReply,
    VLMRequest,
    backend_schemes,
    is_deterministic,
    make_backend,
    register_backend,
)
from vlm_social_nav.vlm.faults import FaultyVLM
from vlm_social_nav.vlm.replay import (
    ReplayMissError,
    episode_log,
    image_sha256,
    query_key,
    read_log,
    resolve_replay_spec,
    start_order,
)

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
    # enough answers came back to compare (superseded ones too: the gesture's queries pre-empt)
    assert stats["answered"] + stats["superseded"] > 5
    assert failures["timeout"] and failures["http_error"]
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


# -- replayable paid runs: a backend that is not deterministic is logged by default -----------


class Jitter:
    """A stand-in for a paid VLM: the oracle's answer after a random latency (an unseeded
    generator), which in simulated mode moves the answer's arrival and so the episode."""

    name = "test_jitter"

    def __init__(self) -> None:
        self.oracle = make_backend("oracle")
        self.rng = np.random.default_rng()

    def query(self, request: VLMRequest) -> VLMReply:
        text = self.oracle.query(request).text
        return VLMReply(text=text, latency_s=float(self.rng.uniform(0.2, 3.0)))


if "test_jitter" not in backend_schemes():
    register_backend("test_jitter")(lambda arg, **options: Jitter())


def test_determinism_is_the_backends_declaration():
    assert is_deterministic("oracle") and is_deterministic("oracle:left-hand")
    assert is_deterministic("replay:any.jsonl")
    assert is_deterministic("faulty:oracle?latency_s=3&wrong_rate=0.2")
    assert is_deterministic("faulty:faulty:oracle?seed=2?latency_s=1")
    assert not is_deterministic("openai:gpt-4o")
    assert not is_deterministic("hf:/models/llava")
    assert not is_deterministic("faulty:openai:gpt-4o?latency_s=1")
    assert not is_deterministic("test_jitter")  # registered without a declaration
    with pytest.raises(ValueError, match="unknown VLM spec"):
        is_deterministic("nope:x")


def test_replay_folder_finds_each_episodes_log(tmp_path):
    (tmp_path / "queries").mkdir()
    bench_log = tmp_path / "queries" / "frontal_approach__vlm_social_nav__2.jsonl"
    bench_log.write_text("")
    assert episode_log(tmp_path, "frontal_approach__vlm_social_nav__2") == bench_log
    own = tmp_path / "frontal_approach__vlm_social_nav__2.jsonl"
    own.write_text("")
    assert episode_log(tmp_path, "frontal_approach__vlm_social_nav__2.jsonl") == own
    assert resolve_replay_spec(f"replay:{tmp_path}", own.stem) == f"replay:{own}"
    assert resolve_replay_spec("oracle", own.stem) == "oracle"
    with pytest.raises(ValueError, match="no query log for episode intersection__dwa__0"):
        resolve_replay_spec(f"replay:{tmp_path}", "intersection__dwa__0")
    with pytest.raises(ValueError, match="is a folder"):
        make_backend(f"replay:{tmp_path}")


def _steps(out):
    import csv

    with (out / "episodes.csv").open() as f:
        return [(r["scenario"], r["seed"], r["steps"], r["vlm_queries"]) for r in csv.DictReader(f)]


@pytest.mark.slow
def test_a_paid_bench_is_logged_and_replays_exactly(tmp_path):
    from vlm_social_nav.eval.suite import BenchConfig, run_bench

    config = BenchConfig(
        scenarios=("frontal_gesture",),
        policies=("vlm_social_nav",),
        runs=2,
        jobs=1,  # the test's backend is registered in this process only
        video=False,
        vlm="test_jitter",
    )
    paid = tmp_path / "paid"
    run_bench(config, paid)
    logs = sorted(p.name for p in (paid / "queries").iterdir())
    assert logs == [
        "frontal_gesture__vlm_social_nav__0.jsonl",
        "frontal_gesture__vlm_social_nav__1.jsonl",
    ]
    assert all(read_log(paid / "queries" / name) for name in logs)

    replay = config.model_copy(update={"vlm": f"replay:{paid}"})
    again, twice = tmp_path / "again", tmp_path / "twice"
    run_bench(replay, again)
    run_bench(replay, twice)
    assert _steps(again) == _steps(paid)  # the same steps, the same queries
    assert not (again / "queries").exists()  # replay is deterministic: nothing to log
    assert (again / "results.json").read_bytes() == (twice / "results.json").read_bytes()
    paid_rows = (paid / "episodes.csv").read_text().splitlines()
    assert (again / "episodes.csv").read_text().splitlines() == paid_rows


@pytest.mark.slow
def test_a_sweep_over_a_paid_vlm_is_logged_and_replays(tmp_path):
    from vlm_social_nav.eval.sweep import SweepConfig, run_sweep

    config = SweepConfig(
        scenarios=("frontal_gesture",), latencies=(1.0,), wrong_rates=(0.3,), runs=1, jobs=1
    )
    paid = tmp_path / "paid"
    run_sweep(config.model_copy(update={"inner": "test_jitter"}), paid)
    name = "latency_1__wrong_0.3__frontal_gesture__vlm_social_nav__0.jsonl"
    assert [p.name for p in (paid / "queries").iterdir()] == [name]
    again = tmp_path / "again"
    run_sweep(config.model_copy(update={"inner": f"replay:{paid}"}), again)
    assert (again / "sweep.csv").read_text() == (paid / "sweep.csv").read_text()


@pytest.mark.slow
def test_vsn_run_logs_a_paid_vlm_by_default(tmp_path):
    from typer.testing import CliRunner

    from vlm_social_nav.cli import app

    runner = CliRunner()
    args = ["run", "--scenario", "frontal_gesture", "--policy", "vlm_social_nav"]
    paid = runner.invoke(app, [*args, "--vlm", "test_jitter", "--out", str(tmp_path / "a")])
    assert paid.exit_code == 0, paid.output
    assert "logged to" in paid.output and read_log(tmp_path / "a" / "queries.jsonl")
    replay = runner.invoke(
        app, [*args, "--vlm", f"replay:{tmp_path / 'a'}", "--out", str(tmp_path / "b")]
    )
    assert replay.exit_code == 0, replay.output
    assert not (tmp_path / "b" / "queries.jsonl").exists()
    first = json.loads((tmp_path / "a" / "episode.json").read_text())
    second = json.loads((tmp_path / "b" / "episode.json").read_text())
    assert first["steps"] == second["steps"]
    oracle = runner.invoke(app, [*args, "--out", str(tmp_path / "c")])
    assert oracle.exit_code == 0 and not (tmp_path / "c" / "queries.jsonl").exists()


def test_records_are_replayed_in_the_order_their_queries_started():
    """A log is written as queries finish; with two in flight the later-started one can finish
    first (logged at t = 2.0 before the one started at 1.0). Replay reads them by start time,
    ties in file order; a log without `t` everywhere stays in file order."""
    logged = [{"t": 2.0, "n": 0}, {"t": 1.0, "n": 1}, {"t": 2.0, "n": 2}, {"t": 0, "n": 3}]
    assert [r["n"] for r in start_order(logged)] == [3, 1, 0, 2]
    assert [r["n"] for r in start_order([{"t": 2.0, "n": 0}, {"n": 1}])] == [0, 1]
    assert [r["n"] for r in start_order([{"t": True, "n": 0}, {"t": 0.5, "n": 1}])] == [0, 1]
