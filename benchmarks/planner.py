"""Benchmark of the DWA planner; prints one JSON object (same as `vsn bench-planner`).

    python benchmarks/planner.py [--textbook PATH/TO/dynamic_window_approach.py] [--runs 3]

(a) median / p90 ms per plan() for the default config against a 360-beam lidar scan;
(b) the textbook problem of PythonRobotics' dynamic_window_approach.py, ours against the
textbook's pure-Python loop (our rendition, and the original file when --textbook is given),
time per candidate trajectory; plus brute force vs cKDTree vs distance grid.
"""

from __future__ import annotations

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import argparse  # noqa: E402
import json  # noqa: E402

from vlm_social_nav.planner.bench import run_benchmark  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--textbook", help="local copy of dynamic_window_approach.py")
    parser.add_argument("--runs", type=int, default=3, help="demo-room runs for (a)")
    parser.add_argument("--states", type=int, default=30, help="textbook states for (b)")
    parser.add_argument("--repeats", type=int, default=20, help="repeats of ours in (b)")
    args = parser.parse_args()
    try:
        result = run_benchmark(args.textbook, args.runs, args.states, args.repeats)
    except ValueError as exc:
        parser.exit(2, f"error: {exc}\n")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
