"""One side of the control-tick benchmark (benchmarks/ros.py starts both, per middleware).

    python benchmarks/ros_tick.py controller ros1|ros2 [--ticks N]
    python benchmarks/ros_tick.py robot ros1|ros2 [--ticks N]       (prints one JSON line)

The robot publishes, per tick, an odometry message, a 360-beam LaserScan and a 320x240 rgb8
Image, and waits for the cmd_vel the controller answers; it times each tick from its first
publish to the cmd_vel's arrival. The controller is what the nodes run: the shared callbacks'
conversions (`data.messages`: scan_from_msg, state_from_odom, image_decoder) into a
`PolicyAdapter`, then, once the three messages of a tick are in, `adapter.tick(now)` (the
vlm_social_nav policy: the oracle VLM, the ground_truth detector with no truth relayed, so
no detections and no VLM query; the default planner) and the publishes of the node's timer:
cmd_vel (`fill_twist`) and the advice JSON. It ticks on arrival instead of on a timer, so the
timer's phase (up to a period at rate_hz) is not in the number. Robot and controller are two
processes: rospy over TCPROS on 127.0.0.1 with a roscore, or rclpy over Fast DDS with
localhost discovery.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from typing import Any

import numpy as np

from vlm_social_nav.data import messages
from vlm_social_nav.types import LaserScan, RobotState

TOPICS = {"scan": "/bench/scan", "odom": "/bench/odom", "image": "/bench/image",
          "cmd_vel": "/bench/cmd_vel", "advice": "/bench/advice"}  # fmt: skip
CONNECT_S = 60.0  # bound on discovery / connection [s]
REPLY_S = 10.0  # bound on one tick's answer [s]
WARMUP = 10  # ticks not timed (first plans, connections settling)


class Middleware:
    """The few calls both sides need, over rospy or rclpy."""

    def __init__(self, kind: str, name: str) -> None:
        self.kind = kind
        if kind == "ros1":
            from vlm_social_nav.ros.ros1_node import import_rospy

            self.rospy = import_rospy()
            self.rospy.init_node(name, disable_signals=True)
        else:
            import rclpy
            from rclpy.executors import SingleThreadedExecutor
            from rclpy.node import Node

            rclpy.init()
            self.rclpy = rclpy
            self.node = Node(name)
            self.executor = SingleThreadedExecutor()
            self.executor.add_node(self.node)
            self.spinner = threading.Thread(target=self.executor.spin, daemon=True)
            self.spinner.start()
        from geometry_msgs.msg import Twist
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import Image
        from sensor_msgs.msg import LaserScan as ScanMsg
        from std_msgs.msg import String

        self.types = {"scan": ScanMsg, "odom": Odometry, "image": Image, "cmd_vel": Twist,
                      "advice": String}  # fmt: skip

    def publisher(self, kind: str) -> Any:
        if self.kind == "ros1":
            return self.rospy.Publisher(TOPICS[kind], self.types[kind], queue_size=10)
        return self.node.create_publisher(self.types[kind], TOPICS[kind], 10)

    def subscribe(self, kind: str, callback: Any) -> None:
        if self.kind == "ros1":
            self.rospy.Subscriber(TOPICS[kind], self.types[kind], callback, queue_size=10)
        else:
            self.node.create_subscription(self.types[kind], TOPICS[kind], callback, 10)

    def connected(self, pub: Any) -> bool:
        if self.kind == "ros1":
            return pub.get_num_connections() > 0
        return pub.get_subscription_count() > 0

    def wait_connected(self, pubs: list[Any]) -> None:
        deadline = time.monotonic() + CONNECT_S
        while not all(self.connected(p) for p in pubs):
            if time.monotonic() > deadline:
                raise SystemExit(f"{self.kind}: no subscriber within {CONNECT_S} s")
            time.sleep(0.05)

    def close(self) -> None:
        if self.kind == "ros1":
            self.rospy.signal_shutdown("benchmark done")
        else:
            self.executor.shutdown(timeout_sec=2.0)
            self.spinner.join(timeout=2.0)
            self.node.destroy_node()
            self.rclpy.shutdown()


def controller(kind: str, ticks: int) -> None:
    from vlm_social_nav.policies.base import make_policy
    from vlm_social_nav.ros.adapter import PolicyAdapter
    from vlm_social_nav.ros.params import RosNodeConfig

    config = RosNodeConfig(vlm="oracle", detector="ground_truth")
    policy = make_policy(config.policy, **config.policy_options())
    adapter = PolicyAdapter(policy, config)
    adapter.on_goal((6.0, 0.0))
    mw = Middleware(kind, "vsn_bench_controller")
    cmd_pub, advice_pub = mw.publisher("cmd_vel"), mw.publisher("advice")
    lock = threading.Lock()
    seen: set[str] = set()
    reasons: dict[str, int] = {}
    done = threading.Event()
    tick_ms: list[float] = []
    tick_cpu_ms: list[float] = []  # the tick thread's CPU time: less sensitive to a busy machine

    def arrived(kind_: str) -> None:
        with lock:  # rospy calls each subscription from its own thread
            seen.add(kind_)
            if len(seen) < 3:
                return
            seen.clear()
            start, cpu = time.perf_counter(), time.thread_time()
            now = time.monotonic()
            result = adapter.tick(now)
            cmd_pub.publish(messages.fill_twist(mw.types["cmd_vel"](), result.command))
            record = dict(result.advice, reason=result.reason)  # as the nodes publish it
            advice_pub.publish(mw.types["advice"](data=json.dumps(record, sort_keys=True)))
            tick_ms.append((time.perf_counter() - start) * 1e3)
            tick_cpu_ms.append((time.thread_time() - cpu) * 1e3)
            reasons[result.reason] = reasons.get(result.reason, 0) + 1
            if sum(reasons.values()) >= ticks + WARMUP:
                done.set()

    def on_scan(msg: Any) -> None:
        adapter.on_scan(messages.scan_from_msg(msg), time.monotonic())
        arrived("scan")

    def on_odom(msg: Any) -> None:
        adapter.on_odom(messages.state_from_odom(msg), time.monotonic())
        arrived("odom")

    def on_image(msg: Any) -> None:
        adapter.on_image(messages.image_decoder(msg), time.monotonic())
        arrived("image")

    mw.subscribe("scan", on_scan)
    mw.subscribe("odom", on_odom)
    mw.subscribe("image", on_image)
    done.wait(CONNECT_S + (ticks + WARMUP) * REPLY_S)
    time.sleep(0.5)  # the last cmd_vel reaches the robot
    summary = {
        "reasons": reasons,
        "tick_publish_ms_p50": float(np.median(tick_ms[WARMUP:] or [np.nan])),
        "tick_publish_cpu_ms_p50": float(np.median(tick_cpu_ms[WARMUP:] or [np.nan])),
    }
    print(json.dumps(summary), file=sys.stderr, flush=True)  # fmt: skip
    mw.close()
    policy.close()


def robot(kind: str, ticks: int) -> None:
    mw = Middleware(kind, "vsn_bench_robot")
    pubs = {k: mw.publisher(k) for k in ("odom", "scan", "image")}
    answered = threading.Event()
    mw.subscribe("cmd_vel", lambda msg: answered.set())
    mw.wait_connected(list(pubs.values()))
    rng = np.random.default_rng(0)
    scan = LaserScan(ranges=rng.uniform(0.5, 8.0, 360), angle_min=-np.pi,
                     angle_increment=2 * np.pi / 360, range_max=10.0)  # fmt: skip
    frame = rng.integers(0, 256, (240, 320, 3), dtype=np.uint8)
    state = RobotState(0.0, 0.0, 0.0, v=0.3)
    ms: list[float] = []
    for k in range(ticks + WARMUP):
        t = 0.1 * (k + 1)
        odom = messages.fill_odom(mw.types["odom"](), state, t, "odom", "base_footprint")
        scan_msg = messages.fill_scan(mw.types["scan"](), scan, t, "base_footprint")
        image = messages.fill_image(mw.types["image"](), frame, t, "camera")
        answered.clear()
        start = time.perf_counter()
        pubs["odom"].publish(odom)
        pubs["scan"].publish(scan_msg)
        pubs["image"].publish(image)
        if not answered.wait(REPLY_S):
            raise SystemExit(f"{kind}: no cmd_vel within {REPLY_S} s at tick {k}")
        if k >= WARMUP:
            ms.append((time.perf_counter() - start) * 1e3)
        time.sleep(0.02)  # let the controller's publishes settle before the next tick
    print(json.dumps({"ticks": ticks, "ms_p50": float(np.median(ms)),
                      "ms_p90": float(np.percentile(ms, 90))}), flush=True)  # fmt: skip
    mw.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("role", choices=["controller", "robot"])
    parser.add_argument("middleware", choices=["ros1", "ros2"])
    parser.add_argument("--ticks", type=int, default=100, help="timed ticks (after 10 warm-up)")
    args = parser.parse_args()
    (controller if args.role == "controller" else robot)(args.middleware, args.ticks)


if __name__ == "__main__":
    main()
