"""`make run` installs only the core (no torch, transformers, ultralytics): the benchmark's
whole path (three policies, the simulator, the report) must run without them."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

BLOCK_HEAVY = """
import importlib.abc
import sys

HEAVY = {"torch", "torchvision", "transformers", "ultralytics"}


class Absent(importlib.abc.MetaPathFinder):  # as if these packages were not installed
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in HEAVY:
            raise ModuleNotFoundError(f"No module named {name!r}")
        return None


sys.meta_path.insert(0, Absent())
from vlm_social_nav.cli import main
sys.argv = ["vsn", *sys.argv[1:]]
main()
"""


def test_bench_runs_without_torch_transformers_or_ultralytics(tmp_path: Path) -> None:
    out = tmp_path / "bench"
    args = ["bench", "--out", str(out), "--scenarios", "frontal_gesture", "--runs", "1"]
    args += ["--jobs", "1", "--no-video", "--no-print"]
    done = subprocess.run(
        [sys.executable, "-c", BLOCK_HEAVY, *args], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr[-3000:]
    results = json.loads((out / "results.json").read_text())
    cell = results["scenarios"]["frontal_gesture"]
    # the default bench's four, the student's numpy inference included
    assert set(cell) == {"dwa", "bc", "vlm_social_nav", "vlm_social_nav_student"}
    assert all(cell[p]["n"] == 1 for p in cell)
