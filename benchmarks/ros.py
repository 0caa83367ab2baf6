"""Cost of the ROS node's per-message and per-tick work, without ROS in the loop.

Times the conversions each callback does (a 360-beam LaserScan, a VLP-16-sized PointCloud2
flattened to a scan, a 640x480 camera frame decoded when the VLM asks for it) and one control
tick of `PolicyAdapter` driving the `vlm_social_nav` policy (default planner, a person in
view, a VLM answering at once on the advisor's worker thread) including the marker lines.
Messages are `rosbags` ROS 2 dataclasses, read by attribute exactly as rospy/rclpy messages.

The control tick over each middleware, in the same run (`control_tick`): ROS 2 (rclpy, Fast
DDS, localhost discovery; run with the ROS 2 virtualenv's python, $VSN_ROS2_PYTHON or
.venv-ros2/bin/python, in subprocesses) beside ROS 1 (rospy, a roscore started here on
127.0.0.1). benchmarks/ros_tick.py says exactly what is timed: a robot process publishes
odometry, a 360-beam scan and a 320x240 rgb8 frame and times until the cmd_vel arrives; the
controller process (ROS 2: the node itself; ROS 1: the node's conversions and PolicyAdapter
rebuilt) ticks the vlm_social_nav policy (oracle VLM, ground_truth detector with no truth
relayed: no detections, no VLM query) and publishes cmd_vel and the advice. `*_echo`: the
same robot against a controller that answers at once, converting nothing (the middleware's
floor). A middleware that is not installed is reported as skipped.

Prints one JSON object (median and p90 in milliseconds, and the machine).

    .venv/bin/python benchmarks/ros.py [--repeat 200] [--ticks 100]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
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


HERE = Path(__file__).resolve().parent
RUN_S = 300.0  # bound on one middleware's control-tick run [s]


def ros2_python() -> Path | None:
    """The ROS 2 virtualenv's python ($VSN_ROS2_PYTHON, else .venv-ros2), None if absent."""
    given = os.environ.get("VSN_ROS2_PYTHON")
    path = Path(given) if given else HERE.parent / ".venv-ros2" / "bin" / "python"
    return path if path.exists() else None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _start_roscore(tmp: Path) -> tuple[subprocess.Popen, dict[str, str]]:
    """A roscore on 127.0.0.1 without rosout (as tests/test_ros1_node.py starts it)."""
    etc = tmp / "etc"
    shutil.copytree("/etc/ros", etc)
    core_xml = (etc / "roscore.xml").read_text()
    (etc / "roscore.xml").write_text(re.sub(r"\s*<node pkg=\"rosout\"[^>]*/>", "", core_xml))
    port = _free_port()
    env = {"ROS_MASTER_URI": f"http://127.0.0.1:{port}", "ROS_IP": "127.0.0.1",
           "ROS_HOME": str(tmp / "home"), "ROS_LOG_DIR": str(tmp / "log"),
           "ROS_ETC_DIR": str(etc)}  # fmt: skip
    log = open(tmp / "roscore.log", "w")  # noqa: SIM115 (the process holds it)
    core = subprocess.Popen(["roscore", "-p", str(port)], stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True, env={**os.environ, **env})  # fmt: skip
    return core, env


def control_tick(middleware: str, ticks: int, role: str = "controller") -> dict[str, object]:
    """Robot and controller (`role` "controller", or "echo": the middleware's floor)
    processes of benchmarks/ros_tick.py over `middleware`."""
    python = Path(sys.executable) if middleware == "ros1" else ros2_python()
    if python is None:
        return {"skipped": "no ROS 2 python: set $VSN_ROS2_PYTHON or run `make test`"}
    if middleware == "ros1" and shutil.which("roscore") is None:
        return {"skipped": "no roscore: `make system-deps` installs Debian's ros-core"}
    src = str(HERE.parent / "src")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([src, os.environ.get("PYTHONPATH", "")])}
    core = None
    with tempfile.TemporaryDirectory() as tmp:
        if middleware == "ros1":
            core, ros_env = _start_roscore(Path(tmp))
            env.update(ros_env)
        else:
            env.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                       ROS_DOMAIN_ID=str(100 + os.getpid() % 100))  # fmt: skip
        script = [str(python), str(HERE / "ros_tick.py")]
        try:
            ctl = subprocess.Popen([*script, role, middleware, "--ticks", str(ticks)],
                                   env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                   text=True)  # fmt: skip
            robot = subprocess.run([*script, "robot", middleware, "--ticks", str(ticks)],
                                   env=env, capture_output=True, text=True, timeout=RUN_S,
                                   check=False)  # fmt: skip
            try:
                _, ctl_err = ctl.communicate(timeout=RUN_S if robot.returncode == 0 else 5.0)
            except subprocess.TimeoutExpired:  # the robot gave up: the controller waits on
                ctl.kill()
                _, ctl_err = ctl.communicate()
        finally:
            if core is not None:
                os.killpg(core.pid, signal.SIGINT)
                core.wait(timeout=10)
    if robot.returncode != 0:
        return {"error": (robot.stderr or robot.stdout).strip().splitlines()[-1:],
                "controller": ctl_err.strip().splitlines()[-1:]}  # fmt: skip
    controller = json.loads(ctl_err.strip().splitlines()[-1])
    return {**json.loads(robot.stdout.strip().splitlines()[-1]), "controller": controller}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=200, help="timed repetitions")
    parser.add_argument("--ticks", type=int, default=100, help="timed control ticks per ROS")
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
    results["control_tick"] = {
        f"{m}{suffix}": control_tick(m, args.ticks, role)
        for m in ("ros2", "ros1")
        for suffix, role in (("", "controller"), ("_echo", "echo"))
    }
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
                "load_average_1min": os.getloadavg()[0],
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
