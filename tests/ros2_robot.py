"""The robot side of the ROS 2 tests: run in the ROS 2 virtualenv (`.venv-ros2`, rclpy from
the `.[ros2]` wheels) by tests/test_ros2_node.py, never imported by pytest.

    python tests/ros2_robot.py sim --out RESULT.json [--scenario frontal_approach --seed 0]
    python tests/ros2_robot.py safety --out RESULT.json
    python tests/ros2_robot.py stream --out RESULT.json   (until SIGTERM)
    python tests/ros2_robot.py failing-node --ros-args ...

`sim`: the MuJoCo World plays the robot over real topics: it publishes odometry, the scan,
the camera frame and its ground truth (for the oracle VLM and the ground-truth detector),
publishes the goal once, and steps with each cmd_vel the node answers, until the episode
ends; it also listens to the advice and the trajectory markers. `safety`: a scripted robot
streaming fixed sensors at 20 Hz, withholding each in turn (the node's safety rules).
`stream`: sensors and a goal at 20 Hz, printing "driving" once a non-zero command arrived,
recording every cmd_vel until SIGTERM (the node's final zero command on SIGINT/SIGTERM).
`failing-node`: the node with a policy that raises on every tick. Each writes its
observations as JSON to --out; the test asserts on them.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import Image, LaserScan
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from vlm_social_nav.data import messages
from vlm_social_nav.ros import convert
from vlm_social_nav.ros.params import TopicsConfig
from vlm_social_nav.types import Command, RobotState
from vlm_social_nav.types import LaserScan as Scan

NODE_START_S = 90.0  # bound on the node's start-up (imports, policy, discovery) [s]
WAIT_S = 10.0  # bound on any other wait [s]
# how long each safety phase watches the node's commands once its reason shows [s]: ten
# periods at 20 Hz, doubled so that a shared, loaded machine that delays the node's timer
# for a few periods (seen: 0.5 s without a tick under load) does not fail a phase
WATCH_S = 1.0
ADVICE_TOPIC = "/vlm_social_nav/advice"  # `~advice` of the node named vlm_social_nav
MARKERS_TOPIC = "/vlm_social_nav/trajectories"


class Robot(Node):
    """Publishers of the robot's sensors and goal; inboxes of what the node publishes."""

    def __init__(self, topics: TopicsConfig, truth_topic: str = "") -> None:
        super().__init__("vsn_test_robot")
        self.pubs = {
            "odom": self.create_publisher(Odometry, topics.odom, 10),
            "scan": self.create_publisher(LaserScan, topics.scan, 10),
            "image": self.create_publisher(Image, topics.image, 10),
            "goal": self.create_publisher(PoseStamped, topics.goal, 10),
        }
        if truth_topic:
            self.pubs["truth"] = self.create_publisher(String, truth_topic, 10)
        self.cmd_topic = topics.cmd_vel
        self.lock = threading.Lock()
        self.cmds: list[tuple[float, float, float]] = []  # (monotonic receipt, v, w)
        self.advice: list[tuple[float, dict[str, Any]]] = []
        self.markers: list[int] = []  # markers per MarkerArray
        self.create_subscription(Twist, topics.cmd_vel, self._on_cmd, 100)
        self.create_subscription(String, ADVICE_TOPIC, self._on_advice, 100)
        self.create_subscription(MarkerArray, MARKERS_TOPIC, self._on_markers, 10)
        self.executor_ = SingleThreadedExecutor()
        self.executor_.add_node(self)
        self._spin = threading.Thread(target=self._spin_loop, daemon=True)
        self._stop = threading.Event()
        self._spin.start()

    def _spin_loop(self) -> None:
        while not self._stop.is_set() and rclpy.ok():
            self.executor_.spin_once(timeout_sec=0.05)

    def _on_cmd(self, msg: Twist) -> None:
        with self.lock:
            self.cmds.append((time.monotonic(), msg.linear.x, msg.angular.z))

    def _on_advice(self, msg: String) -> None:
        with self.lock:
            self.advice.append((time.monotonic(), json.loads(msg.data)))

    def _on_markers(self, msg: MarkerArray) -> None:
        with self.lock:
            self.markers.append(len(msg.markers))

    def reason(self) -> str | None:
        with self.lock:
            return self.advice[-1][1]["reason"] if self.advice else None

    def cmds_since(self, t: float) -> list[tuple[float, float, float]]:
        with self.lock:
            return [c for c in self.cmds if c[0] >= t]

    def now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def publish_sensors(
        self, state: RobotState, scan: Scan | None, image: np.ndarray | None, truth: str = ""
    ) -> None:
        t = self.now()
        self.pubs["odom"].publish(
            messages.fill_odom(Odometry(), state, t, "odom", "base_footprint")
        )
        if scan is not None:
            self.pubs["scan"].publish(messages.fill_scan(LaserScan(), scan, t, "base_footprint"))
        if truth:
            self.pubs["truth"].publish(String(data=truth))
        if image is not None:
            self.pubs["image"].publish(messages.fill_image(Image(), image, t, "camera"))

    def publish_goal(self, xy: tuple[float, float]) -> None:
        self.pubs["goal"].publish(messages.fill_pose(PoseStamped(), xy, self.now(), "odom"))

    def wait_for_node(self, timeout: float = NODE_START_S) -> None:
        """Until the node subscribes to the goal and publishes cmd_vel (discovery done)."""
        wait_for(
            lambda: (
                self.pubs["goal"].get_subscription_count() > 0
                and self.pubs["odom"].get_subscription_count() > 0
                and self.count_publishers(self.cmd_topic) > 0
            ),
            "the node to come up",
            timeout,
        )

    def close(self) -> None:
        self._stop.set()
        self._spin.join(timeout=5)


def wait_for(condition: Callable[[], Any], what: str, timeout: float = WAIT_S) -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.01)
    raise TimeoutError(f"timed out after {timeout} s waiting for {what}")


def make_robot(args: argparse.Namespace) -> Robot:
    return Robot(TopicsConfig(), truth_topic=args.truth)  # the shipped params' topics


def send_goal(robot: Robot, goal: tuple[float, float], keep_alive: Callable[[], None]) -> None:
    """Publish the goal once, again only if the node still reports no goal after a second
    (a message sent just as discovery completes can be missed; each goal resets the policy)."""
    for _ in range(int(WAIT_S)):
        robot.publish_goal(goal)
        deadline = time.monotonic() + 1.0
        while time.monotonic() < deadline:
            keep_alive()
            if robot.reason() not in (None, "no_goal"):
                return
    raise TimeoutError("the node never took the goal")


# -- sim: the MuJoCo world as the robot ----------------------------------------------------
def run_sim(args: argparse.Namespace) -> dict[str, Any]:
    from vlm_social_nav.sim.scenario import load_scenario
    from vlm_social_nav.sim.world import World

    robot = make_robot(args)
    world = World(load_scenario(args.scenario))
    try:
        obs = world.reset(seed=args.seed)
        robot.wait_for_node()

        def publish(obs: Any) -> float:
            sent = time.monotonic()
            truth = convert.truth_to_json(obs.scene, obs.truth.from_projection())
            robot.publish_sensors(obs.state, obs.scan, obs.image(), truth)
            return sent

        send_goal(robot, world.goal, lambda: (publish(obs), time.sleep(0.05)))
        deadline = time.monotonic() + args.wall_s
        commands = []
        while not (world.at_goal() or world.collision() or world.timed_out()):
            if time.monotonic() > deadline:
                raise TimeoutError("the episode took too long in wall-clock time")
            sent = publish(obs)
            _, v, w = wait_for(lambda sent=sent: robot.cmds_since(sent + 0.02), "cmd_vel")[-1]
            commands.append((v, w))
            obs = world.step(Command(v, w))
        for _ in range(50):  # the robot at the goal keeps reporting: the node stops it
            publish(obs)
            time.sleep(0.1)
            if robot.reason() == "goal_reached":
                break
        time.sleep(0.3)
        with robot.lock:
            answers = [a for _, a in robot.advice]
            last = robot.cmds[-1][1:] if robot.cmds else None
            markers = list(robot.markers)
        return {
            "at_goal": bool(world.at_goal()),
            "collision": bool(world.collision()),
            "timed_out": bool(world.timed_out()),
            "steps": len(commands),
            "max_v": max(v for v, _ in commands),
            "min_v": min(v for v, _ in commands),
            "behaviors": sorted({a["behavior"] for a in answers if a.get("active")}),
            "last_reason": answers[-1]["reason"],
            "last_cmd": last,
            "marker_arrays": len(markers),
            "max_markers_per_array": max(markers, default=0),
        }
    finally:
        world.close()
        robot.close()


# -- safety: a scripted robot with fixed sensors -------------------------------------------
def run_safety(args: argparse.Namespace) -> dict[str, Any]:
    robot = make_robot(args)
    scan = Scan(ranges=np.full(90, 4.0), angle_min=-np.pi / 4, angle_increment=np.pi / 180,
                range_max=10.0)  # fmt: skip
    frame = np.zeros((240, 320, 3), np.uint8)
    sensors = {"state": RobotState(0.0, 0.0, 0.0), "scan": True, "odom": True}
    stop = threading.Event()

    def stream() -> None:
        while not stop.wait(0.05):
            if sensors["odom"]:
                robot.publish_sensors(sensors["state"], scan if sensors["scan"] else None, frame)
            elif sensors["scan"]:
                t = robot.now()
                robot.pubs["scan"].publish(
                    messages.fill_scan(LaserScan(), scan, t, "base_footprint")
                )

    def phase(reason: str, timeout: float = WAIT_S) -> dict[str, Any]:
        """Wait until the node's ticks report `reason`, then watch its commands for WATCH_S."""
        start = time.monotonic()
        wait_for(lambda: robot.reason() == reason, f"reason {reason!r}", timeout)
        reached = time.monotonic()
        time.sleep(WATCH_S)

        # a node whose next ticks come late (a loaded machine; seen once in three standalone
        # runs: nothing for over 1 s after the first "policy" tick) gets the usual bound to
        # show them; the checks below read everything that came after `reached`
        def ticked() -> bool:  # a command and a tick's report since `reached`
            with robot.lock:
                reported = any(at >= reached for at, _ in robot.advice)
            return reported and bool(robot.cmds_since(reached))

        wait_for(ticked, f"a tick after {reason!r}", timeout)
        with robot.lock:
            reasons = sorted({a["reason"] for at, a in robot.advice if at >= reached})
        cmds = [(v, w) for _, v, w in robot.cmds_since(reached)]
        return {"after_s": reached - start, "reasons": reasons, "cmds": cmds}

    thread = threading.Thread(target=stream, daemon=True)
    thread.start()
    try:
        robot.wait_for_node()
        out = {"no_goal": phase("no_goal", NODE_START_S)}
        send_goal(robot, (5.0, 0.0), lambda: time.sleep(0.05))
        out["policy"] = phase("policy")
        sensors["scan"] = False  # the lidar driver dies
        out["stale_scan"] = phase("stale_scan")
        sensors["scan"] = True
        out["policy_again"] = phase("policy")
        sensors["odom"] = False  # the odometry stops
        out["stale_odom"] = phase("stale_odom")
        sensors["odom"] = True
        phase("policy")
        sensors["state"] = RobotState(4.9, 0.05, 0.0)  # within 0.2 m of the goal
        out["goal_reached"] = phase("goal_reached")
        return out
    finally:
        stop.set()
        thread.join(timeout=5)
        robot.close()


# -- stream: sensors and a goal until SIGTERM ----------------------------------------------
def run_stream(args: argparse.Namespace) -> dict[str, Any]:
    robot = make_robot(args)
    scan = Scan(ranges=np.full(90, 4.0), angle_min=-np.pi / 4, angle_increment=np.pi / 180,
                range_max=10.0)  # fmt: skip
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    try:
        robot.wait_for_node()
        tick = lambda: (robot.publish_sensors(RobotState(0.0, 0.0, 0.0), scan, None),  # noqa: E731
                        time.sleep(0.05))  # fmt: skip
        send_goal(robot, (5.0, 0.0), tick)
        announced = False
        while not done.is_set():
            tick()
            if not announced and robot.reason() == args.announce:
                print(args.announce, flush=True)
                announced = True
        with robot.lock:
            return {
                "cmds": robot.cmds,
                "reasons": sorted({a["reason"] for _, a in robot.advice}),
            }
    finally:
        robot.close()


# -- failing-node: the node with a policy that always raises --------------------------------
def run_failing_node(argv: list[str]) -> None:
    from pydantic import BaseModel, ConfigDict

    from vlm_social_nav.policies.base import register_policy
    from vlm_social_nav.ros import ros2_node

    class FailingOptions(BaseModel):
        model_config = ConfigDict(extra="forbid")

    class Failing:
        name = "test_failing"
        planner_config = None

        def reset(self, seed: int | None = None) -> None:
            pass

        def act(self, obs: Any) -> Command:
            raise RuntimeError("the policy broke")

        def step_info(self) -> Any:
            raise AssertionError("unreachable")

        def stats(self) -> dict[str, Any]:
            return {}

        def close(self) -> None:
            pass

    register_policy("test_failing", options=FailingOptions)(lambda options: Failing())
    ros2_node.main(argv)


def main() -> None:
    if sys.argv[1:2] == ["failing-node"]:
        run_failing_node([sys.argv[0], *sys.argv[2:]])
        return
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mode", choices=["sim", "safety", "stream"])
    parser.add_argument("--out", required=True, help="where to write the JSON result")
    parser.add_argument("--scenario", default="frontal_approach")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--truth", default="", help="ground-truth topic (sim)")
    parser.add_argument("--wall-s", type=float, default=240.0, help="bound on the episode [s]")
    parser.add_argument("--announce", default="policy", help="stream: print this reason once")
    args = parser.parse_args()
    rclpy.init(args=[sys.argv[0]])
    try:
        result = {"sim": run_sim, "safety": run_safety, "stream": run_stream}[args.mode](args)
        result["ok"] = True
    except TimeoutError as exc:
        result = {"ok": False, "error": str(exc)}
    with open(args.out, "w") as f:
        json.dump(result, f, allow_nan=False, default=float)
    rclpy.try_shutdown()
    if not result["ok"]:
        print(result["error"], file=sys.stderr)
        raise SystemExit(1)


if __name__ == "__main__":
    main()
