"""Executors (eval/executors.py): the local one and Ray give the bench the same results, byte
for byte; a Ray address that does not answer is one line and exit code 2."""

from __future__ import annotations

import importlib.util
import json
import math
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from vlm_social_nav.eval import executors
from vlm_social_nav.eval.suite import BenchConfig, make_tasks, run_tasks
from vlm_social_nav.io import InputError

# the small bench of the Ray test: 2 scenarios x 2 policies x 2 seeds = 8 episodes
SMALL = {
    "scenarios": ("frontal_approach", "frontal_gesture"),
    "policies": ("dwa", "vlm_social_nav"),
    "runs": 2,
    "video": False,
}
RAY_BENCH_TIMEOUT_S = 480  # [s] the Ray bench with its head's start and shutdown, loaded machine


def _free_port() -> int:
    """A TCP port nothing listens on (bound, then released)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_split_address():
    assert executors.split_address("10.0.0.5:6379") == ("10.0.0.5", 6379)
    assert executors.split_address("ray://head.lan:10001") == ("head.lan", 10001)
    assert executors.split_address("[::1]:6379") == ("::1", 6379)
    for bad in ("head", "head:", ":6379", "head:port", "head:70000"):
        with pytest.raises(InputError, match="expected HOST:PORT"):
            executors.split_address(bad)


def test_registry_names_the_executors():
    assert executors.EXECUTORS.names() == ["local", "ray"]
    with pytest.raises(InputError, match="unknown executor 'dask'"):
        executors.make_executor("dask", jobs=1)
    with pytest.raises(InputError, match="local executor takes no address"):
        executors.make_executor("local", jobs=1, address="127.0.0.1:6379")


def test_local_executor_yields_every_index_once():
    tasks = [4.0, 9.0, 16.0, 25.0]
    for jobs in (1, 2):
        out = dict(executors.make_executor("local", jobs=jobs).run(math.sqrt, tasks))
        assert out == {0: 2.0, 1: 3.0, 2: 4.0, 3: 5.0}


def test_local_jobs_1_and_2_give_the_same_episodes():
    config = BenchConfig(scenarios=("frontal_approach",), policies=("dwa",), runs=2, video=False)
    tasks = make_tasks(config, Path("unused"))
    calls: list[tuple[int, int]] = []
    one = run_tasks(tasks, 1, lambda done, total, _: calls.append((done, total)))
    two = run_tasks(tasks, 2)
    assert calls == [(1, 2), (2, 2)]  # once per finished task
    assert [r["row"]["seed"] for r in one] == [0, 1]  # task order
    # as JSON text: every float exactly, and NaN (a metric that does not apply) equal to NaN
    for key in ("row", "trajectory"):
        assert [json.dumps(r[key]) for r in one] == [json.dumps(r[key]) for r in two]


def test_ray_missing_is_one_line(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    with pytest.raises(InputError, match=r"pip install -e '\.\[ray\]'"):
        executors.import_ray()


def test_unreachable_ray_address_is_one_line_and_exit_2(tmp_path):
    from typer.testing import CliRunner

    from vlm_social_nav.cli import app

    address = f"127.0.0.1:{_free_port()}"
    out = tmp_path / "out"
    for command in ("bench", "sweep"):
        done = CliRunner().invoke(
            app, [command, "--out", str(out), "--executor", "ray", "--ray-address", address]
        )
        assert done.exit_code == 2
        lines = done.output.strip().splitlines()
        assert len(lines) == 1 and address in lines[0] and "no Ray head reachable" in lines[0]
        assert not out.exists()  # nothing written, not even the folder
    done = CliRunner().invoke(app, ["bench", "--out", str(out), "--ray-address", address])
    assert done.exit_code == 2 and "needs --executor ray" in done.output


@pytest.mark.slow
def test_ray_bench_is_byte_identical_to_local(tmp_path):
    """`vsn bench --executor ray` on a Ray head it starts on 127.0.0.1 (in a subprocess, so a
    hang is bounded by the timeout and ends with the process, whose Ray daemons share its fate)
    writes the results.json and episodes.csv of the local executor."""
    if importlib.util.find_spec("ray") is None:  # not imported here: the next test sets its env
        pytest.skip("the ray extra is not installed")
    args = ["--scenarios", ",".join(SMALL["scenarios"]), "--policies", ",".join(SMALL["policies"])]

    def bench(out: Path, executor: str) -> None:
        # the same command but for --out and --executor (results.json records the command,
        # without the options that only change how episodes run)
        done = subprocess.run(
            [
                *(sys.executable, "-c", "from vlm_social_nav.cli import main; main()", "bench"),
                *("--out", str(out), "--runs", "2", "--jobs", "2", "--no-video", "--no-print"),
                *(*args, "--executor", executor),
            ],
            capture_output=True,
            text=True,
            timeout=RAY_BENCH_TIMEOUT_S,
            env={**os.environ, "RAY_USAGE_STATS_ENABLED": "0"},
        )
        assert done.returncode == 0, done.stderr[-3000:]
        assert "Traceback" not in done.stderr

    local, ray_out = tmp_path / "local", tmp_path / "ray"
    bench(local, "local")
    bench(ray_out, "ray")
    for name in ("results.json", "episodes.csv"):
        assert (ray_out / name).read_bytes() == (local / name).read_bytes(), name


@pytest.mark.slow
def test_ray_local_head_listens_on_loopback_and_shuts_down():
    if importlib.util.find_spec("ray") is None:
        pytest.skip("the ray extra is not installed")
    ray = executors.import_ray(local_head=True)  # RAY_LOCAL_ENV set before Ray's first import
    if ray.is_initialized():
        pytest.skip("a Ray session is already open in this process")
    run = executors.RayExecutor(jobs=1).run(math.sqrt, [4.0, 9.0])
    first = next(run)
    gcs = ray.get_runtime_context().gcs_address  # the head Ray started for this run
    rest = list(run)
    assert dict([first, *rest]) == {0: 2.0, 1: 3.0}
    if os.environ.get("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0") == "0":
        assert gcs.startswith("127.0.0.1:"), gcs
    assert not ray.is_initialized()


def test_ray_local_head_runs_its_workers_at_the_drivers_priority():
    """A local head's workers run at this process's niceness, as the local executor's spawned
    processes do: Ray's default (`worker_niceness` 15) would renice them by +15 (capped at
    19), which on a shared machine slowed every episode against the local executor's."""
    if importlib.util.find_spec("ray") is None:
        pytest.skip("the ray extra is not installed")
    ray = executors.import_ray(local_head=True)
    if ray.is_initialized():
        pytest.skip("a Ray session is already open in this process")
    driver = os.nice(0)  # os.nice(0) changes nothing and returns the niceness
    if driver >= 19:
        pytest.skip("this process already runs at the lowest priority: nothing to tell apart")
    workers = dict(executors.RayExecutor(jobs=1).run(os.nice, [0, 0]))
    assert workers == {0: driver, 1: driver}
