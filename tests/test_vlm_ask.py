"""`vsn ask`: the JSON keys, the human output, and one-line errors without tracebacks."""

from __future__ import annotations

import json
import socket

import imageio.v3 as iio
import numpy as np
import pytest
from typer.testing import CliRunner

from vlm_social_nav.cli import app
from vlm_social_nav.social.prompt import PromptConfig, build_prompt
from vlm_social_nav.vlm.replay import image_sha256, query_key

runner = CliRunner()
FRAME = np.random.default_rng(5).integers(0, 256, (24, 32, 3), dtype=np.uint8)


@pytest.fixture
def frame_file(tmp_path):
    path = tmp_path / "frame.png"
    iio.imwrite(path, FRAME)
    return path


def replay_log(tmp_path, answer, velocity=0.28, angular=0.0, rules="right-hand"):
    prompt = build_prompt(velocity, angular, PromptConfig(rules=rules))
    record = {"key": query_key(prompt, image_sha256(FRAME)), "answer": answer, "latency_s": 2.5}
    log = tmp_path / "log.jsonl"
    log.write_text(json.dumps(record) + "\n")
    return log


def test_json_output_has_exactly_the_documented_keys(tmp_path, frame_file):
    log = replay_log(tmp_path, "Move right with slow down.", velocity=0.4, angular=-0.2)
    result = runner.invoke(
        app,
        [
            "ask",
            str(frame_file),
            "--vlm",
            f"replay:{log}",
            "--velocity",
            "0.4",
            "--angular",
            "-0.2",
            "--json",
        ],
    )
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert set(data) == {"prompt", "answer", "behavior", "preferred", "latency_s", "dropped_chars"}
    assert data["dropped_chars"] == 0
    assert "- heading direction: right\n- linear velocity: 0.40" in data["prompt"]
    assert data["answer"] == "Move right with slow down."
    assert data["behavior"] == {"direction": "right", "speed": "slow down"}
    # eq. 3 by hand: v_h = 0.4 - 0.15 (slow down), w_h = -0.3 (right), ScoringConfig's tables
    assert data["preferred"] == {"v": pytest.approx(0.25), "w": pytest.approx(-0.3)}
    assert data["latency_s"] == 2.5


def test_nonsense_gives_null_behavior_and_preferred(tmp_path, frame_file):
    log = replay_log(tmp_path, "The weather is nice.", rules="left-hand")
    result = runner.invoke(
        app, ["ask", str(frame_file), "--vlm", f"replay:{log}", "--rules", "left-hand", "--json"]
    )
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["behavior"] is None and data["preferred"] is None
    assert "Move to the left when passing" in data["prompt"]


def test_human_output(tmp_path, frame_file):
    log = replay_log(tmp_path, "Move straight with stop")
    result = runner.invoke(app, ["ask", str(frame_file), "--vlm", f"replay:{log}"])
    assert result.exit_code == 0, result.output
    assert "Answer Format:" in result.stdout
    assert "behavior:  Move straight with stop" in result.stdout
    assert "v_h = 0.000 m/s" in result.stdout and "latency:   2.500 s" in result.stdout


def one_line_error(result, *fragments):
    assert result.exit_code != 0
    assert "Traceback" not in result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:"), result.stderr
    for fragment in fragments:
        assert fragment in lines[0]


def test_missing_image(tmp_path):
    result = runner.invoke(app, ["ask", str(tmp_path / "none.png"), "--vlm", "oracle"])
    one_line_error(result, "not found")
    one_line_error(runner.invoke(app, ["ask", "--vlm", "oracle"]), "IMAGE")


def test_unknown_spec(frame_file):
    result = runner.invoke(app, ["ask", str(frame_file), "--vlm", "nosuch:model"])
    one_line_error(result, "unknown VLM spec", "openai")


def test_unreachable_server(frame_file, monkeypatch):
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    result = runner.invoke(
        app,
        [
            "ask",
            str(frame_file),
            "--vlm",
            "openai:m",
            "--base-url",
            f"http://127.0.0.1:{port}/v1",
            "--json",
        ],
    )
    one_line_error(result, "connection_error: openai:m: cannot connect", f"127.0.0.1:{port}")


def test_bad_rules_and_unreadable_image(tmp_path, frame_file):
    result = runner.invoke(app, ["ask", str(frame_file), "--vlm", "oracle", "--rules", "nope"])
    one_line_error(result, "--rules")
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"not an image")
    one_line_error(runner.invoke(app, ["ask", str(junk), "--vlm", "oracle"]), "cannot be read")
