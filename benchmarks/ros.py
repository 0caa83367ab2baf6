"""Cost of the ROS node's per-message and per-tick work, without ROS in the loop.

Times the conversions each callback does (a 360-beam LaserScan, a VLP-16-sized PointCloud2
flattened to a scan, a 640x480 camera frame decoded when the VLM asks for it) and one control
tick of `PolicyAdapter` driving the `vlm_social_nav` policy (default planner, a person in
view, a VLM answering at once on the advisor's worker thread) including the marker lines.
Messages are `rosbags` ROS 2 dataclasses, read by attribute exactly as rospy/rclpy messages.
Prints one JSON object (median and p90 in milliseconds, and the machine).

    .venv/bin/python benchmarks/ros.py [--repeat 200]
"""

from __future__ import annotations

import argparse
import json
import struct
import time
from collections.abc import Callable
from types import SimpleNamespace

import numpy as np

from vlm_social_nav.data import messages
from vlm_social_nav.data.clouds import cloud_msg_to_scan
from vlm_social_nav.machine import cpu_model
from vlm_social_nav.perception.base import register_detector
from vlm_social_nav.policies.base import make_policy
from vlm_social_nav.ros.adapter import PolicyAdapter
from vlm_social_nav.ros.params import RosNodeConfig
from vlm_social_nav.types import Detection, Observation, RobotState
from vlm_social_nav.vlm.base import VLMReply, VLMRequest, register_backend


def timed(fn: Callable[[], object], repeat: int) -> dict[str, float]:
    fn()  # warm-up
    ms = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        ms.append((time.perf_counter() - start) * 1e3)
    return {"ms_p50": float(np.median(ms)), "ms_p90": float(np.percentile(ms, 90))}


class Instant:
    name = "instant"

    def query(self, request: VLMRequest) -> VLMReply:
        return VLMReply(text="Move right with slow down", latency_s=0.0)


class OnePerson:
    def detect(self, obs: Observation) -> list[Detection]:
        return [Detection("person", (100.0, 40.0, 160.0, 190.0), 0.9)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=200, help="timed repetitions")
    args = parser.parse_args()
    rng = np.random.default_rng(0)

    scan_msg = SimpleNamespace(
        ranges=rng.uniform(0.2, 8.0, 360).astype(np.float32), angle_min=-np.pi,
        angle_increment=2 * np.pi / 360, range_min=0.1, range_max=10.0,
    )  # fmt: skip
    n = 16 * 1800  # a VLP-16 at 10 Hz: 16 rings x 1800 points
    xyz = rng.uniform(-10, 10, (n, 3)).astype(np.float32)
    fields = [SimpleNamespace(name=c, offset=4 * i, datatype=7) for i, c in enumerate("xyz")]
    cloud_msg = SimpleNamespace(
        fields=fields, is_bigendian=False, point_step=16, row_step=16 * n, height=1, width=n,
        data=b"".join(struct.pack("<ffff", *p, 0.0) for p in xyz.tolist()),
    )  # fmt: skip
    image_msg = SimpleNamespace(
        height=480, width=640, encoding="bgr8", step=640 * 3,
        data=rng.integers(0, 256, 480 * 640 * 3, dtype=np.uint8).tobytes(),
    )  # fmt: skip

    register_backend("bench_instant")(lambda arg="", **options: Instant())
    register_detector("bench_one_person")(lambda **options: OnePerson())
    config = RosNodeConfig(vlm="bench_instant", detector="bench_one_person")
    policy = make_policy(config.policy, **config.policy_options())
    adapter = PolicyAdapter(policy, config)
    scan = messages.scan_from_msg(scan_msg)
    adapter.on_goal((6.0, 0.0))
    clock = {"t": 0.0}

    def tick() -> None:
        clock["t"] += 0.1
        adapter.on_scan(scan, clock["t"])
        adapter.on_odom(RobotState(0.0, 0.0, 0.0, v=0.3), clock["t"])
        adapter.tick(clock["t"])

    results = {
        "scan_from_msg_360": timed(lambda: messages.scan_from_msg(scan_msg), args.repeat),
        "cloud_to_scan_28800": timed(
            lambda: cloud_msg_to_scan(cloud_msg),
            max(10, args.repeat // 10),
        ),
        "image_from_msg_640x480_bgr8": timed(
            lambda: messages.image_from_msg(image_msg), max(10, args.repeat // 4)
        ),
        "adapter_tick_vlm_social_nav": timed(tick, args.repeat),
    }
    policy.close()
    print(
        json.dumps(
            {
                "benchmark": "ros",
                "machine": cpu_model(),
                "repeat": args.repeat,
                "planner": {
                    "v_samples": config.planner.v_samples,
                    "w_samples": config.planner.w_samples,
                    "horizon_s": config.planner.horizon,
                },
                "results": results,
                "advice_active": bool(adapter.last and adapter.last.advice.get("active")),
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
