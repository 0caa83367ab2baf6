"""The `openai:` backend against a real `transformers serve` process on 127.0.0.1.

The server hosts the tiny random LLaVA built locally (tests/tiny_vlm.py). Its answers are
nonsense: they must parse to no behaviour, and the advisor must go on without advice.
Start-up is bounded (the test fails, it does not hang) and the process group is always killed.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from tiny_vlm import build_tiny_llava
from vlm_social_nav.social.advisor import AdvisorConfig, SocialAdvisor
from vlm_social_nav.social.answer import parse_answer
from vlm_social_nav.social.prompt import build_prompt
from vlm_social_nav.types import Detection, Observation, RobotState
from vlm_social_nav.vlm.base import VLMRequest, make_backend

STARTUP_TIMEOUT_S = 120.0  # importing torch and fastapi on a busy 2-core machine


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_healthy(url: str, process: subprocess.Popen, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise RuntimeError(f"transformers serve exited with {process.returncode}")
        try:
            with urllib.request.urlopen(url, timeout=2) as response:
                if response.status == 200:
                    return
        except OSError:
            pass
        time.sleep(0.5)
    raise TimeoutError(f"transformers serve not healthy at {url} after {timeout_s:g} s")


@pytest.fixture(scope="module")
def served_model(tmp_path_factory):
    model_dir = build_tiny_llava(tmp_path_factory.mktemp("tiny-llava-serve"))
    port = free_port()
    cli = Path(sys.executable).with_name("transformers")
    log = (tmp_path_factory.mktemp("serve-log") / "serve.log").open("w")
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "TRANSFORMERS_OFFLINE": "1"}
    process = subprocess.Popen(
        [
            str(cli),
            "serve",
            str(model_dir),
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            "--device",
            "cpu",
            "--log-level",
            "warning",
        ],
        stdout=log,
        stderr=subprocess.STDOUT,
        env=env,
        start_new_session=True,
    )
    try:
        wait_healthy(f"http://127.0.0.1:{port}/health", process, STARTUP_TIMEOUT_S)
        yield f"http://127.0.0.1:{port}/v1", str(model_dir)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGTERM)
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait(timeout=10)
        log.close()


IMAGE = np.random.default_rng(1).integers(0, 256, (240, 320, 3), dtype=np.uint8)


def test_real_server_answers_nonsense_which_parses_to_nothing(served_model, monkeypatch):
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    base_url, model = served_model
    vlm = make_backend(f"openai:{model}", base_url=base_url, max_tokens=12, timeout_s=60)
    reply = vlm.query(VLMRequest(prompt=build_prompt(0.28, 0.0), image=IMAGE))
    assert isinstance(reply.text, str) and reply.latency_s > 0
    assert parse_answer(reply.text) is None


def test_advisor_over_the_real_server_in_thread_mode(served_model, monkeypatch):
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    base_url, model = served_model
    vlm = make_backend(f"openai:{model}", base_url=base_url, max_tokens=12, timeout_s=60)
    advisor = SocialAdvisor(vlm, AdvisorConfig(query_timeout_s=60), mode="thread")
    person = Detection("person", (100, 20, 160, 200))
    t0 = time.monotonic()
    while time.monotonic() - t0 < 60 and not any(advisor.stats()["failures"].values()):
        obs = Observation(
            t=time.monotonic() - t0,
            state=RobotState(0, 0, 0, 0.3, 0.0),
            goal=(4.0, 0.0),
            render=lambda: IMAGE,
        )
        assert advisor.observe(obs, [person], obs.state) is None
        time.sleep(0.05)
    assert advisor.stats()["failures"]["unparseable"] == 1
    assert advisor.stats()["answered"] == 0
    advisor.close()
