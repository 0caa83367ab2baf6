"""Results that survive: episodes kept as they finish, --resume gives the results.json of an
uninterrupted run, Ctrl-C / SIGTERM stop a bench within 2 s leaving nothing that looks
complete, a killed worker is one line naming its episode."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import vlm_social_nav
from vlm_social_nav.eval import episodes
from vlm_social_nav.eval.suite import BenchConfig, run_bench

pytestmark = pytest.mark.slow
CONFIG = BenchConfig(
    scenarios=("frontal_approach",), policies=("dwa",), runs=3, jobs=2, video=False
)
ARGS = [
    "bench",
    "--runs",
    "3",
    "--jobs",
    "2",
    "--no-video",
    "--no-print",
    "--scenarios",
    "frontal_approach",
    "--policies",
    "dwa",
]
FINAL = ("results.json", "episodes.csv", "table.md", "timing.json")
STOP_S = 2.0  # [s] the target: a signal to the exit of the bench
MARGIN_S = 2.0  # [s] the interpreter's exit on a loaded test machine
START_WAIT_S = 300.0  # [s] bound on the wait for the first episode (spawned workers import mujoco)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("reference")
    run_bench(CONFIG, out)
    return out


def _start(out: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(Path(vlm_social_nav.__file__).parents[1])}
    command = [sys.executable, "-c", "from vlm_social_nav.cli import main; main()"]
    return subprocess.Popen(
        [*command, *ARGS, "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,  # its own process group, as a shell gives a foreground job
    )


def _wait_for(out: Path, pattern: str) -> list[Path]:
    deadline = time.monotonic() + START_WAIT_S
    while time.monotonic() < deadline:
        found = sorted((out / "episodes").glob(pattern)) if (out / "episodes").is_dir() else []
        if found:
            return found
        time.sleep(0.02)
    raise AssertionError(f"no {pattern} in {out / 'episodes'} after {START_WAIT_S} s")


def _group_gone(pgid: int, wait_s: float = 5.0) -> bool:
    deadline = time.monotonic() + wait_s
    while time.monotonic() < deadline:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.05)
    return False


def _leftovers(out: Path) -> list[str]:
    """Temp files, markers and final files: nothing of these may stay after a stop."""
    hidden = [p.name for p in out.rglob(".*")]
    return hidden + [name for name in FINAL if (out / name).exists()]


def test_episodes_are_kept_with_their_config_hash(reference):
    files = sorted(p.name for p in (reference / "episodes").iterdir())
    assert files == [f"frontal_approach__dwa__{seed}.json" for seed in range(3)]
    data = json.loads((reference / "episodes" / files[0]).read_text())
    assert len(data["config_hash"]) == 16
    assert data["result"]["row"]["seed"] == 0 and data["result"]["trajectory"]["robot"]
    assert _leftovers(reference) == list(FINAL)  # only the final files, no temp file


def test_resume_after_lost_episodes_gives_identical_results(reference, tmp_path):
    out = tmp_path / "bench"
    shutil.copytree(reference, out)
    for seed in (0, 2):
        (out / "episodes" / f"frontal_approach__dwa__{seed}.json").unlink()
    run_bench(CONFIG.model_copy(update={"jobs": 1}), out, resume=True)
    for name in ("results.json", "episodes.csv"):
        assert (out / name).read_bytes() == (reference / name).read_bytes(), name
    assert json.loads((out / "timing.json").read_text())["resumed"] == 1


def test_resume_over_another_configuration_is_one_line(reference, tmp_path):
    from typer.testing import CliRunner

    from vlm_social_nav.cli import app

    out = tmp_path / "bench"
    shutil.copytree(reference, out)
    path = out / "episodes" / "frontal_approach__dwa__1.json"
    data = json.loads(path.read_text())
    data["config_hash"] = "0" * 16
    path.write_text(json.dumps(data))
    result = CliRunner().invoke(app, [*ARGS, "--out", str(out), "--resume"])
    assert result.exit_code == 2
    assert result.output.count("\n") == 1
    assert "another configuration (e.g. frontal_approach__dwa__1.json)" in result.output
    assert not (out / "results.json").exists()  # removed: the run did not complete


@pytest.mark.parametrize(
    ("name", "to_group", "code"), [("SIGINT", True, 130), ("SIGTERM", False, 143)]
)
def test_a_signal_stops_the_bench_and_resume_finishes_it(reference, tmp_path, name, to_group, code):
    out = tmp_path / "bench"
    bench = _start(out)
    _wait_for(out, "*.json")
    time.sleep(0.5)  # the progress line follows the episode's file
    sent = time.monotonic()
    if to_group:  # Ctrl-C in a terminal reaches the whole foreground process group
        os.killpg(bench.pid, getattr(signal, name))
    else:  # `kill PID`
        bench.send_signal(getattr(signal, name))
    stdout, stderr = bench.communicate(timeout=60)
    took = time.monotonic() - sent
    assert bench.returncode == code, stderr
    assert took <= STOP_S + MARGIN_S, f"{took:.2f} s"
    assert _group_gone(bench.pid), "a worker process outlived the bench"
    assert stderr.count("\n") == 1 and "Traceback" not in stderr
    assert f"interrupted ({name}): " in stderr and " of 3 episodes finished" in stderr
    assert stderr.rstrip().endswith(f"--out {out} --resume")
    assert "bench 1/3 " in stdout  # plain progress lines: stdout is not a terminal
    assert _leftovers(out) == []
    kept = len(list((out / "episodes").glob("*.json")))
    assert f": {kept} of 3 episodes finished" in stderr

    run_bench(CONFIG, out, resume=True)
    assert (out / "results.json").read_bytes() == (reference / "results.json").read_bytes()


def test_a_killed_worker_is_one_line_naming_its_episode(tmp_path):
    out = tmp_path / "bench"
    bench = _start(out)
    marker = _wait_for(out, ".*.running")[0]
    pid = int(marker.read_text())
    seed = marker.name.removesuffix(".running").rsplit("__", 1)[1]
    os.kill(pid, signal.SIGKILL)
    _, stderr = bench.communicate(timeout=60)
    assert bench.returncode == 2
    assert stderr.count("\n") == 1 and "Traceback" not in stderr
    assert f"a worker process died while running frontal_approach / dwa / seed {seed}" in stderr
    assert "--resume" in stderr
    assert _group_gone(bench.pid)
    assert _leftovers(out) == []


def test_plain_progress_lines_when_not_a_terminal(capsys):
    from vlm_social_nav.cli.eval import _Progress

    result = {"row": {"scenario": "s", "policy": "p", "seed": 0, "outcome": "success"}}
    with _Progress("bench", plain=True) as progress:
        for done in range(1, 251):  # 250 episodes: one line per 2, at most 100 + the last
            progress(done, 250, result)
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 125
    assert lines[0].startswith("bench 2/250 ") and lines[-1].startswith("bench 250/250 ")
    assert lines[-1].endswith("s p seed 0: success")


def test_a_resumed_sweep_gives_identical_results(tmp_path):
    from vlm_social_nav.eval.sweep import SweepConfig, run_sweep

    config = SweepConfig(
        scenarios=("frontal_gesture",), latencies=(0.0, 2.0), wrong_rates=(0.0,), runs=1, jobs=1
    )
    full, resumed = tmp_path / "full", tmp_path / "resumed"
    run_sweep(config, full)
    names = sorted(p.name for p in (full / "episodes").iterdir())
    assert names == [
        "latency_0__wrong_0__frontal_gesture__vlm_social_nav__0.json",
        "latency_2__wrong_0__frontal_gesture__vlm_social_nav__0.json",
    ]
    shutil.copytree(full, resumed)
    (resumed / "episodes" / names[1]).unlink()
    run_sweep(config, resumed, resume=True)
    for name in ("sweep.json", "sweep.csv"):
        assert (resumed / name).read_bytes() == (full / name).read_bytes(), name
    assert json.loads((resumed / "sweep_timing.json").read_text())["resumed"] == 1


def test_workers_of_a_killed_bench_exit_instead_of_running_on(tmp_path):
    # SIGKILL to the bench process alone (as a time-out that ends only the direct child does):
    # its pool workers are re-parented and must exit by themselves, not run the rest
    out = tmp_path / "bench"
    bench = _start(out)
    marker = _wait_for(out, ".*.running")[0]
    worker = int(marker.read_text())
    os.kill(bench.pid, signal.SIGKILL)
    bench.communicate(timeout=60)
    deadline = time.monotonic() + episodes.ORPHAN_CHECK_S + 5.0
    while time.monotonic() < deadline:
        stat = Path(f"/proc/{worker}/stat")
        if not stat.exists() or stat.read_text().rsplit(")", 1)[1].split()[0] == "Z":
            break  # gone, or a zombie waiting for init to reap it
        time.sleep(0.05)
    else:
        os.killpg(bench.pid, signal.SIGKILL)
        raise AssertionError(f"worker {worker} still runs after its bench was killed")
    assert _group_gone(bench.pid)
