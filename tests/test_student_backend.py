"""The `student` VLM backend: answers in the paper's grammar from a weights file, with numpy
only; its latency, errors, the packaged default and `vsn ask --vlm student:PATH --json`."""

from __future__ import annotations

import json
import subprocess
import sys

import imageio.v3 as iio
import numpy as np
import pytest

from vlm_social_nav.distill.features import StudentInputConfig, prompt_feature_names
from vlm_social_nav.distill.weights import ConvLayer, StudentNetConfig, save_student
from vlm_social_nav.social.answer import parse_answer
from vlm_social_nav.social.prompt import build_prompt
from vlm_social_nav.vlm import student as student_module
from vlm_social_nav.vlm.base import VLMError, VLMRequest, is_deterministic, make_backend

CONFIG = StudentNetConfig(
    inputs=StudentInputConfig(image_width=16, image_height=12),
    convs=[ConvLayer(channels=2, kernel=3, stride=2)],
    hidden=2,
)
FRAME = np.random.default_rng(1).integers(0, 256, (24, 32, 3), dtype=np.uint8)


def hand_weights(path, direction_bias, speed_bias, v_to_stop: float = 0.0):
    """Weights whose answer is known by hand: every weight 0 except the head biases, and
    optionally a path v (prompt slot) -> hidden unit 0 -> the speed logit of "stop"."""
    arrays = {k: np.zeros(s, np.float32) for k, s in CONFIG.weight_shapes().items()}
    arrays["direction.bias"][:] = direction_bias
    arrays["speed.bias"][:] = speed_bias
    image_size = CONFIG.joint_size() - len(prompt_feature_names(CONFIG.inputs))
    arrays["fc.weight"][0, image_size + prompt_feature_names(CONFIG.inputs).index("v")] = 1.0
    arrays["speed.weight"][3, 0] = v_to_stop  # SPEEDS[3] == "stop"
    save_student(path, CONFIG, arrays, {})
    return path


def test_answer_is_the_paper_grammar_and_parses(tmp_path):
    """Direction bias largest for "right" (DIRECTIONS[2]), speed bias for "slow down"
    (SPEEDS[0]) -> "Move right with slow down", which parse_answer reads back."""
    path = hand_weights(tmp_path / "s.npz", [0, 0, 2], [1, 0, 0, 0])
    backend = make_backend(f"student:{path}")
    reply = backend.query(VLMRequest(prompt=build_prompt(0.3, 0.0), image=FRAME))
    assert reply.text == "Move right with slow down"
    behavior = parse_answer(reply.text)
    assert (behavior.direction, behavior.speed) == ("right", "slow down")
    assert backend.name == f"student:{path}"


def test_the_prompt_reaches_the_answer(tmp_path):
    """With v -> hidden 0 -> "stop" weighted 10: at v = 0.30 the stop logit is 10 * 0.3 = 3
    > the slow-down bias 1, at v = 0.05 it is 0.5 < 1."""
    path = hand_weights(tmp_path / "s.npz", [0, 1, 0], [1, 0, 0, 0], v_to_stop=10.0)
    backend = make_backend(f"student:{path}")
    fast = backend.query(VLMRequest(prompt=build_prompt(0.3, 0.0), image=FRAME))
    slow = backend.query(VLMRequest(prompt=build_prompt(0.05, 0.0), image=FRAME))
    assert (fast.text, slow.text) == ("Move straight with stop", "Move straight with slow down")


def test_the_requests_tracks_reach_the_answer(tmp_path):
    """The track slot "t0.closing" -> hidden 0 -> "stop" weighted 10, against a slow-down bias
    of 1. A robot at (1, 2) facing +y (theta = pi / 2), at rest: a person 2 m ahead of it at
    (1, 4) walking toward it at 1 m/s closes at 1 / speed_scale 1.5 -> logit 6.7: "stop";
    the same person walking away closes at -1 / 1.5 (ReLU: 0): "slow down"; no people (or
    no state) gives zeros: "slow down"."""
    from vlm_social_nav.types import RobotState, TrackedPerson

    names = prompt_feature_names(CONFIG.inputs)
    arrays = {k: np.zeros(s, np.float32) for k, s in CONFIG.weight_shapes().items()}
    arrays["speed.bias"][:] = [1, 0, 0, 0]
    image_size = CONFIG.joint_size() - len(names)
    arrays["fc.weight"][0, image_size + names.index("t0.closing")] = 1.0
    arrays["speed.weight"][3, 0] = 10.0
    path = tmp_path / "t.npz"
    save_student(path, CONFIG, arrays, {})
    backend = make_backend(f"student:{path}")
    state = RobotState(1.0, 2.0, np.pi / 2, 0.0, 0.0)

    def speed(vy: float, with_state: bool = True) -> str:
        person = TrackedPerson(id=1, x=1.0, y=4.0, vx=0.0, vy=vy)
        request = VLMRequest(
            prompt=build_prompt(0.0, 0.0), image=FRAME, people=(person,),
            state=state if with_state else None,
        )  # fmt: skip
        return parse_answer(backend.query(request).text).speed

    assert speed(-1.0) == "stop"
    assert speed(1.0) == "slow down"
    assert speed(-1.0, with_state=False) == "slow down"


def test_latency_fixed_on_simulated_time_measured_otherwise(tmp_path):
    """simulated: StudentConfig.latency_s exactly (episodes stay deterministic); real clock:
    the measured compute time, positive and well under a second."""
    path = hand_weights(tmp_path / "s.npz", [1, 0, 0], [0, 1, 0, 0])
    backend = make_backend(f"student:{path}", latency_s=3.0)
    request = VLMRequest(prompt=build_prompt(0.3, 0.0), image=FRAME, simulated=True)
    assert backend.query(request).latency_s == 3.0
    real = backend.query(VLMRequest(prompt=build_prompt(0.3, 0.0), image=FRAME)).latency_s
    assert 0 < real < 1.0  # a tiny net: milliseconds, not the simulated 3 s
    assert is_deterministic(f"student:{path}") and is_deterministic("student")


def test_a_rewritten_file_is_read_again(tmp_path):
    """The loaded weights are cached per file version: a new file at the same path (same size,
    other mtime; or other size, same mtime) is read again, an unchanged one is not."""
    import os

    path = hand_weights(tmp_path / "s.npz", [1, 0, 0], [1, 0, 0, 0])
    request = VLMRequest(prompt="", image=FRAME)
    first = make_backend(f"student:{path}")
    assert make_backend(f"student:{path}").model is first.model  # unchanged: cached
    assert first.query(request).text == "Move left with slow down"
    mtime = path.stat().st_mtime_ns
    size = path.stat().st_size
    hand_weights(path, [0, 0, 1], [1, 0, 0, 0])  # same arrays' shapes: same size
    assert path.stat().st_size == size
    os.utime(path, ns=(mtime + 10**9, mtime + 10**9))
    assert make_backend(f"student:{path}").query(request).text == "Move right with slow down"
    arrays = {k: np.zeros(s, np.float32) for k, s in CONFIG.weight_shapes().items()}
    arrays["speed.bias"][3] = 1.0  # -> "Move left with stop" (argmax of zeros: left)
    save_student(path, CONFIG, arrays, {"a longer meta": "changes the size"})
    assert path.stat().st_size != size
    os.utime(path, ns=(mtime + 10**9, mtime + 10**9))  # the mtime of the last version
    assert make_backend(f"student:{path}").query(request).text == "Move left with stop"


def test_no_image_is_a_vlm_error(tmp_path):
    backend = make_backend(f"student:{hand_weights(tmp_path / 's.npz', [1, 0, 0], [1, 0, 0, 0])}")
    with pytest.raises(VLMError, match=r"^student needs a camera frame$"):
        backend.query(VLMRequest(prompt="x"))


def test_a_frame_too_small_is_a_vlm_error(tmp_path):
    """A frame smaller than the net's input fails this query, not the advisor."""
    backend = make_backend(f"student:{hand_weights(tmp_path / 's.npz', [1, 0, 0], [1, 0, 0, 0])}")
    with pytest.raises(VLMError, match="smaller than the net's input"):
        backend.query(VLMRequest(prompt="x", image=np.zeros((5, 5, 3), np.uint8)))


def test_missing_packaged_weights_say_to_run_make_student(tmp_path, monkeypatch):
    monkeypatch.setattr(student_module, "DEFAULT_WEIGHTS", tmp_path / "default_student.npz")
    with pytest.raises(ValueError, match="make student") as info:
        make_backend("student")
    assert "\n" not in str(info.value) and "default_student.npz" in str(info.value)


def test_packaged_weights_are_used_by_plain_student(tmp_path, monkeypatch):
    path = hand_weights(tmp_path / "default_student.npz", [0, 0, 1], [0, 0, 0, 1])
    monkeypatch.setattr(student_module, "DEFAULT_WEIGHTS", path)
    reply = make_backend("student").query(VLMRequest(prompt="", image=FRAME))
    assert reply.text == "Move right with stop"


def test_bad_weights_file_is_one_line_naming_it(tmp_path):
    """A missing or corrupt file fails when the backend is made, naming the file."""
    with pytest.raises(ValueError, match="do not exist") as info:
        make_backend(f"student:{tmp_path / 'nope.npz'}")
    assert "nope.npz" in str(info.value)
    bad = tmp_path / "bad.npz"
    bad.write_text("not weights")
    with pytest.raises(ValueError, match="cannot be read") as info:
        make_backend(f"student:{bad}")
    assert str(bad) in str(info.value) and "\n" not in str(info.value)


def test_unknown_option_names_the_spec():
    with pytest.raises(ValueError, match="latency"):
        make_backend("student:x.npz", latency_s=float("nan"))


def test_packaged_weights_are_package_data():
    """pyproject ships every .npz under vlm_social_nav (the default student included)."""
    from pathlib import Path

    text = (Path(__file__).parents[1] / "pyproject.toml").read_text()
    section = text.split("[tool.setuptools.package-data]\n", 1)[1]
    line = section.splitlines()[0]
    assert line.startswith("vlm_social_nav = [") and '"**/*.npz"' in line
    assert student_module.DEFAULT_WEIGHTS.relative_to(
        Path(student_module.__file__).resolve().parents[1]
    ) == Path("distill/default_student.npz")


BLOCK_TORCH = """
import importlib.abc, sys

class Absent(importlib.abc.MetaPathFinder):  # as if torch were not installed
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in {"torch", "torchvision", "transformers", "ultralytics"}:
            raise ModuleNotFoundError(f"No module named {name!r}")
        return None

sys.meta_path.insert(0, Absent())
from vlm_social_nav.cli import main
sys.argv = ["vsn", *sys.argv[1:]]
main()
"""


def test_vsn_ask_with_the_student_runs_without_torch(tmp_path):
    """`vsn ask IMAGE --vlm student:PATH --json` in a process where torch cannot be imported:
    the JSON answer and behaviour of the hand weights."""
    path = hand_weights(tmp_path / "s.npz", [2, 0, 0], [0, 0, 3, 0])
    frame = tmp_path / "frame.png"
    iio.imwrite(frame, FRAME)
    args = ["ask", str(frame), "--vlm", f"student:{path}", "--json"]
    done = subprocess.run(
        [sys.executable, "-c", BLOCK_TORCH, *args], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr[-2000:]
    data = json.loads(done.stdout)
    assert data["answer"] == "Move left with constant"
    assert data["behavior"] == {"direction": "left", "speed": "constant"}


def test_vsn_ask_with_a_bad_student_file_is_one_line(tmp_path):
    from typer.testing import CliRunner

    from vlm_social_nav.cli import app

    frame = tmp_path / "frame.png"
    iio.imwrite(frame, FRAME)
    result = CliRunner().invoke(app, ["ask", str(frame), "--vlm", f"student:{tmp_path}/x.npz"])
    assert result.exit_code != 0
    assert "x.npz do not exist" in result.output and "Traceback" not in result.output
