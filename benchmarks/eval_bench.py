"""Speed of the default Table I benchmark (`vsn bench`): 4 scenarios x 3 methods x 21 runs.

Goal: under 120 s wall on the project's 2-core machine. Prints one JSON object.
Usage: python benchmarks/eval_bench.py [--no-video] [--runs N]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

from vlm_social_nav.eval.suite import RENDER_ENV, BenchConfig, run_bench


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--no-video", action="store_true", help="skip the 4 videos")
    parser.add_argument("--runs", type=int, default=21, help="seeds per cell")
    args = parser.parse_args()
    for key, value in RENDER_ENV.items():
        os.environ.setdefault(key, value)
    config = BenchConfig(runs=args.runs, video=not args.no_video)
    with tempfile.TemporaryDirectory(prefix="vsn-bench-") as out:
        tick = time.perf_counter()
        run_bench(config, out)
        wall = time.perf_counter() - tick
        with open(os.path.join(out, "timing.json")) as f:
            timing = json.load(f)
    print(
        json.dumps(
            {
                "benchmark": "vsn bench (defaults)",
                "wall_s": round(wall, 1),
                "goal_s": 120,
                "met": wall < 120,
                "episodes": timing["episodes"],
                "videos": timing["videos"],
                "jobs": timing["jobs"],
                "cpu_count": os.cpu_count(),
            }
        )
    )


if __name__ == "__main__":
    main()
