"""The benchmark scripts run and print one JSON object (their numbers are not judged here)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"


@pytest.mark.parametrize(
    ("script", "args", "key"),
    [
        ("advisor.py", ["--seconds", "0.5", "--latency", "0.2"], "tick_p99_us"),
        ("clouds.py", ["--sizes", "5000", "--poses", "1", "--plans", "2"], "sizes"),
        ("planner.py", ["--runs", "1", "--states", "1", "--repeats", "1"], "default_360_points"),
        ("ros.py", ["--repeat", "2", "--ticks", "2"], "results"),
        ("sim.py", ["--steps", "10", "--frames", "2"], "world_step_ms_p50"),
        ("student.py", ["--queries", "5"], "median_ms"),
    ],
)
def test_benchmark_prints_one_json_object(script: str, args: list[str], key: str) -> None:
    done = subprocess.run(
        [sys.executable, str(BENCHMARKS / script), *args],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    result = json.loads(done.stdout)
    assert key in result
    assert result.get("machine")
