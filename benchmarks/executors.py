"""Wall time of `vsn bench` with the Ray executor against the local one, in the same run.

Goal: Ray within 1.3x of the local executor's wall time on the project's 2-core machine (a
local Ray head started for the run, its start and shutdown counted). Both write results.json;
the script also says whether the two are byte-identical. Prints one JSON object.
Rounds alternate the order (local first, then Ray first, ...) so that a load that changes
during the run, as on a shared machine, does not favour one; the ratio is of the medians.
Usage: python benchmarks/executors.py [--runs N] [--no-video] [--scenarios A,B] [--jobs N]
                                      [--rounds N]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

from vlm_social_nav.eval.suite import RENDER_ENV, SCENARIOS, BenchConfig, run_bench

GOAL_RATIO = 1.3  # Ray's wall time over the local executor's


def timed_bench(config: BenchConfig, out: Path) -> float:
    """Wall time [s] of one bench into `out`, the executor's start and shutdown included."""
    tick = time.perf_counter()
    run_bench(config, out)
    return time.perf_counter() - tick


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=21, help="seeds per cell (default bench 21)")
    parser.add_argument("--no-video", action="store_true", help="skip the 4 videos")
    parser.add_argument("--scenarios", default=",".join(SCENARIOS), help="comma-separated")
    parser.add_argument("--jobs", type=int, default=0, help="workers; 0 = one per CPU core")
    parser.add_argument("--rounds", type=int, default=1, help="pairs of benches, order alternated")
    args = parser.parse_args()
    for key, value in RENDER_ENV.items():
        os.environ.setdefault(key, value)
    jobs = args.jobs or os.cpu_count() or 1
    base = {
        "scenarios": tuple(args.scenarios.split(",")),
        "runs": args.runs,
        "video": not args.no_video,
        "jobs": jobs,
    }
    walls: dict[str, list[float]] = {"local": [], "ray": []}
    same = True
    with tempfile.TemporaryDirectory(prefix="vsn-executors-") as tmp:
        for k in range(args.rounds):
            order = ("local", "ray") if k % 2 == 0 else ("ray", "local")
            for executor in order:
                out = Path(tmp) / f"{executor}{k}"
                walls[executor].append(timed_bench(BenchConfig(**base, executor=executor), out))
            results = [(Path(tmp) / f"{e}{k}" / "results.json").read_bytes() for e in order]
            same = same and results[0] == results[1]
        episodes = json.loads((Path(tmp) / "local0" / "timing.json").read_text())["episodes"]
    local, ray = statistics.median(walls["local"]), statistics.median(walls["ray"])
    ratio = ray / local
    print(
        json.dumps(
            {
                "benchmark": "vsn bench: ray executor vs local",
                "scenarios": list(base["scenarios"]),
                "runs": args.runs,
                "video": base["video"],
                "episodes": episodes,
                "jobs": jobs,
                "rounds": args.rounds,
                "local_wall_s": [round(w, 1) for w in walls["local"]],
                "ray_wall_s": [round(w, 1) for w in walls["ray"]],
                "ratio": round(ratio, 3),
                "goal_ratio": GOAL_RATIO,
                "met": ratio <= GOAL_RATIO,
                "results_identical": same,
                "cpu_count": os.cpu_count(),
                "load_avg_1min": round(os.getloadavg()[0], 2),
                "machine": platform.machine(),
            }
        )
    )


if __name__ == "__main__":
    main()
