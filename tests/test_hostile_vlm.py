"""Hostile VLM servers (issue 15, items 3 and 4): bounded time, bounded answers, no secrets.

The server is test_vlm_openai_faults.py's `FaultServer` on 127.0.0.1: headers then one byte a
second, headers then nothing, no answer at all, a 20 MB answer, and answers and error bodies
that echo the API key it was sent. Hang tests run the query on a thread and assert it returned
within the deadline + 5 s, so that a hang fails the test instead of holding it.
"""

from __future__ import annotations

import json
import logging
import os
import secrets as pysecrets
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
import yaml

from test_vlm_openai_faults import ANSWER, HUGE_ANSWER, HUGE_BODY, FaultServer
from vlm_social_nav.eval.record import EpisodeRecord, StepRecord
from vlm_social_nav.eval.video import caption_text
from vlm_social_nav.io import write_json_atomic
from vlm_social_nav.sim.scenario import load_scenario
from vlm_social_nav.social.advisor import AdvisorConfig, SocialAdvisor
from vlm_social_nav.social.execution import Query, run_query
from vlm_social_nav.types import Advice, Behavior, Detection, Observation, RobotState
from vlm_social_nav.vlm.base import (
    VLMError,
    VLMHTTPError,
    VLMReply,
    VLMRequest,
    VLMTimeout,
    bound_reply,
    make_backend,
)

IMAGE = np.zeros((8, 10, 3), dtype=np.uint8)
REQUEST = VLMRequest(prompt="Where to?", image=IMAGE)
VSN = (sys.executable, "-c", "from vlm_social_nav.cli import main; main()")  # `vsn`
SLACK_S = 5.0  # a hang test asserts "returned within deadline + 5 s"
PERSON = Detection("person", (100, 20, 160, 200), score=0.9)  # a 180 px tall person: a cue


def observation(t: float) -> Observation:
    return Observation(t=t, state=RobotState(0.0, 0.0, 0.0, 0.3, 0.0), goal=(5.0, 0.0),
                       render=lambda: IMAGE)  # fmt: skip


@pytest.fixture(scope="module")
def server():
    s = FaultServer()
    try:
        yield s
    finally:
        s.close()


@pytest.fixture
def key(monkeypatch) -> str:
    """A random 32-character API key in OPENAI_API_KEY (and no OPENAI_BASE_URL)."""
    value = pysecrets.token_hex(16)
    monkeypatch.setenv("OPENAI_API_KEY", value)
    monkeypatch.delenv("OPENAI_BASE_URL", raising=False)
    return value


def timed_query(backend, wait_s: float) -> tuple[float, object]:
    """Run backend.query(REQUEST) on a thread; (seconds it took, reply or exception).
    Fails (rather than hangs) when it has not returned after `wait_s`."""
    outcome: dict[str, object] = {}

    def ask() -> None:
        start = time.perf_counter()
        try:
            outcome["result"] = backend.query(REQUEST)
        except Exception as exc:
            outcome["result"] = exc
        outcome["elapsed"] = time.perf_counter() - start

    thread = threading.Thread(target=ask, daemon=True)
    thread.start()
    thread.join(wait_s)
    assert not thread.is_alive(), f"query() still running after {wait_s} s"
    return outcome["elapsed"], outcome["result"]  # type: ignore[return-value]


# -- a total deadline per query ---------------------------------------------------------------
@pytest.mark.parametrize("mode", ["drip", "silent", "mute"])
def test_no_server_holds_a_query_past_its_deadline(server, key, mode):
    """Headers then a byte a second (a per-read timeout never fires), headers then nothing,
    or a connection that is never answered: a timeout by the deadline."""
    deadline = 2.0
    vlm = make_backend("openai:m", base_url=server.url(mode), timeout_s=deadline)
    elapsed, result = timed_query(vlm, deadline + SLACK_S)
    assert isinstance(result, VLMTimeout), result
    assert str(result) == f"openai:m: no answer from {server.url(mode)} within 2 s"
    assert elapsed < deadline + SLACK_S


def test_retries_and_backoff_stay_within_the_deadline(server, key):
    """Five retries with 0.4, 0.8, 1.6, 3.2, 6.4 s of backoff (12.4 s) under a 1 s deadline."""
    vlm = make_backend(
        "openai:m", base_url=server.url("e500"), timeout_s=1.0, max_retries=5, backoff_s=0.4
    )
    elapsed, result = timed_query(vlm, 1.0 + SLACK_S)
    assert isinstance(result, VLMTimeout), result
    assert elapsed < 1.0 + SLACK_S


def test_vsn_ask_timeout_against_a_drip_server(server, key, tmp_path):
    """`vsn ask --timeout 2` against headers then a byte a second: one line, exit code 2."""
    frame = tmp_path / "frame.png"
    import imageio.v3 as iio

    iio.imwrite(frame, IMAGE)
    command = [*VSN, "ask", str(frame)]
    command += ["--vlm", "openai:m", "--base-url", server.url("drip"), "--timeout", "2"]
    start = time.perf_counter()
    try:
        done = subprocess.run(
            command, capture_output=True, text=True, timeout=2 + SLACK_S + 10, env=os.environ
        )
    except subprocess.TimeoutExpired:
        pytest.fail("vsn ask --timeout 2 did not return")
    assert time.perf_counter() - start < 2 + SLACK_S + 10  # the interpreter's start included
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "timeout" in lines[0] and "within 2 s" in lines[0], done.stderr


# -- bounded answers --------------------------------------------------------------------------
MEMORY_PROBE = """
import resource, sys
from vlm_social_nav.vlm.base import VLMRequest, make_backend
ok, huge = sys.argv[1:3]
request = VLMRequest(prompt="Where to?")
make_backend("openai:m", base_url=ok).query(request)  # warm: every import done
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
reply = make_backend("openai:m", base_url=huge, timeout_s=20.0).query(request)
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(len(reply.text), reply.dropped_chars, after - before)
"""


def test_a_20_mb_answer_is_read_up_to_the_body_cap(server, key):
    """The body is cut at max_response_bytes (64 KiB), the answer recovered from it, then cut
    to 4096 characters; every other character is counted as dropped."""
    body = HUGE_BODY
    start = body.index(HUGE_ANSWER[:40].encode())  # where the answer begins in the body
    vlm = make_backend("openai:m", base_url=server.url("huge"), timeout_s=20.0)
    _, reply = timed_query(vlm, 20.0 + SLACK_S)
    assert isinstance(reply, VLMReply), reply
    assert reply.text == HUGE_ANSWER[: 65536 - start]  # the answer, as far as the body was read
    assert reply.dropped_chars == len(body) - 65536  # the unread bytes (Content-Length)
    bounded = bound_reply(reply, 4096)
    assert bounded.text == HUGE_ANSWER[:4096]
    # all but 4096 characters of the answer and its envelope's tail: the body less its head
    assert bounded.dropped_chars == len(body) - start - 4096


def test_a_20_mb_answer_is_not_held_in_memory(server, key):
    """In a process of its own (the server's 20 MB stay out of the measure): the peak
    resident memory grows by far less than the 20 MB body while it is answered."""
    command = [sys.executable, "-c", MEMORY_PROBE, server.url("ok"), server.url("huge")]
    done = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    chars, dropped, grown_kib = (int(v) for v in done.stdout.split())
    assert chars <= 65536 and dropped > 19_000_000
    assert grown_kib < 10_000  # [KiB]; the whole body would be 20 MB, its text 20 MB more


def test_the_advisor_worker_caps_any_backends_answer():
    """Every backend's reply goes through the cap in run_query, whatever the backend."""

    class Huge:
        name = "huge"

        def query(self, request: VLMRequest) -> VLMReply:
            return VLMReply(text="Move left with stop. " + "y" * 1_000_000, latency_s=0.1)

    query = Query(t_start=0.0, prompt="p", v_t=0.0, cues=frozenset(), request=REQUEST)
    run_query(query, Huge(), hash_image=False, max_answer_chars=100)
    assert query.reply is not None
    assert query.reply.text == ("Move left with stop. " + "y" * 79)
    assert query.reply.dropped_chars == 21 + 1_000_000 - 100
    assert query.behavior == Behavior("left", "stop")


def test_an_advice_is_stored_once_not_at_every_step():
    answer = "Move right with slow down. " + "z" * 4000
    advice = Advice(0.2, -0.1, behavior=Behavior("right", "slow down"), answer=answer)
    steps = []
    for i in range(50):
        step_advice = None if i < 5 else Advice(**{**vars(advice), "weight": 1 - i / 100})
        steps.append(StepRecord(i * 0.1, 0, 0, 0, 0, 0, 0, 0, advice=step_advice))
    record = EpisodeRecord(
        "s", 0, "p", "goal", 0.1, 0.3, (0, 0), (1, 0), 0.2, 5.0, "any", steps=steps
    )
    text = json.dumps(record.to_dict())
    assert text.count("zzzz" * 1000) == 1  # one copy of the answer, not 45
    assert len(text) < 4000 + 50 * 400
    again = EpisodeRecord.from_dict(json.loads(text))
    assert [s.advice for s in again.steps] == [s.advice for s in steps]
    # an episode.json of the format before (the whole advice at every step) still reads
    old = json.loads(text)
    old.pop("advices")
    for step, original in zip(old["steps"], steps, strict=True):
        step["advice"] = None if original.advice is None else original.advice.to_dict()
    assert [s.advice for s in EpisodeRecord.from_dict(old).steps] == [s.advice for s in steps]


# -- secrets ----------------------------------------------------------------------------------
def test_a_key_echoed_in_the_answer_is_redacted(server, key):
    reply = make_backend("openai:m", base_url=server.url("echo")).query(REQUEST)
    assert server.keys[-1] == key  # the server did get the key
    assert reply.text == f"{ANSWER}. Key: ***"


@pytest.mark.parametrize("mode", ["echo500", "echo401"])
def test_a_key_echoed_in_an_error_body_is_redacted(server, key, mode):
    vlm = make_backend("openai:m", base_url=server.url(mode), max_retries=0)
    with pytest.raises(VLMHTTPError) as info:
        vlm.query(REQUEST)
    assert server.keys[-1] == key
    assert key not in str(info.value)
    assert ("bad key ***" in str(info.value)) == (mode == "echo500")


def test_vsn_ask_json_has_no_key_and_a_bounded_answer(server, key, tmp_path):
    import imageio.v3 as iio

    frame = tmp_path / "frame.png"
    iio.imwrite(frame, IMAGE)
    outputs = []
    for mode in ("echo", "huge"):
        command = [*VSN, "ask", str(frame), "--json"]
        command += ["--vlm", "openai:m", "--base-url", server.url(mode), "--timeout", "20"]
        done = subprocess.run(command, capture_output=True, text=True, timeout=60)
        assert done.returncode == 0, done.stderr
        outputs.append(done.stdout + done.stderr)
    echo, huge = (json.loads(o) for o in outputs)
    assert echo["answer"] == f"{ANSWER}. Key: ***" and echo["dropped_chars"] == 0
    assert echo["behavior"] == {"direction": "right", "speed": "slow down"}
    assert huge["answer"] == HUGE_ANSWER[:4096] and len(outputs[1]) < 4096 + 2000
    assert all(key not in o for o in outputs)


def test_log_records_are_redacted(key, caplog):
    logger = logging.getLogger("some.library")
    with caplog.at_level(logging.INFO):
        logger.warning("server said %s", f"bad key {key}")
        try:
            raise RuntimeError(f"token {key} refused")
        except RuntimeError:
            logger.exception("failed")
    text = caplog.text
    assert "server said bad key ***" in text and "RuntimeError: token *** refused" in text
    assert key not in text


def test_files_and_captions_are_redacted(key, tmp_path):
    write_json_atomic(tmp_path / "a.json", {"answer": f"Move left with stop {key}"})
    assert key not in (tmp_path / "a.json").read_text()
    assert caption_text(f"Move left\nwith stop {key}") == 'VLM: "Move left with stop ***"'


def test_vsn_run_against_an_echoing_server_writes_and_prints_no_key(server, key, tmp_path):
    """`vsn run` with a VLM that echoes the key in its answers, 500 and 401 bodies: no file
    in the out folder, and neither stdout nor stderr, holds the key; the episode keeps its
    answers (redacted) once per advice."""
    data = load_scenario("intersection").model_dump(mode="json", exclude_none=True)
    data.update(name="short_intersection", timeout=9.0)  # queries from t = 5 s
    scenario = tmp_path / "short.yaml"
    scenario.write_text(yaml.safe_dump(data))
    out = tmp_path / "run"
    env = {**os.environ, "OPENAI_BASE_URL": server.url("echomix"), "OPENAI_API_KEY": key}
    command = [*VSN, "run", "--scenario", str(scenario)]
    command += ["--policy", "vlm_social_nav", "--vlm", "openai:m", "--out", str(out)]
    done = subprocess.run(command, capture_output=True, text=True, timeout=240, env=env)
    assert done.returncode == 0, done.stderr
    assert server.hits["echomix"] >= 2 and key in server.keys  # the server got the key
    assert key not in done.stdout and key not in done.stderr
    files = [p for p in out.rglob("*") if p.is_file()]
    assert {"episode.json", "queries.jsonl"} <= {p.name for p in files}
    for path in files:
        assert key.encode() not in path.read_bytes(), path
    record = EpisodeRecord.load(out / "episode.json")
    answers = [q.answer for s in record.steps for q in s.queries if q.answer]
    assert f"{ANSWER}. Key: ***" in answers
    log = [json.loads(line) for line in (out / "queries.jsonl").read_text().splitlines()]
    assert {r["error"] for r in log} >= {None, "http_error"}
    assert all(r["dropped_chars"] == 0 for r in log)


def test_the_advisor_message_of_a_failed_query_is_redacted(key):
    class Leaky:
        name = "leaky"

        def query(self, request: VLMRequest) -> VLMReply:
            raise VLMError(f"upstream said: key {key} is wrong")

    advisor = SocialAdvisor(Leaky(), mode="simulated")
    advisor.observe(observation(0.0), [PERSON])
    failed = [e for e in advisor.drain_events() if e.event == "query_failed"]
    assert [e.message for e in failed] == ["upstream said: key *** is wrong"]


def test_a_drip_server_is_a_failed_query_and_the_robot_keeps_going(server, key):
    """Thread mode on the real clock, the advisor's own timeout far away (30 s): the backend's
    2 s deadline ends the query, a timeout failure, and the next query is asked."""
    vlm = make_backend("openai:m", base_url=server.url("drip"), timeout_s=2.0)
    config = AdvisorConfig(query_timeout_s=30.0, failure_backoff_s=0.0, min_interval_s=0.0)
    advisor = SocialAdvisor(vlm, config, mode="thread")
    start = time.perf_counter()
    try:
        while time.perf_counter() - start < 2.0 + SLACK_S:
            assert advisor.observe(observation(time.perf_counter() - start), [PERSON]) is None
            if advisor.stats()["failures"]["timeout"] >= 1 and advisor.stats()["queries"] >= 2:
                break
            time.sleep(0.05)
        stats = advisor.stats()
    finally:
        advisor.close()
    assert stats["failures"]["timeout"] >= 1 and stats["queries"] >= 2, stats


def test_the_requests_own_deadline_is_kept_when_sooner(server, key):
    """The advisor's query_timeout_s (VLMRequest.timeout_s) under the backend's timeout_s: the
    query ends by the sooner, and the failure carries the time it took."""
    vlm = make_backend("openai:m", base_url=server.url("silent"), timeout_s=60.0)
    request = VLMRequest(prompt="Where to?", timeout_s=1.0)
    outcome: dict[str, object] = {}
    thread = threading.Thread(target=lambda: outcome.update(r=_failure(vlm, request)))
    thread.daemon = True
    thread.start()
    thread.join(1.0 + SLACK_S)
    assert not thread.is_alive(), "query() still running"
    error = outcome["r"]
    assert isinstance(error, VLMTimeout) and str(error).endswith("within 1 s")
    assert 1.0 <= error.latency_s < 1.0 + SLACK_S  # type: ignore[attr-defined]


def _failure(vlm, request: VLMRequest) -> Exception | None:
    try:
        vlm.query(request)
    except Exception as exc:
        return exc
    return None


def test_vsn_run_against_a_drip_server_ends_and_counts_timeouts(server, key, tmp_path):
    """`vsn run` whose every query meets headers then a byte a second: the episode runs to its
    end, each query a timeout failure after the advisor's 1 s query_timeout_s."""
    data = load_scenario("intersection").model_dump(mode="json", exclude_none=True)
    data.update(name="short_intersection", timeout=9.0)  # queries from t = 5 s
    scenario = tmp_path / "short.yaml"
    scenario.write_text(yaml.safe_dump(data))
    config = tmp_path / "policy.yaml"
    config.write_text(yaml.safe_dump({"advisor": {"query_timeout_s": 1.0}}))
    out = tmp_path / "run"
    env = {**os.environ, "OPENAI_BASE_URL": server.url("drip")}
    command = [*VSN, "run", "--scenario", str(scenario), "--policy", "vlm_social_nav"]
    command += ["--vlm", "openai:m", "--policy-config", str(config), "--out", str(out)]
    before = server.hits["drip"]
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=120, env=env)
    except subprocess.TimeoutExpired:
        pytest.fail("vsn run against a drip server did not end")
    assert done.returncode == 0, done.stderr
    record = EpisodeRecord.load(out / "episode.json")
    failed = [q for s in record.steps for q in s.queries if q.event == "query_failed"]
    assert failed and all(q.kind == "timeout" for q in failed)
    started = [q for s in record.steps for q in s.queries if q.event == "query_started"]
    # one request per query, no retry; the last may be cut off by the episode's end
    assert server.hits["drip"] - before == len(started) <= len(failed) + 1


def test_a_key_across_the_cap_is_redacted_not_half_kept(key):
    reply = bound_reply(VLMReply(text="a" * 4090 + key + "b" * 10, latency_s=0.0), 4096)
    # redacted first ("***" for the 32 characters), then cut: 4090 + 3 + 3 of the 10 b's
    assert reply.text == "a" * 4090 + "***" + "bbb"
    assert reply.dropped_chars == 7
