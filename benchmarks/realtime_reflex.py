"""The fast layer on the real clock: the `vlm_social_nav` policy in thread mode against an
OpenAI-compatible server on 127.0.0.1 that answers after `--latency` seconds (issue 11, item 5).

The server is a plain `http.server` in this process (the `openai:` backend speaks HTTP to it,
exactly as to vLLM or Ollama). Ticks run at `--rate` Hz of wall time for `--seconds`: a person
is always in view, and a stop gesture shows for 2 s in every 5 s, so queries are always in
flight and gestures keep pre-empting them. Per tick it times the advisor's `observe()` (the
control tick's social part, which must never wait for the VLM) and the whole `act()` (with the
DWA plan); per gesture, the ticks from the gesture's first tick to the first tick whose advice
is the gesture reflex (0: in the same tick). Prints one JSON object; targets: advisor tick
p99 < 1 ms, reflex within one tick.

    .venv/bin/python benchmarks/realtime_reflex.py [--seconds 20] [--latency 3.0] [--rate 10]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

import numpy as np

from vlm_social_nav.machine import cpu_model
from vlm_social_nav.policies.base import make_policy
from vlm_social_nav.types import Detection, Observation, RobotState

PERSON = Detection("person", (100, 20, 160, 200), score=0.9)
GESTURE = Detection("gesture", (130, 30, 150, 60), score=0.9)
ANSWER = "Move right with slow down"


def slow_server(latency_s: float, stop: threading.Event) -> ThreadingHTTPServer:
    """An OpenAI-compatible chat completions endpoint on 127.0.0.1 answering after latency_s."""
    body = json.dumps(
        {
            "id": "bench",
            "object": "chat.completion",
            "choices": [{"index": 0, "message": {"role": "assistant", "content": ANSWER}}],
        }
    ).encode()

    class Handler(BaseHTTPRequestHandler):
        def log_message(self, *args: Any) -> None:
            pass

        def do_POST(self) -> None:
            self.rfile.read(int(self.headers.get("Content-Length", 0)))
            if stop.wait(latency_s):
                return
            self.send_response(200)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

    server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    server.daemon_threads = True
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server


class Truth:
    """Observation.truth: this tick's boxes."""

    def __init__(self, boxes: list[Detection]) -> None:
        self.boxes = boxes

    def from_projection(self) -> list[Detection]:
        return list(self.boxes)

    def from_segmentation(self) -> list[Detection]:
        return list(self.boxes)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="run time [s]")
    parser.add_argument("--latency", type=float, default=3.0, help="the server's latency [s]")
    parser.add_argument("--rate", type=float, default=10.0, help="control rate [Hz]")
    args = parser.parse_args()

    stop = threading.Event()
    server = slow_server(args.latency, stop)
    url = f"http://127.0.0.1:{server.server_address[1]}/v1"
    policy = make_policy(
        "vlm_social_nav",
        vlm="openai:bench",
        vlm_options={"base_url": url, "timeout_s": args.latency + 5.0},
        mode="thread",
        reflexes=True,
        tracker=None,
    )
    observe_ns: list[int] = []
    advisor_observe = policy.advisor.observe

    def timed_observe(*a: Any, **k: Any) -> Any:
        start = time.perf_counter_ns()
        result = advisor_observe(*a, **k)
        observe_ns.append(time.perf_counter_ns() - start)
        return result

    policy.advisor.observe = timed_observe  # type: ignore[method-assign]
    frame = np.random.default_rng(0).integers(0, 256, (240, 320, 3), dtype=np.uint8)
    state = RobotState(0.0, 0.0, 0.0, 0.5, 0.0)
    period = 1.0 / args.rate
    act_ns: list[int] = []
    reactions: list[int] = []  # ticks from a gesture's onset to its reflex
    onset: int | None = None  # the tick the gesture showing now appeared, until its reflex
    was_shown = False
    start = time.monotonic()
    tick = 0
    while (now := time.monotonic() - start) < args.seconds:
        shown = (now % 5.0) >= 3.0  # 2 s of gesture in every 5 s
        if shown and not was_shown:
            onset = tick
        was_shown = shown
        boxes = [PERSON, GESTURE] if shown else [PERSON]
        obs = Observation(
            t=now, state=state, goal=(10.0, 0.0), render=lambda: frame, truth=Truth(boxes)
        )
        t0 = time.perf_counter_ns()
        policy.act(obs)
        act_ns.append(time.perf_counter_ns() - t0)
        advice = policy.step_info().advice
        if onset is not None and advice is not None and advice.source == "reflex:gesture":
            reactions.append(tick - onset)
            onset = None
        tick += 1
        time.sleep(max(0.0, start + tick * period - time.monotonic()))
    stats = policy.stats()
    policy.close()
    stop.set()
    server.shutdown()
    server.server_close()

    us = np.asarray(observe_ns) / 1e3
    act_ms = np.asarray(act_ns) / 1e6
    p99_us = float(np.percentile(us, 99))
    print(
        json.dumps(
            {
                "benchmark": "vlm_social_nav policy, thread mode, OpenAI-compatible server",
                "server_latency_s": args.latency,
                "rate_hz": args.rate,
                "seconds": args.seconds,
                "ticks": int(us.size),
                "queries": stats["queries"],
                "answered": stats["answered"],
                "superseded": stats.get("superseded"),
                "advisor_tick_p50_us": round(float(np.percentile(us, 50)), 2),
                "advisor_tick_p99_us": round(p99_us, 2),
                "advisor_tick_max_us": round(float(us.max()), 2),
                "act_p50_ms": round(float(np.percentile(act_ms, 50)), 3),
                "act_p99_ms": round(float(np.percentile(act_ms, 99)), 3),
                "gestures": len(reactions),
                "reflex_ticks_after_onset": sorted(set(reactions)),
                "target_advisor_p99_us": 1000.0,
                "meets_targets": p99_us < 1000.0 and bool(reactions) and max(reactions) <= 1,
                "machine": f"{cpu_model()}, {os.cpu_count()} cores, "
                f"Python {platform.python_version()}",
            }
        )
    )


if __name__ == "__main__":
    main()
