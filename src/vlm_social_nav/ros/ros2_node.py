"""ROS 2 (rclpy, Humble or newer) node: the same adapter as the ROS 1 node.

Tested end to end (tests/test_ros2_node.py) with the rclpy wheels from PyPI (`.[ros2]`, Kilted's
rclpy over Fast DDS) in a virtualenv of its own, beside a simulated robot over real topics.

Run: `python -m vlm_social_nav.ros.ros2_node --ros-args --params-file ros2_params.yaml`, or
`ros2 launch vlm_social_nav.launch.py` (the launch file next to this module; untested: there is
no `launch` wheel).

Parameters are declared with the package defaults under dotted names (`planner.dt`,
`topics.scan`); mappings are JSON strings. The subscriptions and the timer run on a
single-threaded executor; the timer only wakes the node's control thread, which ticks the
policy and publishes, so a slow tick never delays the sensor callbacks (rclpy's
MultiThreadedExecutor, used before, cost about 4 ms more per scan + odom + image -> cmd_vel
round trip than this on the 2-core build machine: docs/ros.md). The VLM runs on the
advisor's worker thread, never in a callback.

On SIGINT or SIGTERM the node publishes one zero command and waits (at most
`FINAL_STOP_ACK_S`) for the subscribers to acknowledge it, then shuts rclpy down: the node
installs its own signal handlers (rclpy's would shut the context down first, and a publisher
of a shut-down context cannot publish).
"""

from __future__ import annotations

import json
import signal
import sys
import threading
from typing import Any

from vlm_social_nav.data import messages
from vlm_social_nav.errors import run_main
from vlm_social_nav.gl import choose_backend
from vlm_social_nav.policies.base import Policy, make_policy
from vlm_social_nav.ros import convert
from vlm_social_nav.ros.adapter import STOP, PolicyAdapter, TickResult
from vlm_social_nav.ros.callbacks import SensorCallbacks
from vlm_social_nav.ros.params import (
    ROS2_NODE_NAME,
    RosNodeConfig,
    config_from_lookup,
    ros2_parameter_defaults,
    ros2_topic,
)
from vlm_social_nav.ros.usage import take_debug, usage, wants_help

FINAL_STOP_ACK_S = 1.0  # bound on waiting for the final zero command to be acknowledged [s]
SPIN_PERIOD_S = 0.1  # how often the main loop checks for a stop signal [s]


def import_rclpy() -> Any:
    try:
        import rclpy
    except ImportError as exc:
        raise ImportError(
            "rclpy is not importable: source a ROS 2 installation (Humble or newer), e.g. "
            "`source /opt/ros/humble/setup.bash`, in the Python environment that has "
            "vlm_social_nav installed"
        ) from exc
    return rclpy


def make_node_class() -> type:
    """The rclpy Node subclass, built on first use so this module imports without ROS 2."""
    import_rclpy()
    from geometry_msgs.msg import Point, PoseStamped, Twist
    from nav_msgs.msg import Odometry
    from rcl_interfaces.msg import ParameterDescriptor
    from rclpy.node import Node
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Image, LaserScan, PointCloud2
    from std_msgs.msg import String
    from visualization_msgs.msg import Marker, MarkerArray

    class Ros2PolicyNode(SensorCallbacks, Node):
        """Subscribes, ticks, publishes; see the module docstring."""

        def __init__(self, config: RosNodeConfig | None = None, policy: Policy | None = None):
            super().__init__(ROS2_NODE_NAME)
            if config is None:
                config = self._load_config()
            self.config = config
            self.policy = policy or make_policy(config.policy, **config.policy_options())
            self.adapter = PolicyAdapter(self.policy, config)
            topics = config.topics

            self.cmd_pub = self.create_publisher(Twist, ros2_topic(topics.cmd_vel), 1)
            self.advice_pub = self.create_publisher(String, ros2_topic(topics.advice), 1)
            self.marker_pub = self.create_publisher(MarkerArray, ros2_topic(topics.markers), 1)
            sub = self.create_subscription
            sub(Odometry, ros2_topic(topics.odom), self._on_odom, 1)
            sub(PoseStamped, ros2_topic(topics.goal), self._on_goal, 1)
            sub(Image, ros2_topic(topics.image), self._on_image, qos_profile_sensor_data)
            if topics.cloud:
                sub(PointCloud2, ros2_topic(topics.cloud), self._on_cloud,
                    qos_profile_sensor_data)  # fmt: skip
            else:
                sub(LaserScan, ros2_topic(topics.scan), self._on_scan, qos_profile_sensor_data)
            if topics.truth:
                sub(String, ros2_topic(topics.truth), self._on_truth, 1)
            self._Twist, self._String = Twist, String
            self._Marker, self._MarkerArray, self._Point = Marker, MarkerArray, Point
            # a tick in flight on the control thread must not publish after the final zero
            self._publish_lock = threading.Lock()
            self._closed = False
            self._tick_due = threading.Event()  # set by the timer, cleared by the control thread
            self.failure: BaseException | None = None  # what ended the control thread, if any
            self._control = threading.Thread(
                target=self._control_loop, name="vsn-control", daemon=True
            )
            self._control.start()
            self.timer = self.create_timer(1.0 / config.rate_hz, self._on_timer)

        def _load_config(self) -> RosNodeConfig:
            # dynamic typing: `rate_hz: 10` (an integer) is as good as 10.0; pydantic validates
            loose = ParameterDescriptor(dynamic_typing=True)
            for name, default in ros2_parameter_defaults().items():
                self.declare_parameter(name, default, loose)

            def lookup(name: str, default: Any) -> Any:
                if not self.has_parameter(name):
                    return default  # None-valued defaults are not declared
                return self.get_parameter(name).value

            return config_from_lookup(lookup, sep=".", source=f"parameters of {self.get_name()}")

        def _now(self) -> float:
            return self.get_clock().now().nanoseconds * 1e-9

        def _warn(self, text: str, throttle_s: float | None = None) -> None:
            if throttle_s is None:
                self.get_logger().warning(text)
            else:
                self.get_logger().warning(text, throttle_duration_sec=throttle_s)

        def _on_timer(self) -> None:
            """The timer's callback (executor thread): wake the control thread. A tick still
            running when the timer fires is followed by one more at once, as a timer in a
            busy callback group would be."""
            self._tick_due.set()

        def _control_loop(self) -> None:
            """The control thread: one tick per timer wake-up until shutdown. An exception
            is kept in `failure` for the main loop to raise (as an executor raises a
            callback's), after which the node stops the robot."""
            try:
                while True:
                    self._tick_due.wait()
                    self._tick_due.clear()
                    if self._closed:
                        return
                    self._tick()
            except BaseException as exc:  # re-raised by raise_failure
                self.failure = exc

        def _tick(self) -> None:
            now = self._now()
            self.publish(self.adapter.tick(now), now)

        def raise_failure(self) -> None:
            """Raise what ended the control thread, if anything did."""
            if self.failure is not None:
                raise self.failure

        def publish(self, result: TickResult, now: float) -> None:
            with self._publish_lock:
                if not self._closed:
                    self._publish(result, now)

        def _publish(self, result: TickResult, now: float) -> None:
            self.cmd_pub.publish(messages.fill_twist(self._Twist(), result.command))
            record = dict(result.advice, reason=result.reason)
            self.advice_pub.publish(self._String(data=json.dumps(record, sort_keys=True)))
            if result.markers and self.marker_pub.get_subscription_count() > 0:
                frame = self.config.frames.world
                markers = [convert.fill_delete_all(self._Marker(), now, frame)]
                markers += [
                    convert.fill_marker(self._Marker(), m, now, frame, self._Point)
                    for m in result.markers
                ]
                self.marker_pub.publish(self._MarkerArray(markers=markers))

        def shutdown(self) -> None:
            """Stop ticking, publish one zero command (while the context is valid), wait for
            it to be acknowledged, release the policy."""
            with self._publish_lock:  # a tick's publish under way ends first; later ones skip
                if self._closed:
                    return
                self._closed = True
            self.timer.cancel()
            self._tick_due.set()  # the control thread sees _closed and ends
            self._control.join(timeout=FINAL_STOP_ACK_S)
            try:
                self.cmd_pub.publish(messages.fill_twist(self._Twist(), STOP))
                from rclpy.duration import Duration

                if not self.cmd_pub.wait_for_all_acked(Duration(seconds=FINAL_STOP_ACK_S)):
                    self.get_logger().warning(
                        f"final zero command not acknowledged within {FINAL_STOP_ACK_S} s"
                    )
            except Exception as exc:  # the context was shut down by someone else
                self.get_logger().warning(f"could not publish the final zero command: {exc}")
            finally:
                self.policy.close()

    return Ros2PolicyNode


def install_stop_handlers(stop: threading.Event) -> None:
    """SIGINT and SIGTERM set `stop` (the main loop then stops the robot and shuts down); a
    second signal gets the default behaviour, so a hung shutdown can still be interrupted."""

    def on_signal(signum: int, _frame: Any) -> None:
        stop.set()
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)


def main(args: list[str] | None = None) -> None:
    """`python -m vlm_social_nav.ros.ros2_node [--debug] --ros-args ...`: run until SIGINT or
    SIGTERM, under the error policy of `vlm_social_nav.errors` (`--help`: the parameters)."""
    run_main(lambda: run_node(sys.argv if args is None else args), "vsn-ros2")


def run_node(args: list[str]) -> int:
    """`main` without the error policy; the exit code."""
    if wants_help(args[1:]):
        print(usage("vsn-ros2", ros=2))
        return 0
    args = take_debug(args)
    choose_backend()  # before mujoco is imported
    rclpy = import_rclpy()
    from rclpy.signals import SignalHandlerOptions

    stop = threading.Event()
    install_stop_handlers(stop)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = make_node_class()()
    except BaseException:  # bad parameters, a missing file or key: reported by run_main
        rclpy.try_shutdown()
        raise
    node.get_logger().info(
        f"policy {node.config.policy}, vlm {node.config.vlm}, detector {node.config.detector}, "
        f"{node.config.rate_hz} Hz, cmd_vel on {node.cmd_pub.topic_name}"
    )
    spin(node, stop)
    return 0


def spin(node: Any, stop: threading.Event) -> None:
    """Run `node` (a `make_node_class()` node of an initialised rclpy) on a single-threaded
    executor until `stop` is set, rclpy shuts down or its control thread fails; then stop the
    robot and shut rclpy down. `run_node`'s loop, shared with benchmarks/ros_tick.py."""
    rclpy = import_rclpy()
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_PERIOD_S)
            node.raise_failure()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.shutdown()  # the zero command, while the context is still valid
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
