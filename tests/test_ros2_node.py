"""The ROS 2 node over real topics: rclpy from the `.[ros2]` wheels, Fast DDS, in processes.

The wheels live in a virtualenv of their own (`.venv-ros2`, made by `make test`; its python is
$VSN_ROS2_PYTHON): installed beside ROS 1's Debian packages they would shadow them (both ship
`std_msgs`, `sensor_msgs`, ...). So this pytest process starts the node
(`python -m vlm_social_nav.ros.ros2_node --ros-args --params-file <shipped ros2_params.yaml>`)
and the robot (tests/ros2_robot.py) in that virtualenv, both running this checkout's sources,
and asserts on what the robot saw. Discovery stays on this machine
(ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) in a ROS_DOMAIN_ID of this test run's own; every
wait is bounded.
"""

from __future__ import annotations

import importlib.util
import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
import types
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

import vlm_social_nav
from vlm_social_nav.ros.params import ROS2_PARAMS_FILE

REPO = Path(__file__).resolve().parents[1]
ROBOT = Path(__file__).with_name("ros2_robot.py")
SRC = Path(vlm_social_nav.__file__).resolve().parents[1]  # the sources under test
NODE_START_S = 90.0  # bound on the node's start-up (imports, policy, discovery) [s]
SAFETY_S = 180.0  # bound on the scripted safety sequence [s]
EPISODE_S = 300.0  # bound on the whole simulated episode [s]
STOP_S = 15.0  # bound on a node's exit after a signal [s]
# a domain of this run's own, within the range whose ports are valid on localhost (0..101)
DOMAIN_ID = str(10 + os.getpid() % 90)


@pytest.fixture(scope="module")
def ros2_python() -> str:
    """The ROS 2 virtualenv's python: $VSN_ROS2_PYTHON (set by `make test`, which creates it)
    or .venv-ros2/bin/python."""
    given = os.environ.get("VSN_ROS2_PYTHON")
    python = Path(given or REPO / ".venv-ros2" / "bin" / "python")
    if not python.exists():
        if given:
            pytest.fail(f"$VSN_ROS2_PYTHON={given} does not exist: run `make test`")
        pytest.skip("no ROS 2 virtualenv (.venv-ros2): `make test` creates it")
    return str(python)


@pytest.fixture
def ros2_env(tmp_path: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("ROS_", "VIRTUAL_ENV"))}
    env.update(
        PYTHONPATH=str(SRC),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        ROS_DOMAIN_ID=DOMAIN_ID,
        ROS_HOME=str(tmp_path / "ros_home"),
        ROS_LOG_DIR=str(tmp_path / "ros_log"),
        PYTHONUNBUFFERED="1",
    )
    return env


class Proc:
    """A process with its output in a log file (and stdout lines in a queue if asked)."""

    def __init__(self, cmd: list[str], env: dict[str, str], log: Path, lines: bool = False):
        self.log_path = log
        self.lines: queue.Queue[str] = queue.Queue()
        self._log = open(log, "w")  # noqa: SIM115 (closed in stop())
        self.proc = subprocess.Popen(
            cmd,
            env=env,
            stdout=subprocess.PIPE if lines else self._log,
            stderr=self._log,
            text=True,
        )
        if lines:
            threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.put(line.strip())

    def wait_line(self, text: str, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                if self.lines.get(timeout=0.2) == text:
                    return
            except queue.Empty:
                assert self.proc.poll() is None, f"exited early: {self.output()}"
        raise AssertionError(f"no {text!r} within {timeout} s: {self.output()}")

    def output(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text()[-3000:]

    def stop(self, sig: int = signal.SIGTERM, timeout: float = STOP_S) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            rc = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=10)
            rc = -9
        self._log.close()
        return rc


@pytest.fixture
def procs() -> Iterator[list[Proc]]:
    """Processes a test starts; any still running at the end are stopped."""
    started: list[Proc] = []
    yield started
    for p in reversed(started):
        p.stop(signal.SIGKILL, timeout=10)


def node_cmd(python: str, *params: str, module: list[str] | None = None) -> list[str]:
    """The node with the shipped parameters file, then `-p NAME:=VALUE` overrides."""
    cmd = [python, *(module or ["-m", "vlm_social_nav.ros.ros2_node"])]
    cmd += ["--ros-args", "--params-file", str(ROS2_PARAMS_FILE)]
    for p in params:
        cmd += ["-p", p]
    return cmd


def run_robot(python: str, env: dict[str, str], out: Path, timeout: float, *args: str) -> dict:
    done = subprocess.run(
        [python, str(ROBOT), *args, "--out", str(out)],
        env=env, capture_output=True, text=True, timeout=timeout,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(out.read_text())


def test_the_simulator_as_the_robot_reaches_the_goal(
    ros2_python: str, ros2_env: dict[str, str], tmp_path: Path, procs: list[Proc]
) -> None:
    """The world publishes odometry, scan, camera and ground truth and steps with each cmd_vel;
    the node (shipped parameters, oracle VLM, ground-truth detector, max speed 0.5 m/s) brings
    it to the goal, with advice and markers on their topics, then stops it."""
    node = Proc(
        node_cmd(ros2_python, "vlm:=oracle", "detector:=ground_truth",
                 "topics.truth:=/sim/truth", "goal_tolerance_m:=0.3",  # the scenario's
                 "planner.limits.max_speed:=0.5", "rate_hz:=20.0"),
        ros2_env, tmp_path / "node.log",
    )  # fmt: skip
    procs.append(node)
    result = run_robot(ros2_python, ros2_env, tmp_path / "sim.json", EPISODE_S,
                       "sim", "--scenario", "frontal_approach", "--seed", "0",
                       "--truth", "/sim/truth")  # fmt: skip
    assert result["at_goal"] and not result["collision"] and not result["timed_out"]
    assert 0.0 < result["max_v"] <= 0.5 + 1e-9  # the -p override of the params file
    # the oracle advised, right-hand rule: on the right or straight (once the person is aside:
    # which of them depends on the node's real-time tick), never left
    assert result["behaviors"]
    assert not [b for b in result["behaviors"] if b.startswith("Move left")]
    assert result["last_reason"] == "goal_reached"
    assert result["last_cmd"] == [0.0, 0.0]
    # each MarkerArray: a DELETEALL, at most max_markers (50) candidates, the chosen one
    assert result["marker_arrays"] > 0 and result["max_markers_per_array"] <= 52
    assert node.stop(signal.SIGINT) == 0, node.output()


def test_safety_rules_command_zero_velocity(
    ros2_python: str, ros2_env: dict[str, str], tmp_path: Path, procs: list[Proc]
) -> None:
    node = Proc(node_cmd(ros2_python, "policy:=dwa", "rate_hz:=20.0"), ros2_env,
                tmp_path / "node.log")  # fmt: skip
    procs.append(node)
    result = run_robot(ros2_python, ros2_env, tmp_path / "safety.json", SAFETY_S, "safety")
    for phase in ("no_goal", "stale_scan", "stale_odom", "goal_reached"):
        seen = result[phase]
        assert seen["reasons"] == [phase], (phase, seen["reasons"])
        assert seen["cmds"] and all(c == [0.0, 0.0] for c in seen["cmds"]), phase
    for phase in ("policy", "policy_again"):  # the DWA drives on fresh data and a goal
        seen = result[phase]
        assert seen["reasons"] == ["policy"] and any(v > 0.0 for v, _ in seen["cmds"]), phase
    # the default sensor_timeout_s is 0.5 s: a stale sensor is noticed after about that, not
    # before it and not after a timeout several times longer. Wall time on a machine that may
    # be loaded (CI: once 2.47 s, the node's or the robot's thread held up; 0.5-0.7 s usual),
    # so the bound has 4 s of slack; how fast a tick is belongs to benchmarks/ros.py
    assert 0.3 <= result["stale_scan"]["after_s"] <= 0.5 + 4.0
    assert node.stop() == 0, node.output()


def test_a_failing_policy_commands_zero_velocity(
    ros2_python: str, ros2_env: dict[str, str], tmp_path: Path, procs: list[Proc]
) -> None:
    node = Proc(
        node_cmd(ros2_python, "policy:=test_failing", module=[str(ROBOT), "failing-node"]),
        ros2_env, tmp_path / "node.log",
    )  # fmt: skip
    robot = Proc([ros2_python, str(ROBOT), "stream", "--announce", "policy_error",
                  "--out", str(tmp_path / "stream.json")], ros2_env, tmp_path / "robot.log",
                 lines=True)  # fmt: skip
    procs += [node, robot]
    robot.wait_line("policy_error", NODE_START_S)
    time.sleep(0.5)
    assert robot.stop() == 0, robot.output()
    result = json.loads((tmp_path / "stream.json").read_text())
    assert "policy_error" in result["reasons"]
    assert set(result["reasons"]) <= {"no_goal", "policy_error"}  # never "policy"
    assert result["cmds"] and all(c[1:] == [0.0, 0.0] for c in result["cmds"])
    assert node.stop() == 0, node.output()
    assert "the policy broke" in node.output()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_stops_the_robot_before_the_node_ends(
    ros2_python: str, ros2_env: dict[str, str], tmp_path: Path, procs: list[Proc], sig: int
) -> None:
    node = Proc(node_cmd(ros2_python, "policy:=dwa", "rate_hz:=20.0"), ros2_env,
                tmp_path / "node.log")  # fmt: skip
    robot = Proc([ros2_python, str(ROBOT), "stream", "--announce", "policy",
                  "--out", str(tmp_path / "stream.json")], ros2_env, tmp_path / "robot.log",
                 lines=True)  # fmt: skip
    procs += [node, robot]
    robot.wait_line("policy", NODE_START_S)
    time.sleep(0.5)  # driving
    signalled = time.monotonic()  # CLOCK_MONOTONIC: the same clock in the robot's process
    assert node.stop(sig) == 0, node.output()
    time.sleep(0.5)
    assert robot.stop() == 0, robot.output()
    cmds = json.loads((tmp_path / "stream.json").read_text())["cmds"]
    before = [c for c in cmds if c[0] < signalled]
    after = [c for c in cmds if c[0] >= signalled]
    assert any(v > 0.0 for _, v, _ in before)  # it was driving
    assert after and after[-1][1:] == [0.0, 0.0], after  # and the last word was stop
    assert "could not publish" not in node.output() and "not acknowledged" not in node.output()


def test_bad_parameters_stop_the_node_with_one_line(
    ros2_python: str, ros2_env: dict[str, str]
) -> None:
    done = subprocess.run(node_cmd(ros2_python, "rate_hz:=0.0"), env=ros2_env,
                          capture_output=True, text=True, timeout=NODE_START_S)  # fmt: skip
    assert done.returncode == 2
    errors = [line for line in done.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "rate_hz" in errors[0], done.stderr[-2000:]


def test_the_launch_file_starts_the_tested_command(monkeypatch: pytest.MonkeyPatch) -> None:
    """No `launch` wheel exists, so the launch file is loaded against stand-ins of the three
    `launch` names it uses: its process is the command the tests above run, with the shipped
    parameters file by default. (Against the real `launch` package: untested, docs/ros.md.)"""

    class Recorded:
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            self.args, self.kwargs = args, kwargs

    class Config(Recorded):
        def __eq__(self, other: object) -> bool:
            return isinstance(other, Config) and other.args == self.args

    stand_ins = {
        "launch": {"LaunchDescription": type("LaunchDescription", (Recorded,), {})},
        "launch.actions": {
            "DeclareLaunchArgument": type("DeclareLaunchArgument", (Recorded,), {}),
            "ExecuteProcess": type("ExecuteProcess", (Recorded,), {}),
        },
        "launch.substitutions": {"LaunchConfiguration": Config},
    }
    for name, attrs in stand_ins.items():
        module = types.ModuleType(name)
        module.__dict__.update(attrs)
        monkeypatch.setitem(sys.modules, name, module)
    path = ROS2_PARAMS_FILE.with_name("vlm_social_nav.launch.py")
    spec = importlib.util.spec_from_file_location("vsn_launch", path)
    launch_file = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(launch_file)

    (*arguments, process) = launch_file.generate_launch_description().args[0]
    defaults = {a.args[0]: a.kwargs["default_value"] for a in arguments}
    assert defaults == {"params_file": str(ROS2_PARAMS_FILE), "use_sim_time": "false",
                        "cmd_vel": "/cmd_vel"}  # fmt: skip
    cmd = process.kwargs["cmd"]
    assert cmd[:4] == [sys.executable, "-m", "vlm_social_nav.ros.ros2_node", "--ros-args"]
    assert cmd[4:8] == ["-r", "__node:=vlm_social_nav", "--params-file", Config("params_file")]
    assert cmd[8:] == ["-p", ["use_sim_time:=", Config("use_sim_time")],
                       "-p", ["topics.cmd_vel:=", Config("cmd_vel")]]  # fmt: skip
