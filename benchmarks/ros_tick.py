"""One side of the control-tick benchmark (benchmarks/ros.py starts both, per middleware).

    python benchmarks/ros_tick.py controller ros1|ros2 [--ticks N]
    python benchmarks/ros_tick.py echo ros1|ros2 [--ticks N]
    python benchmarks/ros_tick.py robot ros1|ros2 [--ticks N]       (prints one JSON line)

The robot publishes, per tick, an odometry message, a 360-beam LaserScan and a 320x240 rgb8
Image, and waits for the cmd_vel the controller answers; it times each tick from its first
publish to the cmd_vel's arrival (its cmd_vel callback). The controller ticks, once the three
messages of a tick are in, the vlm_social_nav policy (the oracle VLM, the ground_truth
detector with no truth relayed, so no detections and no VLM query; the default planner) and
publishes cmd_vel and the advice JSON. It ticks on arrival instead of on a timer, so the
timer's phase (up to a period at rate_hz) is not in the number.

- ROS 2: the controller is the node itself (`ros2_node.make_node_class()`, run by
  `ros2_node.spin`: its executor, its callbacks, its control thread and publishes), its timer
  cancelled and its control thread woken when the three messages are in.
- ROS 1: what the node runs, rebuilt here (rospy's timer cannot be woken): the shared
  callbacks' conversions (`data.messages`: scan_from_msg, state_from_odom, image_decoder)
  into a `PolicyAdapter`, then `adapter.tick(now)` and the publishes of the node's timer.
- `echo`: the floor of the middleware, with the same messages: it answers a zero Twist as
  soon as the three messages are in, converting nothing (ROS 2: one SingleThreadedExecutor,
  as the node's).

Robot and controller are two processes: rospy over TCPROS on 127.0.0.1 with a roscore, or
rclpy over Fast DDS with localhost discovery.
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
SETTLE_S = 0.5  # after the robot sees its topics connected, before the first tick [s]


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

    def subscribe(self, kind: str, callback: Any) -> Any:
        if self.kind == "ros1":
            return self.rospy.Subscriber(TOPICS[kind], self.types[kind], callback, queue_size=10)
        return self.node.create_subscription(self.types[kind], TOPICS[kind], callback, 10)

    def connected(self, pub: Any) -> bool:
        if self.kind == "ros1":
            return pub.get_num_connections() > 0
        if hasattr(pub, "get_subscription_count"):
            return pub.get_subscription_count() > 0
        return self.node.count_publishers(pub.topic_name) > 0  # a subscription

    def wait_connected(self, ends: list[Any]) -> None:
        """Until every publisher has a subscriber and every subscription a publisher (the
        answer's too: an answer sent before its subscription is connected is lost), then
        SETTLE_S for the connections to finish."""
        deadline = time.monotonic() + CONNECT_S
        while not all(self.connected(p) for p in ends):
            if time.monotonic() > deadline:
                raise SystemExit(f"{self.kind}: not connected within {CONNECT_S} s")
            time.sleep(0.05)
        time.sleep(SETTLE_S)

    def close(self) -> None:
        if self.kind == "ros1":
            self.rospy.signal_shutdown("benchmark done")
        else:
            self.executor.shutdown(timeout_sec=2.0)
            self.spinner.join(timeout=2.0)
            self.node.destroy_node()
            self.rclpy.shutdown()


def summary(reasons: dict[str, int], tick_ms: list[float], tick_cpu_ms: list[float]) -> None:
    """The controller's one JSON line (stderr): reasons, tick + publish wall and CPU p50."""
    line = {
        "reasons": reasons,
        "tick_publish_ms_p50": float(np.median(tick_ms[WARMUP:] or [np.nan])),
        "tick_publish_cpu_ms_p50": float(np.median(tick_cpu_ms[WARMUP:] or [np.nan])),
    }
    print(json.dumps(line), file=sys.stderr, flush=True)


def ros2_node_controller(ticks: int) -> None:
    """The ROS 2 node as the controller: ticked by the arrival of the three messages."""
    import rclpy

    from vlm_social_nav.ros import ros2_node
    from vlm_social_nav.ros.params import RosNodeConfig

    topics = {k: TOPICS[k] for k in ("scan", "odom", "image", "cmd_vel")}
    config = RosNodeConfig(vlm="oracle", detector="ground_truth", topics=topics)
    done = threading.Event()
    reasons: dict[str, int] = {}
    tick_ms: list[float] = []
    tick_cpu_ms: list[float] = []

    class BenchNode(ros2_node.make_node_class()):  # type: ignore[misc]
        def __init__(self) -> None:
            super().__init__(config)
            self.timer.cancel()  # ticks come from the arrivals instead
            self.adapter.on_goal((6.0, 0.0))
            self._seen: set[str] = set()

        def _arrived(self, kind_: str) -> None:  # executor thread: no lock needed
            self._seen.add(kind_)
            if len(self._seen) == 3:
                self._seen.clear()
                self._tick_due.set()  # what the timer does

        def _on_scan(self, msg: Any) -> None:
            super()._on_scan(msg)
            self._arrived("scan")

        def _on_odom(self, msg: Any) -> None:
            super()._on_odom(msg)
            self._arrived("odom")

        def _on_image(self, msg: Any) -> None:
            super()._on_image(msg)
            self._arrived("image")

        def _tick(self) -> None:  # the control thread
            start, cpu = time.perf_counter(), time.thread_time()
            super()._tick()
            tick_ms.append((time.perf_counter() - start) * 1e3)
            tick_cpu_ms.append((time.thread_time() - cpu) * 1e3)
            reason = self.adapter.last.reason
            reasons[reason] = reasons.get(reason, 0) + 1
            if sum(reasons.values()) >= ticks + WARMUP:
                threading.Timer(0.5, done.set).start()  # the last cmd_vel reaches the robot

    rclpy.init()
    node = BenchNode()
    threading.Thread(
        target=lambda: done.wait(CONNECT_S + (ticks + WARMUP) * REPLY_S) or done.set(),
        daemon=True,
    ).start()
    ros2_node.spin(node, done)  # shuts rclpy down (and closes the policy) when done
    summary(reasons, tick_ms, tick_cpu_ms)


def echo(kind: str, ticks: int) -> None:
    """The middleware's floor: a zero Twist as soon as the three messages are in."""
    mw = Middleware(kind, "vsn_bench_echo")
    cmd_pub = mw.publisher("cmd_vel")
    lock = threading.Lock()
    seen: set[str] = set()
    count = [0]
    done = threading.Event()

    def arrived(kind_: str) -> None:
        with lock:
            seen.add(kind_)
            if len(seen) < 3:
                return
            seen.clear()
            cmd_pub.publish(mw.types["cmd_vel"]())
            count[0] += 1
            if count[0] >= ticks + WARMUP:
                done.set()

    for k in ("scan", "odom", "image"):
        mw.subscribe(k, lambda msg, k=k: arrived(k))
    done.wait(CONNECT_S + (ticks + WARMUP) * REPLY_S)
    time.sleep(0.5)  # the last cmd_vel reaches the robot
    print(json.dumps({"reasons": {"echo": count[0]}}), file=sys.stderr, flush=True)
    mw.close()


def controller(kind: str, ticks: int) -> None:
    if kind == "ros2":
        ros2_node_controller(ticks)
        return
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
    summary(reasons, tick_ms, tick_cpu_ms)
    mw.close()
    policy.close()


def robot(kind: str, ticks: int) -> None:
    mw = Middleware(kind, "vsn_bench_robot")
    pubs = {k: mw.publisher(k) for k in ("odom", "scan", "image")}
    answered = threading.Event()
    arrival = [0.0]  # perf_counter when the cmd_vel callback ran

    def on_cmd_vel(msg: Any) -> None:
        arrival[0] = time.perf_counter()
        answered.set()

    answers = mw.subscribe("cmd_vel", on_cmd_vel)
    mw.wait_connected([*pubs.values(), answers])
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
            ms.append((arrival[0] - start) * 1e3)
        time.sleep(0.02)  # let the controller's publishes settle before the next tick
    print(json.dumps({"ticks": ticks, "ms_p50": float(np.median(ms)),
                      "ms_p90": float(np.percentile(ms, 90))}), flush=True)  # fmt: skip
    mw.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("role", choices=["controller", "echo", "robot"])
    parser.add_argument("middleware", choices=["ros1", "ros2"])
    parser.add_argument("--ticks", type=int, default=100, help="timed ticks (after 10 warm-up)")
    args = parser.parse_args()
    roles = {"controller": controller, "echo": echo, "robot": robot}
    roles[args.role](args.middleware, args.ticks)


if __name__ == "__main__":
    main()
