"""Control-tick latency of `SocialAdvisor.observe()` with a 3 s VLM, in thread mode.

The VLM is `FaultyVLM` sleeping `--latency` seconds around an instant scripted answer, so the
advisor always has a query in flight or a fresh answer to collect. Ticks run back to back
(with `--tick-sleep` between them) on the real clock for `--seconds`; every tick, including
those that start a query (prompt, thread start) or collect one, is timed. Prints one JSON
object; the target is p99 < 1 ms for the advisor call itself.

    .venv/bin/python benchmarks/advisor.py [--seconds 12] [--latency 3.0] [--log]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time

import numpy as np

from vlm_social_nav.machine import cpu_model
from vlm_social_nav.social.advisor import AdvisorConfig, SocialAdvisor
from vlm_social_nav.types import Detection, Observation, RobotState
from vlm_social_nav.vlm.base import VLMReply, VLMRequest
from vlm_social_nav.vlm.faults import FaultyVLM


class Instant:
    name = "instant"

    def query(self, request: VLMRequest) -> VLMReply:
        return VLMReply(text="Move right with slow down", latency_s=0.0)


def machine() -> str:
    return f"{cpu_model()}, {os.cpu_count()} cores, Python {platform.python_version()}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=12.0, help="run time [s]")
    parser.add_argument("--latency", type=float, default=3.0, help="VLM latency [s]")
    parser.add_argument("--tick-sleep", type=float, default=0.001, help="pause between ticks [s]")
    parser.add_argument("--log", action="store_true", help="also write the JSONL query log")
    args = parser.parse_args()

    frame = np.random.default_rng(0).integers(0, 256, (240, 320, 3), dtype=np.uint8)
    person = [Detection("person", (100, 20, 160, 200), score=0.9)]
    log_dir = tempfile.mkdtemp(prefix="vsn-bench-advisor-")
    config = AdvisorConfig(log_path=os.path.join(log_dir, "q.jsonl") if args.log else None)
    advisor = SocialAdvisor(FaultyVLM(Instant(), latency_s=args.latency), config, mode="thread")

    durations_ns: list[int] = []
    query_ticks_ns: list[int] = []
    t0 = time.monotonic()
    while (now := time.monotonic() - t0) < args.seconds:
        obs = Observation(
            t=now, state=RobotState(0.0, 0.0, 0.0, 0.3, 0.0), goal=(5.0, 0.0), render=lambda: frame
        )
        start = time.perf_counter_ns()
        advisor.observe(obs, person, obs.state)
        elapsed = time.perf_counter_ns() - start
        durations_ns.append(elapsed)
        events = advisor.drain_events()
        if any(e.event in ("query_started", "query_answered") for e in events):
            query_ticks_ns.append(elapsed)
        time.sleep(args.tick_sleep)
    stats = advisor.stats()
    advisor.close()

    us = np.asarray(durations_ns) / 1e3
    q_us = np.asarray(query_ticks_ns) / 1e3 if query_ticks_ns else np.zeros(1)
    p99_us = float(np.percentile(us, 99))
    print(
        json.dumps(
            {
                "benchmark": "advisor.observe",
                "mode": "thread",
                "vlm_latency_s": args.latency,
                "query_log": args.log,
                "seconds": args.seconds,
                "ticks": int(us.size),
                "queries": stats["queries"],
                "answered": stats["answered"],
                "active_fraction": round(stats["active_fraction"], 3),
                "tick_p50_us": round(float(np.percentile(us, 50)), 2),
                "tick_p99_us": round(p99_us, 2),
                "tick_max_us": round(float(us.max()), 2),
                "query_tick_count": len(query_ticks_ns),
                "query_tick_p50_us": round(float(np.percentile(q_us, 50)), 2),
                "query_tick_max_us": round(float(q_us.max()), 2),
                "target_p99_us": 1000.0,
                "meets_target": p99_us < 1000.0,
                "machine": machine(),
            }
        )
    )


if __name__ == "__main__":
    main()
