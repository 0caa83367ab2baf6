"""ROS 1 (rospy) node: the `vlm_social_nav` policy on a robot. Console script: `vsn-ros1`.

A thin adapter: subscriber callbacks store the latest scan (or flattened point cloud),
odometry, camera frame and goal; a timer at `rate_hz` runs `PolicyAdapter.tick` (the safety
rules, then the same policy object the simulator drives) and publishes `cmd_vel`, the advice
as JSON and the candidate/chosen trajectories as markers. The VLM runs on the advisor's worker
thread (mode "thread"), never on a callback or timer thread.

Every parameter is a private ROS parameter (`~rate_hz`, `~topics/scan`, `~planner/dt`, ...;
see `vlm_social_nav.ros.params` and docs/ros.md), defaulting to the package's defaults.

rospy comes from Debian's (or ROS's) system packages, built for /usr/bin/python3; when it is
not importable, the directory in $VSN_ROS1_PYTHONPATH (default /usr/lib/python3/dist-packages)
is appended to sys.path, which works for a virtualenv of the same Python version.
"""

from __future__ import annotations

import json
import logging
import os
import sys
from types import ModuleType
from typing import Any

from vlm_social_nav.data import messages
from vlm_social_nav.errors import ExpectedError, run_main
from vlm_social_nav.gl import choose_backend
from vlm_social_nav.io import InputError, one_line
from vlm_social_nav.policies.base import Policy, make_policy
from vlm_social_nav.ros import convert
from vlm_social_nav.ros.adapter import STOP, PolicyAdapter, TickResult
from vlm_social_nav.ros.callbacks import SensorCallbacks
from vlm_social_nav.ros.params import RosNodeConfig, config_from_lookup, unknown_parameters
from vlm_social_nav.ros.usage import take_debug, usage, wants_help

NODE_NAME = "vlm_social_nav"
ROS1_PYTHONPATH_ENV = "VSN_ROS1_PYTHONPATH"
DEFAULT_ROS1_PYTHONPATH = "/usr/lib/python3/dist-packages"
log = logging.getLogger(__name__)


def import_rospy() -> ModuleType:
    """Import rospy, appending the system ROS 1 Python path if needed; clear error if absent."""
    try:
        import rospy
    except ImportError:
        path = os.environ.get(ROS1_PYTHONPATH_ENV, DEFAULT_ROS1_PYTHONPATH)
        if path not in sys.path:
            sys.path.append(path)
        try:
            import rospy
        except ImportError as exc:
            raise ImportError(
                f"rospy is not importable (also looked in {path}, set ${ROS1_PYTHONPATH_ENV}): "
                "install ROS 1, e.g. on Debian `apt-get install ros-core python3-rospy "
                "python3-sensor-msgs python3-geometry-msgs python3-nav-msgs python3-std-msgs "
                "python3-visualization-msgs`"
            ) from exc
    return rospy


def load_config() -> RosNodeConfig:
    """The node's config from its private ROS parameters (call after rospy.init_node)."""
    rospy = import_rospy()
    source = f"ROS parameters of {rospy.get_name()}"
    private = rospy.get_name().rstrip("/") + "/"
    given = [n[len(private) :] for n in rospy.get_param_names() if n.startswith(private)]
    unknown = unknown_parameters(given)
    if unknown:
        raise ValueError(f"{source}: unknown parameter(s) {unknown}; see docs/ros.md")
    return config_from_lookup(
        lambda name, default: rospy.get_param("~" + name, default), sep="/", source=source
    )


class Ros1PolicyNode(SensorCallbacks):
    """Subscribes, ticks, publishes. Build after `rospy.init_node`; `shutdown()` to stop."""

    def __init__(self, config: RosNodeConfig, policy: Policy | None = None) -> None:
        self.rospy = rospy = import_rospy()
        from geometry_msgs.msg import Point, PoseStamped, Twist
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import Image, LaserScan, PointCloud2
        from std_msgs.msg import String
        from visualization_msgs.msg import Marker, MarkerArray

        self._msg = {"Twist": Twist, "String": String, "Marker": Marker, "Point": Point}
        self._MarkerArray = MarkerArray
        self.config = config
        self.policy = policy or make_policy(config.policy, **config.policy_options())
        self.adapter = PolicyAdapter(self.policy, config)
        topics = config.topics

        self.cmd_pub = rospy.Publisher(topics.cmd_vel, Twist, queue_size=1)
        self.advice_pub = rospy.Publisher(topics.advice, String, queue_size=1)
        self.marker_pub = rospy.Publisher(topics.markers, MarkerArray, queue_size=1)
        self.subscribers = [
            rospy.Subscriber(topics.odom, Odometry, self._on_odom, queue_size=1),
            rospy.Subscriber(topics.goal, PoseStamped, self._on_goal, queue_size=1),
            rospy.Subscriber(topics.image, Image, self._on_image, queue_size=1, buff_size=2**24),
        ]
        if topics.cloud:
            self.subscribers.append(
                rospy.Subscriber(
                    topics.cloud, PointCloud2, self._on_cloud, queue_size=1, buff_size=2**24
                )
            )
        else:
            self.subscribers.append(
                rospy.Subscriber(topics.scan, LaserScan, self._on_scan, queue_size=1)
            )
        if topics.truth:
            self.subscribers.append(
                rospy.Subscriber(topics.truth, String, self._on_truth, queue_size=1)
            )
        self.ticks: dict[str, int] = {}
        self._closed = False
        self.timer = rospy.Timer(rospy.Duration(1.0 / config.rate_hz), self._on_timer)

    # -- callbacks: store and return -----------------------------------------------------
    def _now(self) -> float:
        return self.rospy.get_time()

    def _warn(self, text: str, throttle_s: float | None = None) -> None:
        if throttle_s is None:
            self.rospy.logwarn(text)
        else:
            self.rospy.logwarn_throttle(throttle_s, text)

    # -- the control tick ------------------------------------------------------------------
    def _on_timer(self, _event: Any = None) -> None:
        if self._closed:
            return
        now = self._now()
        result = self.adapter.tick(now)
        self.ticks[result.reason] = self.ticks.get(result.reason, 0) + 1
        self.publish(result, now)

    def publish(self, result: TickResult, now: float) -> None:
        self.cmd_pub.publish(messages.fill_twist(self._msg["Twist"](), result.command))
        record = dict(result.advice, reason=result.reason)
        self.advice_pub.publish(self._msg["String"](data=json.dumps(record, sort_keys=True)))
        if result.markers and self.marker_pub.get_num_connections() > 0:
            frame = self.config.frames.world
            Marker, Point = self._msg["Marker"], self._msg["Point"]
            markers = [convert.fill_delete_all(Marker(), now, frame)]
            markers += [convert.fill_marker(Marker(), m, now, frame, Point) for m in result.markers]
            self.marker_pub.publish(self._MarkerArray(markers=markers))

    def shutdown(self) -> None:
        """Stop ticking, command zero velocity once, release the policy."""
        if self._closed:
            return
        self._closed = True
        self.timer.shutdown()
        for sub in self.subscribers:
            sub.unregister()
        self.cmd_pub.publish(messages.fill_twist(self._msg["Twist"](), STOP))
        self.policy.close()
        for pub in (self.cmd_pub, self.advice_pub, self.marker_pub):
            pub.unregister()


MASTER_CHECK_S = 3.0  # bound on asking the ROS master whether it is up [s]


class NoMasterError(ExpectedError):
    """No ROS master answers at $ROS_MASTER_URI."""


def check_master(argv: list[str]) -> None:
    """NoMasterError unless the ROS master (`__master:=` in `argv`, else $ROS_MASTER_URI)
    answers within `MASTER_CHECK_S` (rospy.init_node would wait for it forever). Call after
    import_rospy()."""
    import socket

    import rosgraph

    uri = rosgraph.get_master_uri(argv=argv)
    previous = socket.getdefaulttimeout()
    socket.setdefaulttimeout(MASTER_CHECK_S)
    try:
        online = rosgraph.is_master_online(uri)
    finally:
        socket.setdefaulttimeout(previous)
    if not online:
        raise NoMasterError(
            f"no ROS master at {uri} (ROS_MASTER_URI): start `roscore`, or set ROS_MASTER_URI "
            "to a running master"
        )


def command_line_parameters(argv: list[str]) -> list[str]:
    """The private parameters a command line sets (`_planner/dt:=0.1` -> 'planner/dt')."""
    names = []
    for arg in argv:
        name, sep, _ = arg.partition(":=")
        if sep and name.startswith("_") and not name.startswith("__"):
            names.append(name[1:])
    return names


def remove_parameters(rospy: ModuleType, names: list[str]) -> None:
    """Delete these private parameters from the parameter server (those already gone too)."""
    import contextlib

    for name in names:
        with contextlib.suppress(KeyError):
            rospy.delete_param("~" + name)


def main(argv: list[str] | None = None) -> None:
    """`vsn-ros1 [--debug] [ROS remappings and _param:=value ...]`: run the node until
    shutdown, under the error policy of `vlm_social_nav.errors` (`--help`: the parameters)."""
    run_main(lambda: run_node(sys.argv if argv is None else argv), "vsn-ros1")


def run_node(argv: list[str]) -> int:
    """`main` without the error policy; the exit code."""
    if wants_help(argv[1:]):
        print(usage("vsn-ros1", ros=1))
        return 0
    argv = take_debug(argv)
    choose_backend()  # before mujoco is imported
    rospy = import_rospy()
    check_master(argv)
    rospy.init_node(NODE_NAME, argv=argv)
    try:
        config = load_config()
    except ValueError as exc:
        # what this command line set stays on the parameter server otherwise, and every
        # later start would fail on it too
        given = command_line_parameters(argv)
        remove_parameters(rospy, given)
        if given:
            raise InputError(
                f"{one_line(str(exc))} (removed from the parameter server: this command "
                f"line's {', '.join('_' + n for n in given)})"
            ) from None
        raise
    node = Ros1PolicyNode(config)
    rospy.on_shutdown(node.shutdown)
    rospy.loginfo(
        "%s: policy %s, vlm %s, detector %s, %s Hz, cmd_vel on %s",
        NODE_NAME,
        config.policy,
        config.vlm,
        config.detector,
        config.rate_hz,
        config.topics.cmd_vel,
    )
    rospy.spin()
    return 0


if __name__ == "__main__":
    main()
