"""`vsn replay-bag`: the whole vlm_social_nav policy, tick by tick, on a recorded ROS bag.

A teleoperated bag (SCAND-style: camera image, laser scan or a 3D lidar's point cloud
flattened to a planar scan, odometry and the operator's velocity command) is played through
the policy as if the robot were driving: at every tick of `dt` seconds of bag time the policy
sees the latest image, scan and odometry, the detector looks at the image, the advisor may
ask the VLM, and the planner proposes a command. That command is written beside the command
the human gave at that moment, and the run is
summarised by how often the two agree.

Choices where the data say nothing:
- Goal: a bag has none, so the goal of each tick is where the robot actually was
  `goal_lookahead_s` later (the odometry pose then, or the last pose): the planner is asked to
  go where the human went, and the comparison is about how it gets there.
- Obstacles: the latest scan (if not older than `max_staleness_s`), placed in the odometry
  frame with the pose of that tick (the scan is taken to be at the base's origin).
- The advisor runs in its "simulated" mode on bag time: a VLM answer is used `latency_s` of
  bag time after the query, as the robot would have received it; the replay is reproducible.
- Agreement: direction is left / straight / right from the angular velocity (|w| below
  `straight_threshold` is straight); speed compares linear velocities within
  `speed_tolerance`, and as a class (stop, slow down, constant, speed up, relative to the
  odometry's current speed) so the VLM's own answer can be compared with the human too.

Streams are read in one time-ordered pass (the odometry in a first, small pass for the goals),
so a long bag is not held in memory. Messages are converted by `data.bags` with
`data.messages`, exactly as the live ROS nodes convert them (scan ranges outside
[range_min, range_max] dropped, the same image encodings); camera frames, raw
`sensor_msgs/Image` or `sensor_msgs/CompressedImage` (SCAND's cameras, JPEG / PNG), are
decoded only when the policy looks at them.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ConfigDict, Field

from vlm_social_nav.data.bags import (
    COMPRESSED_IMAGE_MSGTYPE,
    MSGTYPES,
    TopicMap,
    list_topics,
    read_bag,
    read_streams,
)
from vlm_social_nav.data.clouds import CloudConfig
from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.io import write_json_atomic, write_lines_atomic
from vlm_social_nav.policies.base import Policy
from vlm_social_nav.types import SPEEDS, Command, LaserScan, Observation, RobotState, robot_to_world

# SCAND's Jackal bags (names as published with the dataset; check yours with `--list`).
SCAND_JACKAL_TOPICS = (
    "image=/camera/rgb/image_raw/compressed,odom=/jackal_velocity_controller/odom,"
    "cmd_vel=/cmd_vel,scan=/scan"
)
IMAGE_MSGTYPES = (MSGTYPES["image"], COMPRESSED_IMAGE_MSGTYPE)  # raw and compressed frames
STAMP_EPS_S = 1e-6  # a message stamped within this of a tick belongs to it [s]


class BagReplayConfig(FiniteModel):
    """Ticking, goals and agreement thresholds of a bag replay."""

    model_config = ConfigDict(extra="forbid")

    dt: float = Field(0.1, gt=0, description="replay tick = the policy's control period [s]")
    goal_lookahead_s: float = Field(
        3.0, gt=0, description="the goal is the recorded pose this much later [s]"
    )
    start_s: float = Field(0.0, ge=0, description="skip this much of the bag's start [s]")
    duration_s: float | None = Field(None, gt=0, description="replay at most this long [s]")
    max_staleness_s: float = Field(
        0.5, gt=0, description="older image, scan or command messages are not used [s]"
    )
    straight_threshold: float = Field(0.1, ge=0, description="|w| below this is 'straight' [rad/s]")
    speed_tolerance: float = Field(
        0.1, ge=0, description="two speeds within this agree; also the 'constant' band [m/s]"
    )
    stop_threshold: float = Field(0.05, ge=0, description="a speed below this is 'stop' [m/s]")
    cloud: CloudConfig = Field(
        default_factory=CloudConfig,
        description="flattening of a PointCloud2 scan topic (a 3D lidar) to a planar scan",
    )


@dataclass
class ReplayTick:
    """One tick of the replay: where the robot was, what the policy did, what the human did."""

    t: float  # bag time since the bag's first message [s]
    x: float  # odometry pose [m]
    y: float
    theta: float  # [rad]
    v: float  # odometry velocity [m/s]
    w: float  # [rad/s]
    goal: tuple[float, float]  # the recorded pose goal_lookahead_s later [m]
    plan_v: float  # the planner's command [m/s]
    plan_w: float  # [rad/s]
    human_v: float | None  # the recorded teleoperation command, None when none is recent
    human_w: float | None
    has_image: bool = False
    has_scan: bool = False
    detections: list[dict[str, Any]] = field(default_factory=list)
    advice: dict[str, Any] | None = None
    queries: list[dict[str, Any]] = field(default_factory=list)


# Called once per replay tick: (obs, command, policy, tick), as the episode runner's observer.
ReplayObserver = Callable[[Observation, Command, Policy, ReplayTick], None]


# -- agreement (pure functions) ---------------------------------------------------------------


def direction_class(w: float, straight_threshold: float) -> str:
    """left / straight / right from an angular velocity [rad/s] (w > 0 turns left)."""
    if abs(w) < straight_threshold:
        return "straight"
    return "left" if w > 0 else "right"


def speed_class(v_cmd: float, v_now: float, tolerance: float, stop_threshold: float) -> str:
    """The VLM's speed vocabulary for a commanded speed relative to the current one."""
    if abs(v_cmd) < stop_threshold:
        return "stop"
    if v_cmd < v_now - tolerance:
        return "slow down"
    if v_cmd > v_now + tolerance:
        return "speed up"
    return "constant"


def _rate(hits: list[bool]) -> float | None:
    return float(np.mean(hits)) if hits else None


def agreement(ticks: Sequence[ReplayTick], config: BagReplayConfig) -> dict[str, Any]:
    """How the planner's commands and the VLM's advice compare with the human's commands."""
    c = config
    with_human = [k for k in ticks if k.human_v is not None and k.human_w is not None]

    def compare(subset: list[ReplayTick]) -> dict[str, Any]:
        dv = [abs(k.plan_v - k.human_v) for k in subset]
        dw = [abs(k.plan_w - k.human_w) for k in subset]
        return {
            "ticks": len(subset),
            "direction_agreement": _rate([
                direction_class(k.plan_w, c.straight_threshold)
                == direction_class(k.human_w, c.straight_threshold) for k in subset
            ]),
            "speed_agreement": _rate([d <= c.speed_tolerance for d in dv]),
            "speed_class_agreement": _rate([
                speed_class(k.plan_v, k.v, c.speed_tolerance, c.stop_threshold)
                == speed_class(k.human_v, k.v, c.speed_tolerance, c.stop_threshold)
                for k in subset
            ]),
            "mean_abs_dv": float(np.mean(dv)) if dv else None,
            "mean_abs_dw": float(np.mean(dw)) if dw else None,
        }  # fmt: skip

    advised = [k for k in with_human if k.advice and k.advice.get("behavior")]
    advice_direction = [
        k.advice["behavior"]["direction"] == direction_class(k.human_w, c.straight_threshold)
        for k in advised
    ]
    advice_speed = [
        k.advice["behavior"]["speed"]
        == speed_class(k.human_v, k.v, c.speed_tolerance, c.stop_threshold)
        for k in advised
    ]
    human_speeds = [speed_class(k.human_v, k.v, c.speed_tolerance, c.stop_threshold)
                    for k in with_human]  # fmt: skip
    return {
        "ticks": len(ticks),
        "ticks_with_human_command": len(with_human),
        "ticks_with_advice": sum(1 for k in ticks if k.advice),
        "planner_vs_human": compare(with_human),
        "planner_vs_human_with_advice": compare(advised),
        "advice_vs_human": {
            "ticks": len(advised),
            "direction_agreement": _rate(advice_direction),
            "speed_class_agreement": _rate(advice_speed),
        },
        "human_speed_classes": {s: human_speeds.count(s) for s in SPEEDS},
    }


# -- reading the bag --------------------------------------------------------------------------


def check_topics(path: Path, topics: TopicMap) -> dict[str, str]:
    """Message type per needed stream; ValueError listing the bag's topics when one is missing.

    Odometry and the command are required, the image and the scan are used when present.
    """
    try:
        available = list_topics(path)
    except Exception as exc:
        raise ValueError(f"cannot read bag {path}: {exc}") from exc
    found = {}
    for kind in ("odom", "cmd_vel", "image", "scan"):
        name = getattr(topics, kind)
        if name in available:
            found[kind] = available[name][0]
    missing = [k for k in ("odom", "cmd_vel") if k not in found]
    if missing:
        listing = ", ".join(f"{n} ({t})" for n, (t, _) in sorted(available.items()))
        raise ValueError(
            f"bag {path}: no {' or '.join(f'{k} topic {getattr(topics, k)!r}' for k in missing)}"
            f"; map them with --topics KIND=/topic,...; the bag has: {listing}"
        )
    if "image" in found and found["image"] not in IMAGE_MSGTYPES:
        raise ValueError(
            f"bag {path}: image topic {topics.image!r} is {found['image']}; supported are "
            f"{' and '.join(IMAGE_MSGTYPES)}"
        )
    return found


def pose_at(times: np.ndarray, states: list[RobotState], t: float) -> tuple[float, float]:
    """The recorded (x, y) at the first odometry stamp >= t (the last one past the end)."""
    i = min(int(np.searchsorted(times, t)), len(states) - 1)
    return states[i].x, states[i].y


# -- the replay -------------------------------------------------------------------------------


def replay_bag(
    path: str | Path,
    policy: Policy,
    topics: TopicMap | None = None,
    config: BagReplayConfig | None = None,
    max_ticks: int | None = None,
    observer: ReplayObserver | None = None,
) -> tuple[list[ReplayTick], dict[str, Any]]:
    """Run `policy` on every tick of the bag; return the ticks and the agreement summary.

    `observer` is called once per tick with (obs, command, policy, tick), as
    `eval.runner.EpisodeRunner` calls its observer (`vsn replay-bag --rerun`).
    """
    p = Path(path)
    if not p.exists():
        raise ValueError(f"bag {p} does not exist")
    topics = topics or TopicMap()
    c = config or BagReplayConfig()
    types = check_topics(p, topics)

    odom_streams = read_streams(p, topics, kinds=["odom"])
    odom_times, odom_states = odom_streams.get("odom")
    if not len(odom_states):
        raise ValueError(f"bag {p}: odometry topic {topics.odom!r} has no messages")

    kinds = ["odom", "cmd_vel"] + [k for k in ("scan", "image") if k in types]
    messages = read_bag(p, topics, kinds=kinds, cloud=c.cloud, lazy_images=True)

    latest: dict[str, tuple[float, Any]] = {}  # kind -> (stamp, value) of the newest message
    ticks: list[ReplayTick] = []
    t_bag0 = t_first = t_next = t_end = math.nan
    k = 0  # tick index: tick k is at t_first + k * dt (no drift from adding dt up)
    policy.reset()

    def done() -> bool:
        return t_next > t_end or (max_ticks is not None and len(ticks) >= max_ticks)

    def run_tick() -> None:
        if "odom" in latest:  # no pose yet: nothing to plan from
            tick = _tick(t_next, t_bag0, latest, policy, c, odom_times, odom_states, observer)
            ticks.append(tick)

    for msg in messages:
        if math.isnan(t_bag0):
            t_bag0 = msg.t
            t_first = t_next = t_bag0 + c.start_s
            t_end = t_first + c.duration_s + STAMP_EPS_S if c.duration_s is not None else math.inf
        while msg.t > t_next + STAMP_EPS_S and not done():  # a tick sees messages up to its time
            run_tick()
            k += 1
            t_next = t_first + k * c.dt
        if done():
            break
        latest[msg.kind] = (msg.t, msg.data)
    else:
        if not math.isnan(t_next) and not done():
            run_tick()  # the last messages of the bag
    summary = agreement(ticks, c)
    summary["policy"] = policy.stats()
    return ticks, summary


def _fresh(latest: dict[str, tuple[float, Any]], kind: str, t: float, max_age: float) -> Any:
    if kind not in latest:
        return None
    stamp, data = latest[kind]
    return data if t - stamp <= max_age + STAMP_EPS_S else None


def _tick(
    t: float,
    t_bag0: float,
    latest: dict[str, tuple[float, Any]],
    policy: Policy,
    c: BagReplayConfig,
    odom_times: np.ndarray,
    odom_states: list[RobotState],
    observer: ReplayObserver | None = None,
) -> ReplayTick:
    state: RobotState = latest["odom"][1]
    goal = pose_at(odom_times, odom_states, t + c.goal_lookahead_s)
    scan: LaserScan | None = _fresh(latest, "scan", t, c.max_staleness_s)
    obstacles = robot_to_world(scan.points(), state) if scan is not None else np.zeros((0, 2))
    render: Callable[[], np.ndarray] | None = _fresh(latest, "image", t, c.max_staleness_s)
    obs = Observation(t=t - t_bag0, state=state, goal=goal, scan=scan, obstacles=obstacles,
                      render=render)  # fmt: skip
    command: Command = policy.act(obs)
    human: Command | None = _fresh(latest, "cmd_vel", t, c.max_staleness_s)
    info = policy.step_info()
    tick = ReplayTick(
        t=round(t - t_bag0, 6), x=state.x, y=state.y, theta=state.theta, v=state.v, w=state.w,
        goal=goal, plan_v=float(command.v), plan_w=float(command.w),
        human_v=None if human is None else human.v, human_w=None if human is None else human.w,
        has_image=render is not None, has_scan=scan is not None,
        detections=[d.to_dict() for d in info.detections],
        advice=None if info.advice is None else info.advice.to_dict(),
        queries=[q.to_dict() for q in info.queries],
    )  # fmt: skip
    if observer is not None:
        observer(obs, command, policy, tick)
    return tick


def save_replay(ticks: Sequence[ReplayTick], summary: dict[str, Any], out_dir: str | Path) -> None:
    """DIR/ticks.jsonl (one tick per line) and DIR/summary.json, each written atomically."""
    out = Path(out_dir)
    write_lines_atomic(
        out / "ticks.jsonl", [json.dumps(asdict(k), default=_json_default) for k in ticks]
    )
    write_json_atomic(out / "summary.json", summary, default=_json_default, newline=False)


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
