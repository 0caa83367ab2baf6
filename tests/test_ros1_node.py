"""The ROS 1 node against a real roscore (Debian's ros-core), over real topics on loopback.

roscore runs from a copy of /etc/ros whose roscore.xml starts no rosout (the one C++ node,
which would listen on all interfaces); the master and every rospy node listen on 127.0.0.1.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from ros_messages import (
    Image,
    LaserScan,
    MarkerArray,
    Odometry,
    PointCloud2,
    PointField,
    PoseStamped,
    String,
    Twist,
)
from vlm_social_nav.data import messages
from vlm_social_nav.perception.base import register_detector
from vlm_social_nav.policies.base import make_policy
from vlm_social_nav.ros import convert
from vlm_social_nav.ros.params import RosNodeConfig, TopicsConfig
from vlm_social_nav.ros.ros1_node import Ros1PolicyNode, import_rospy
from vlm_social_nav.types import Command, Detection, Observation, RobotState, StepInfo
from vlm_social_nav.types import LaserScan as Scan
from vlm_social_nav.vlm.base import VLMReply, VLMRequest, register_backend

rospy = import_rospy()
import rosgraph  # noqa: E402  (on sys.path once import_rospy() ran)

MASTER_START_S = 30.0  # bound on roscore start-up
WAIT_S = 10.0  # bound on any wait for a message
NODE_START_S = 90.0  # bound on a node process's start-up (imports, policy)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="session")
def ros_master(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, str]]:
    """A real roscore on 127.0.0.1 for this test session, and this process as a rospy node."""
    if shutil.which("roscore") is None:
        pytest.fail("roscore not found: run `make system-deps` (Debian ros-core)")
    tmp = tmp_path_factory.mktemp("ros")
    etc = tmp / "etc"
    shutil.copytree("/etc/ros", etc)
    core_xml = (etc / "roscore.xml").read_text()
    (etc / "roscore.xml").write_text(re.sub(r"\s*<node pkg=\"rosout\"[^>]*/>", "", core_xml))
    port = _free_port()
    env = {
        "ROS_MASTER_URI": f"http://127.0.0.1:{port}",
        "ROS_IP": "127.0.0.1",
        "ROS_HOME": str(tmp / "home"),
        "ROS_LOG_DIR": str(tmp / "log"),
        "ROS_ETC_DIR": str(etc),
    }
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    log = open(tmp / "roscore.log", "w")  # noqa: SIM115 (closed at teardown)
    core = subprocess.Popen(
        ["roscore", "-p", str(port)], stdout=log, stderr=subprocess.STDOUT, start_new_session=True
    )
    try:
        deadline = time.monotonic() + MASTER_START_S
        while not rosgraph.is_master_online(env["ROS_MASTER_URI"]):
            if core.poll() is not None or time.monotonic() > deadline:
                pytest.fail(f"roscore did not start: {(tmp / 'roscore.log').read_text()[-2000:]}")
            time.sleep(0.2)
        rospy.init_node("vsn_test", disable_signals=True)
        yield {**os.environ, **env}
    finally:
        rospy.signal_shutdown("tests done")
        os.killpg(core.pid, signal.SIGINT)
        try:
            core.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(core.pid, signal.SIGKILL)
            core.wait(timeout=10)
        log.close()
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def wait_for(condition: Callable[[], Any], what: str, timeout: float = WAIT_S) -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.02)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


class Inbox:
    """Collects every message of one topic (with its receipt time)."""

    def __init__(self, topic: str, msg_type: type) -> None:
        self.messages: list[tuple[float, Any]] = []
        self.lock = threading.Lock()
        self.sub = rospy.Subscriber(topic, msg_type, self._on, queue_size=100)

    def _on(self, msg: Any) -> None:
        with self.lock:
            self.messages.append((time.monotonic(), msg))

    def since(self, t: float) -> list[Any]:
        with self.lock:
            return [m for (at, m) in self.messages if at >= t]

    def last(self) -> Any:
        with self.lock:
            return self.messages[-1][1] if self.messages else None


class FakeRobot:
    """Streams odometry, scans and camera frames at 20 Hz from a thread, like a robot's drivers."""

    def __init__(self, topics: TopicsConfig, state: RobotState) -> None:
        self.state = state
        self.send_scan = True
        self.pubs = {
            "odom": rospy.Publisher(topics.odom, Odometry, queue_size=1),
            "scan": rospy.Publisher(topics.scan, LaserScan, queue_size=1),
            "image": rospy.Publisher(topics.image, Image, queue_size=1),
            "goal": rospy.Publisher(topics.goal, PoseStamped, queue_size=1, latch=True),
        }
        self.scan = Scan(ranges=np.full(90, 4.0), angle_min=-np.pi / 4,
                         angle_increment=np.pi / 180, range_max=10.0)  # fmt: skip
        self.frame = np.zeros((240, 320, 3), np.uint8)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(0.05):
            t = rospy.get_time()
            self.pubs["odom"].publish(
                messages.fill_odom(Odometry(), self.state, t, "odom", "base_footprint")
            )
            self.pubs["image"].publish(messages.fill_image(Image(), self.frame, t, "camera"))
            if self.send_scan:
                self.pubs["scan"].publish(
                    messages.fill_scan(LaserScan(), self.scan, t, "base_footprint")
                )

    def goal(self, xy: tuple[float, float], frame: str = "odom") -> None:
        self.pubs["goal"].publish(messages.fill_pose(PoseStamped(), xy, rospy.get_time(), frame))

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        for pub in self.pubs.values():
            pub.unregister()


def _topics(ns: str) -> TopicsConfig:
    names = ("image", "scan", "odom", "goal", "cmd_vel", "advice", "markers")
    return TopicsConfig(**{name: f"/{ns}/{name}" for name in names})


def _advice(inbox: Inbox) -> dict[str, Any] | None:
    last = inbox.last()
    return None if last is None else json.loads(last.data)


class StandInPolicy:
    name = "stand_in"

    def __init__(self) -> None:
        self.last_plan = None
        self.last_obs: Observation | None = None

    def reset(self, seed: int | None = None) -> None:
        pass

    def act(self, obs: Observation) -> Command:
        self.last_obs = obs
        self.last_plan = SimpleNamespace(
            trajectories=np.zeros((3, 4, 3)), best_index=1, admissible=None
        )
        return Command(0.3, 0.1)

    def step_info(self) -> StepInfo:
        return StepInfo()

    def close(self) -> None:
        pass


def test_node_drives_on_fresh_data_and_stops_safely(ros_master: dict[str, str]) -> None:
    topics = _topics("a")
    node = Ros1PolicyNode(RosNodeConfig(rate_hz=20.0, topics=topics), policy=StandInPolicy())
    cmd, advice = Inbox(topics.cmd_vel, Twist), Inbox(topics.advice, String)
    markers = Inbox(topics.markers, MarkerArray)
    robot = FakeRobot(topics, RobotState(0.0, 0.0, 0.0))
    try:
        wait_for(lambda: (_advice(advice) or {}).get("reason") == "no_goal", "no_goal ticks")
        assert all(m.linear.x == 0.0 and m.angular.z == 0.0 for m in cmd.since(0))

        robot.goal((5.0, 0.0), frame="map")  # wrong frame: ignored, still stopped
        time.sleep(0.5)
        assert _advice(advice)["reason"] == "no_goal"

        robot.goal((5.0, 0.0))
        wait_for(lambda: (_advice(advice) or {}).get("reason") == "policy", "driving ticks")
        wait_for(lambda: any(m.linear.x == 0.3 for m in cmd.since(0)), "the policy's command")
        last = cmd.last()
        assert (last.linear.x, last.angular.z) == (0.3, 0.1)
        chosen = wait_for(lambda: markers.last(), "markers").markers
        assert chosen[0].action == 3  # DELETEALL, then the lines
        assert {m.ns for m in chosen[1:]} == {"candidates", "chosen"}

        robot.send_scan = False  # the lidar driver dies
        wait_for(lambda: (_advice(advice) or {}).get("reason") == "stale_scan", "stale scan")
        t_stale = time.monotonic()
        time.sleep(0.2)
        assert all(m.linear.x == 0.0 for m in cmd.since(t_stale))

        robot.send_scan = True
        wait_for(lambda: (_advice(advice) or {}).get("reason") == "policy", "driving again")
        robot.state = RobotState(4.9, 0.05, 0.0)  # within 0.2 m of the goal
        wait_for(lambda: (_advice(advice) or {}).get("reason") == "goal_reached", "goal reached")
        t_goal = time.monotonic()
        time.sleep(0.2)
        assert cmd.since(t_goal) and all(m.linear.x == 0.0 for m in cmd.since(t_goal))
    finally:
        robot.close()
        node.shutdown()
    wait_for(lambda: cmd.last().linear.x == 0.0, "the zero command at shutdown")


def test_node_plans_around_a_flattened_point_cloud(ros_master: dict[str, str]) -> None:
    topics = TopicsConfig(**{**_topics("c").model_dump(), "cloud": "/c/cloud"})
    policy = StandInPolicy()
    node = Ros1PolicyNode(RosNodeConfig(rate_hz=20.0, topics=topics), policy=policy)
    advice = Inbox(topics.advice, String)
    robot = FakeRobot(topics, RobotState(1.0, 0.0, 0.0))
    robot.send_scan = False  # this robot has a 3D lidar only
    cloud_pub = rospy.Publisher(topics.cloud, PointCloud2, queue_size=1)
    points = np.array([[2.0, 0.0, 0.5], [0.0, 1.5, 0.3], [3.0, 3.0, 0.01]], np.float32)
    fields = [PointField(name=c, offset=4 * i, datatype=PointField.FLOAT32, count=1)
              for i, c in enumerate("xyz")]  # fmt: skip
    cloud = PointCloud2(height=1, width=3, fields=fields, point_step=12, row_step=36,
                        data=points.tobytes(), is_dense=True)  # fmt: skip
    stop = threading.Event()

    def stream() -> None:
        while not stop.wait(0.05):
            cloud_pub.publish(cloud)

    thread = threading.Thread(target=stream, daemon=True)
    thread.start()
    try:
        robot.goal((5.0, 0.0))
        wait_for(lambda: (_advice(advice) or {}).get("reason") == "policy", "driving on clouds")
        obstacles = sorted(map(tuple, np.round(policy.last_obs.obstacles, 1)))
        assert obstacles == [(1.0, 1.5), (3.0, 0.0)]  # the floor point is dropped; world frame
    finally:
        stop.set()
        thread.join(timeout=5)
        cloud_pub.unregister()
        robot.close()
        node.shutdown()


# -- the VLM runs off the control thread ----------------------------------------------------
QUERY_S = 2.0  # how long the slow test VLM blocks
_query_log: list[dict[str, Any]] = []


class SlowVLM:
    """A VLM that blocks for QUERY_S and records on which thread it ran."""

    name = "slow_test_vlm"

    def query(self, request: VLMRequest) -> VLMReply:
        start = time.monotonic()
        time.sleep(QUERY_S)
        _query_log.append(
            {"start": start, "end": time.monotonic(), "thread": threading.current_thread().name}
        )
        return VLMReply(text="Move right with slow down", latency_s=time.monotonic() - start)


class OnePerson:
    """A detector that always sees one near person (box 150 px tall)."""

    def detect(self, obs: Observation) -> list[Detection]:
        return [Detection("person", (100.0, 40.0, 160.0, 190.0), 0.9)]


register_backend("slow_test_vlm")(lambda arg="", **options: SlowVLM())
register_detector("one_person_test")(lambda **options: OnePerson())


def test_a_slow_vlm_never_stalls_the_control_loop(ros_master: dict[str, str]) -> None:
    topics = _topics("b")
    config = RosNodeConfig(
        rate_hz=20.0, topics=topics, vlm="slow_test_vlm", detector="one_person_test"
    )
    policy = make_policy(config.policy, **config.policy_options())
    node = Ros1PolicyNode(config, policy=policy)
    cmd, advice = Inbox(topics.cmd_vel, Twist), Inbox(topics.advice, String)
    robot = FakeRobot(topics, RobotState(0.0, 0.0, 0.0, v=0.3))
    _query_log.clear()
    try:
        robot.goal((8.0, 0.0))
        answered = wait_for(
            lambda: (_advice(advice) or {}).get("active") and _advice(advice),
            "the VLM's advice",
            timeout=QUERY_S + WAIT_S,
        )
        assert answered["behavior"] == "Move right with slow down"
        assert answered["latency_s"] >= QUERY_S
        assert answered["w_h"] < 0  # right turns are negative yaw rates
        query = _query_log[0]
        assert query["thread"] != node.timer.name
        # while the VLM was blocked, the node kept commanding the robot
        during = [at for (at, _) in cmd.messages if query["start"] < at < query["end"]]
        assert len(during) >= 5, f"only {len(during)} commands while the VLM was busy"
    finally:
        robot.close()
        node.shutdown()


# -- the vsn-ros1 console script ----------------------------------------------------------
def vsn_ros1() -> str:
    script = Path(sys.executable).with_name("vsn-ros1")
    assert script.exists(), f"{script} missing: reinstall the package (pip install -e .)"
    return str(script)


def test_bad_parameters_stop_the_node_with_a_message(ros_master: dict[str, str]) -> None:
    done = subprocess.run(
        [vsn_ros1(), "__name:=vsn_bad", "_planner/alpah:=1"],
        env=ros_master, capture_output=True, text=True, timeout=NODE_START_S,
    )  # fmt: skip
    assert done.returncode == 2
    assert "unknown parameter(s) ['planner/alpah']" in done.stderr + done.stdout
    # the mistyped parameter is gone from the parameter server: the next start is not
    # refused for it (it stops on the bad rate instead, naming only that)
    assert not rospy.has_param("/vsn_bad/planner/alpah")
    done = subprocess.run(
        [vsn_ros1(), "__name:=vsn_bad", "_rate_hz:=0"],
        env=ros_master, capture_output=True, text=True, timeout=NODE_START_S,
    )  # fmt: skip
    assert done.returncode == 2 and "alpah" not in done.stderr + done.stdout
    assert not rospy.has_param("/vsn_bad/rate_hz")
    done = subprocess.run(
        [vsn_ros1(), "__name:=vsn_bad2", "_rate_hz:=0", "_vlm_options/base_url:=http://x"],
        env=ros_master, capture_output=True, text=True, timeout=NODE_START_S,
    )  # fmt: skip
    assert done.returncode == 2
    assert "rate_hz" in done.stderr + done.stdout and "unknown" not in done.stderr + done.stdout
    errors = [line for line in done.stderr.splitlines() if line.strip()]
    assert len(errors) == 1 and errors[0].startswith("error: "), done.stderr[-2000:]


def test_a_missing_api_key_or_weights_file_is_one_line(
    ros_master: dict[str, str], tmp_path: Path
) -> None:
    env = {k: v for k, v in ros_master.items() if k not in ("OPENAI_API_KEY", "OPENAI_BASE_URL")}
    for name, params, expected in (
        ("vsn_nokey", ["_vlm:=openai:gpt-4o", "_detector:=ground_truth"], "OPENAI_API_KEY"),
        ("vsn_noweights", ["_vlm:=oracle", f"_detector_options/weights:={tmp_path / 'no.pt'}"],
         "no.pt"),
    ):  # fmt: skip
        done = subprocess.run([vsn_ros1(), f"__name:={name}", *params], env=env,
                              capture_output=True, text=True, timeout=NODE_START_S)  # fmt: skip
        # (ultralytics may say first that it created its settings file)
        errors = [line for line in done.stderr.splitlines() if line.startswith("error:")]
        assert done.returncode == 2, done.stderr[-2000:]
        assert len(errors) == 1 and expected in errors[0], done.stderr[-2000:]
        assert done.stderr.rstrip().endswith(errors[0]) and "Traceback" not in done.stderr


# -- the simulator plays the robot over real ROS topics ---------------------------------------
EPISODE_WALL_S = 240.0  # bound on the whole episode in wall-clock time


def test_the_simulator_as_the_robot_reaches_the_goal(
    ros_master: dict[str, str], tmp_path: Path
) -> None:
    """The `vsn-ros1` node drives the simulated robot: the world publishes odometry, scans,
    camera frames and its ground truth, steps with each cmd_vel it receives, and the node's
    parameters come from the ROS parameter server."""
    from vlm_social_nav.sim.scenario import load_scenario
    from vlm_social_nav.sim.world import World

    name, topics = "vsn_sim", _topics("sim")
    scenario = load_scenario("frontal_approach")
    max_speed = 0.5
    rospy.set_param(
        f"/{name}",
        {
            "topics": {**topics.model_dump(), "truth": "/sim/truth"},
            "vlm": "oracle",
            "detector": "ground_truth",
            "sensor_timeout_s": 1.0,
            "goal_tolerance_m": scenario.robot.goal_tolerance,
            "planner": {"limits": {"max_speed": max_speed}},
        },
    )
    cmd, advice = Inbox(topics.cmd_vel, Twist), Inbox(topics.advice, String)
    pubs = {
        "odom": rospy.Publisher(topics.odom, Odometry, queue_size=1),
        "scan": rospy.Publisher(topics.scan, LaserScan, queue_size=1),
        "image": rospy.Publisher(topics.image, Image, queue_size=1),
        "truth": rospy.Publisher("/sim/truth", String, queue_size=1),
        "goal": rospy.Publisher(topics.goal, PoseStamped, queue_size=1, latch=True),
    }
    log = open(tmp_path / "node.log", "w")  # noqa: SIM115 (closed below)
    node = subprocess.Popen(
        [vsn_ros1(), f"__name:={name}"], env=ros_master, stdout=log, stderr=subprocess.STDOUT
    )
    world = World(scenario)
    try:
        obs = world.reset(seed=0)
        wait_for(
            lambda: (
                node.poll() is not None
                or (pubs["odom"].get_num_connections() > 0 and cmd.sub.get_num_connections() > 0)
            ),
            "the node to come up",
            timeout=NODE_START_S,
        )
        assert node.poll() is None, (tmp_path / "node.log").read_text()[-3000:]
        pubs["goal"].publish(messages.fill_pose(PoseStamped(), world.goal, 0.0, "odom"))
        deadline = time.monotonic() + EPISODE_WALL_S
        commands = []

        def publish_sensors(obs: Observation) -> float:
            t, sent = rospy.get_time(), time.monotonic()
            pubs["odom"].publish(
                messages.fill_odom(Odometry(), obs.state, t, "odom", "base_footprint")
            )
            pubs["scan"].publish(messages.fill_scan(LaserScan(), obs.scan, t, "base_footprint"))
            pubs["truth"].publish(
                String(data=convert.truth_to_json(obs.scene, obs.truth.from_projection()))
            )
            pubs["image"].publish(messages.fill_image(Image(), obs.image(), t, "camera"))
            return sent

        while not (world.at_goal() or world.collision() or world.timed_out()):
            assert time.monotonic() < deadline, "episode took too long in wall-clock time"
            assert node.poll() is None, (tmp_path / "node.log").read_text()[-3000:]
            sent = publish_sensors(obs)
            reply = wait_for(lambda sent=sent: cmd.since(sent + 0.02), "the node's cmd_vel")[-1]
            commands.append((reply.linear.x, reply.angular.z))
            obs = world.step(Command(reply.linear.x, reply.angular.z))
        assert world.at_goal() and not world.collision()
        assert max(v for v, _ in commands) <= max_speed + 1e-9  # read from the parameter server
        answers = [json.loads(m.data) for m in advice.since(0)]
        assert any(a.get("active") and a["behavior"].startswith("Move ") for a in answers)
        for _ in range(50):  # the robot at the goal keeps reporting: the node stops it
            publish_sensors(obs)
            time.sleep(0.1)
            if (_advice(advice) or {}).get("reason") == "goal_reached":
                break
        assert _advice(advice)["reason"] == "goal_reached"
        assert cmd.last().linear.x == 0.0 and cmd.last().angular.z == 0.0
    finally:
        world.close()
        node.send_signal(signal.SIGINT)
        try:
            node.wait(timeout=15)
        except subprocess.TimeoutExpired:
            node.kill()
            node.wait(timeout=10)
        log.close()
        for pub in pubs.values():
            pub.unregister()
