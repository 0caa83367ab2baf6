"""Value types shared by every part of vlm_social_nav.

This module imports nothing else of the package: the planner, the social module, the
simulator, the policies and the ROS adapters all speak in these types.

Frames: the world frame is x east, y north, theta counter-clockwise from +x [rad]. The robot
frame is x forward, y left. Angular velocity w > 0 turns left.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol, runtime_checkable

import numpy as np

Direction = Literal["left", "straight", "right"]
Speed = Literal["slow down", "speed up", "constant", "stop"]
DetectionKind = Literal["person", "gesture", "door"]

PedestrianEventKind = Literal["walk", "resume", "arrived", "wait", "gesture", "wave"]
QueryEventKind = Literal[
    "query_started",
    "query_answered",
    "query_failed",
    "query_superseded",
    "advice_expired",
    "advice_dropped",
]

DIRECTIONS: tuple[Direction, ...] = ("left", "straight", "right")
SPEEDS: tuple[Speed, ...] = ("slow down", "speed up", "constant", "stop")
DETECTION_KINDS: tuple[DetectionKind, ...] = ("person", "gesture", "door")
PEDESTRIAN_EVENT_KINDS: tuple[PedestrianEventKind, ...] = (
    "walk",
    "resume",
    "arrived",
    "wait",
    "gesture",
    "wave",
)
QUERY_EVENT_KINDS: tuple[QueryEventKind, ...] = (
    "query_started",
    "query_answered",
    "query_failed",
    "query_superseded",
    "advice_expired",
    "advice_dropped",
)


def _drop_none(data: dict[str, Any], keep: tuple[str, ...] = ()) -> dict[str, Any]:
    """`data` without the keys whose value is None (except those in `keep`)."""
    return {k: v for k, v in data.items() if v is not None or k in keep}


@dataclass(frozen=True)
class RobotState:
    """Pose and velocity of a unicycle robot in the world frame."""

    x: float  # [m]
    y: float  # [m]
    theta: float  # heading [rad]
    v: float = 0.0  # linear velocity [m/s]
    w: float = 0.0  # angular velocity [rad/s], > 0 turns left


@dataclass(frozen=True)
class Command:
    """A velocity command for a unicycle robot (geometry_msgs/Twist linear.x, angular.z)."""

    v: float  # linear velocity [m/s]
    w: float  # angular velocity [rad/s], > 0 turns left


@dataclass(frozen=True)
class RobotLimits:
    """Kinematic limits of the robot. Defaults: TurtleBot 2 (Kobuki base).

    Sources: Kobuki's published specification gives a maximum translational velocity of
    0.70 m/s, a maximum rotational velocity of 180 deg/s with gyro performance degrading above
    110 deg/s (so 110 deg/s = 1.92 rad/s is used), and a 354 mm body diameter (TurtleBot 2:
    354 x 354 x 420 mm). The accelerations are those of the TurtleBot 2 velocity smoother
    (turtlebot_bringup, yocs_velocity_smoother: accel_lim_v 0.3 m/s^2, accel_lim_w 3.5 rad/s^2),
    which is what the base accepts without wheel slip.
    """

    max_speed: float = 0.70  # [m/s]
    min_speed: float = 0.0  # [m/s]; negative allows reversing
    max_yaw_rate: float = 1.92  # [rad/s], symmetric: |w| <= max_yaw_rate
    max_accel: float = 0.3  # [m/s^2]
    max_yaw_accel: float = 3.5  # [rad/s^2]
    radius: float = 0.177  # footprint radius [m]
    height: float = 0.42  # body height [m] (used by the simulator)

    def __post_init__(self) -> None:
        for name in ("max_speed", "min_speed", "max_yaw_rate", "max_accel", "max_yaw_accel",
                     "radius", "height"):  # fmt: skip
            value = getattr(self, name)
            if isinstance(value, numbers.Real) and not isinstance(value, bool):
                object.__setattr__(self, name, float(value))  # numpy scalars are numbers
        # (low, high] per field; beyond these no ground robot goes, and the rollouts' squared
        # distances would overflow
        ranges = {
            "max_speed": (0.0, 100.0),  # [m/s]
            "max_yaw_rate": (0.0, 100.0),  # [rad/s]
            "max_accel": (0.0, 1000.0),  # [m/s^2]
            "max_yaw_accel": (0.0, 1000.0),  # [rad/s^2]
            "radius": (0.0, 10.0),  # [m]
            "height": (0.0, 10.0),  # [m]
        }
        for name, (low, high) in ranges.items():
            value = getattr(self, name)
            if not (isinstance(value, float) and low < value <= high):
                raise ValueError(
                    f"RobotLimits.{name}={value!r} is invalid: allowed is a number in "
                    f"({low:g}, {high:g}]"
                )
        if not (isinstance(self.min_speed, float) and self.min_speed >= -100.0):
            raise ValueError(
                f"RobotLimits.min_speed={self.min_speed!r} is invalid: allowed is a number in "
                "[-100, max_speed]"
            )
        if self.min_speed > self.max_speed:
            raise ValueError(
                f"RobotLimits.min_speed={self.min_speed!r} is invalid: allowed is at most "
                f"max_speed={self.max_speed!r}"
            )


@dataclass(frozen=True)
class Detection:
    """One social cue found in a camera frame: by YOLO on a robot, by ground truth in simulation."""

    kind: DetectionKind
    box: tuple[float, float, float, float]  # x1, y1, x2, y2 [px], image coordinates
    score: float = 1.0  # confidence in [0, 1]
    track_id: int | None = None  # identity when the source knows it (simulator, a tracker)

    @property
    def height(self) -> float:
        """Box height [px]: the advisor gates on it (a tall box is a near person)."""
        return self.box[3] - self.box[1]

    @property
    def width(self) -> float:
        return self.box[2] - self.box[0]

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON values: {kind, box: [x1, y1, x2, y2], score, track_id}."""
        return {
            "kind": self.kind,
            "box": [float(c) for c in self.box],
            "score": float(self.score),
            "track_id": None if self.track_id is None else int(self.track_id),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Detection:
        box = tuple(float(c) for c in data["box"])
        if len(box) != 4:
            raise ValueError(f"Detection.box must have 4 numbers, got {data['box']!r}")
        track = data.get("track_id")
        return cls(
            kind=data["kind"],
            box=box,  # type: ignore[arg-type]
            score=float(data.get("score", 1.0)),
            track_id=None if track is None else int(track),
        )


@dataclass(frozen=True)
class Behavior:
    """A VLM's answer "Move DIRECTION with SPEED", parsed (paper, Fig. 3)."""

    direction: Direction
    speed: Speed

    def __post_init__(self) -> None:
        if self.direction not in DIRECTIONS:
            raise ValueError(f"direction {self.direction!r} not in {DIRECTIONS}")
        if self.speed not in SPEEDS:
            raise ValueError(f"speed {self.speed!r} not in {SPEEDS}")

    def as_text(self) -> str:
        return f"Move {self.direction} with {self.speed}"

    def to_dict(self) -> dict[str, str]:
        return {"direction": self.direction, "speed": self.speed}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Behavior:
        return cls(direction=data["direction"], speed=data["speed"])


@dataclass(frozen=True)
class Advice:
    """The social advice the planner's social critic uses: the preferred action and its weight.

    `v_h`, `w_h` are the paper's preferred action (eq. 3-4). `weight` in [0, 1] scales the
    social cost; the advisor lowers it as the advice ages.
    """

    v_h: float  # preferred linear velocity [m/s]
    w_h: float  # preferred angular velocity [rad/s]
    weight: float = 1.0  # multiplier of gamma * C_social, in [0, 1]
    behavior: Behavior | None = None  # the parsed answer this advice came from
    answer: str | None = None  # the raw VLM answer
    issued_at: float = 0.0  # clock time the answer arrived [s]
    age: float = 0.0  # seconds since issued_at, at the tick that returned it [s]
    latency_s: float | None = None  # how long the VLM took to answer [s]
    # who gave it: "vlm" (an answer), or "reflex:NAME" (social.reflexes, before any answer)
    source: str = "vlm"
    # what w_h turns against: "robot" (the paper: w_h is the turn rate itself), or "path" (the
    # fast layer: w_h is added to the turn that keeps the robot on its way to the goal, so
    # "straight" means "on along the way", not "hold the heading the robot has now")
    heading: Literal["robot", "path"] = "robot"
    # the kinds of cue the question (or the reflex) was about: "person", "gesture", "door";
    # () when not known (an advice built by hand, an older record)
    cues: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON values, every field present (behavior as {direction, speed} or None),
        except `source`, `heading` and `cues`, present only when not "vlm", "robot" and ()
        (so older records read the same)."""
        data = {
            "v_h": float(self.v_h),
            "w_h": float(self.w_h),
            "weight": float(self.weight),
            "behavior": None if self.behavior is None else self.behavior.to_dict(),
            "answer": self.answer,
            "issued_at": float(self.issued_at),
            "age": float(self.age),
            "latency_s": None if self.latency_s is None else float(self.latency_s),
        }
        if self.source != "vlm":
            data["source"] = self.source
        if self.heading != "robot":
            data["heading"] = self.heading
        if self.cues:
            data["cues"] = list(self.cues)
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Advice:
        behavior = data.get("behavior")
        latency = data.get("latency_s")
        return cls(
            v_h=float(data["v_h"]),
            w_h=float(data["w_h"]),
            weight=float(data.get("weight", 1.0)),
            behavior=None if behavior is None else Behavior.from_dict(behavior),
            answer=data.get("answer"),
            issued_at=float(data.get("issued_at", 0.0)),
            age=float(data.get("age", 0.0)),
            latency_s=None if latency is None else float(latency),
            source=str(data.get("source", "vlm")),
            heading=_advice_heading(data.get("heading", "robot")),
            cues=_advice_cues(data.get("cues", ())),
        )


def _advice_cues(value: Any) -> tuple[str, ...]:
    if not isinstance(value, list | tuple) or not all(isinstance(k, str) for k in value):
        raise ValueError(f"Advice.cues is {value!r}; allowed is a list of cue kinds (strings)")
    return tuple(value)


def _advice_heading(value: Any) -> Literal["robot", "path"]:
    if value == "robot":
        return "robot"
    if value == "path":
        return "path"
    raise ValueError(f"Advice.heading is {value!r}; allowed are 'robot', 'path'")


@dataclass(frozen=True)
class PersonState:
    """Ground truth of one person, in the robot frame (x forward, y left), for the oracle."""

    x: float  # [m]
    y: float  # [m]
    vx: float  # [m/s]
    vy: float  # [m/s]
    radius: float  # [m]
    gesturing: bool = False  # showing the stop gesture
    person_id: int = 0
    waving: bool = False  # waving the robot through (the "proceed" gesture)


@dataclass
class PedestrianStep:
    """One pedestrian at one time step, in the world frame (simulator truth, episode logs)."""

    id: int
    x: float  # [m]
    y: float  # [m]
    vx: float  # [m/s]
    vy: float  # [m/s]
    radius: float  # [m]
    gesturing: bool = False  # showing the stop gesture
    waving: bool = False  # waving the robot through (the "proceed" gesture)


@dataclass(frozen=True)
class TrackedPerson:
    """One person as a track, in the world frame: estimated from the scan (and camera) by a
    tracker, or the simulator's truth. What the planner predicts and keeps its distance from."""

    id: int  # track id, stable while the track lives
    x: float  # [m]
    y: float  # [m]
    vx: float  # [m/s]
    vy: float  # [m/s]
    radius: float = 0.25  # body radius [m]
    position_std: float = 0.0  # 1-sigma position uncertainty (mean of the x, y sigmas) [m]
    velocity_std: float = 0.0  # 1-sigma velocity uncertainty [m/s]

    @property
    def speed(self) -> float:
        return math.hypot(self.vx, self.vy)

    def seen_from(self, state: RobotState) -> tuple[float, float, float, float]:
        """x, y, vx, vy: the position and own velocity in the frame of the robot at `state`
        (x forward, y left) [m, m/s]."""
        c, s = math.cos(state.theta), math.sin(state.theta)
        dx, dy = self.x - state.x, self.y - state.y
        vx, vy = self.vx, self.vy
        return c * dx + s * dy, -s * dx + c * dy, c * vx + s * vy, -s * vx + c * vy

    def to_dict(self) -> dict[str, Any]:
        return {
            "id": int(self.id),
            "x": float(self.x),
            "y": float(self.y),
            "vx": float(self.vx),
            "vy": float(self.vy),
            "radius": float(self.radius),
            "position_std": float(self.position_std),
            "velocity_std": float(self.velocity_std),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrackedPerson:
        return cls(
            id=int(data["id"]),
            x=float(data["x"]),
            y=float(data["y"]),
            vx=float(data["vx"]),
            vy=float(data["vy"]),
            radius=float(data.get("radius", 0.25)),
            position_std=float(data.get("position_std", 0.0)),
            velocity_std=float(data.get("velocity_std", 0.0)),
        )


@dataclass(frozen=True)
class DoorZone:
    """A door and the zone around it, in the world frame: the one definition every part uses
    (the simulator writes it into the record, the metrics judge "yielded at the door" with it,
    the video draws it).

    The zone is a rectangle centred on the gap: `width` along the wall (direction `yaw`) and
    `zone_depth` on each side of it (the scenario's `zone_depth`, a half-depth).
    """

    id: int
    center: tuple[float, float]  # centre of the gap [m]
    width: float  # clear gap between the posts [m]
    yaw: float  # direction of the wall through the door [rad]
    zone_depth: float  # half-depth of the zone on each side of the wall [m]

    @property
    def normal(self) -> tuple[float, float]:
        """Unit normal of the wall (the wall direction turned +90 degrees)."""
        return -math.sin(self.yaw), math.cos(self.yaw)

    def polygon(self) -> list[tuple[float, float]]:
        """The zone's four corners, counter-clockwise from (+along, +across)."""
        ux, uy = math.cos(self.yaw), math.sin(self.yaw)
        nx, ny = self.normal
        cx, cy = self.center
        half_w, depth = self.width / 2, self.zone_depth
        return [
            (cx + su * half_w * ux + sn * depth * nx, cy + su * half_w * uy + sn * depth * ny)
            for su, sn in ((1, 1), (-1, 1), (-1, -1), (1, -1))
        ]

    def contains(self, xy: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Which points (..., 2) lie in the zone grown by `margin` [m]; NaN points are outside."""
        xy = np.asarray(xy, dtype=float)
        dx, dy = xy[..., 0] - self.center[0], xy[..., 1] - self.center[1]
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        along = c * dx + s * dy
        across = -s * dx + c * dy
        with np.errstate(invalid="ignore"):
            return (np.abs(along) <= self.width / 2 + margin) & (
                np.abs(across) <= self.zone_depth + margin
            )

    def to_dict(self) -> dict[str, Any]:
        return {
            "id": int(self.id),
            "center": [float(self.center[0]), float(self.center[1])],
            "width": float(self.width),
            "yaw": float(self.yaw),
            "zone_depth": float(self.zone_depth),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> DoorZone:
        cx, cy = (float(c) for c in data["center"])
        return cls(
            id=int(data.get("id", 0)),
            center=(cx, cy),
            width=float(data["width"]),
            yaw=float(data.get("yaw", 0.0)),
            zone_depth=float(data["zone_depth"]),
        )


@dataclass(frozen=True)
class PedestrianEvent:
    """A scripted pedestrian event that happened (simulator): a person started walking,
    stopped to wait or to give the stop gesture, resumed, or arrived."""

    t: float  # [s]
    ped: int  # pedestrian id
    event: PedestrianEventKind
    duration: float | None = None  # wait / gesture: how long [s]; None = until the end

    def __post_init__(self) -> None:
        if self.event not in PEDESTRIAN_EVENT_KINDS:
            raise ValueError(f"pedestrian event {self.event!r} not in {PEDESTRIAN_EVENT_KINDS}")

    def to_dict(self) -> dict[str, Any]:
        data: dict[str, Any] = {"t": float(self.t), "ped": int(self.ped), "event": self.event}
        if self.event in ("wait", "gesture"):
            data["duration"] = self.duration
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PedestrianEvent:
        duration = data.get("duration")
        return cls(
            t=float(data["t"]),
            ped=int(data["ped"]),
            event=data["event"],
            duration=None if duration is None else float(duration),
        )


@dataclass(frozen=True)
class QueryEvent:
    """What happened to a VLM query (or to the advice it gave) at one tick: the advisor's log.

    Which fields are set depends on `event`: query_started has `cues`, `v`, `w` (the ego state
    the prompt described); query_answered has `t_start`, `answer`, `behavior`, `v_h`, `w_h`,
    `latency_s`; query_failed has `t_start`, `kind`, `message` (and `answer`, `latency_s` when
    a reply came); advice_dropped has `reason`.
    """

    t: float  # [s]
    event: QueryEventKind
    t_start: float | None = None  # when the query started [s]
    cues: tuple[str, ...] | None = None  # the cue kinds that triggered the query
    v: float | None = None  # ego linear velocity at the query [m/s]
    w: float | None = None  # ego angular velocity at the query [rad/s]
    answer: str | None = None  # the raw answer text
    behavior: Behavior | None = None  # the parsed answer
    v_h: float | None = None  # preferred action [m/s]
    w_h: float | None = None  # [rad/s]
    latency_s: float | None = None  # how long the VLM took [s]
    kind: str | None = None  # failure kind (advisor.FAILURE_KINDS)
    message: str | None = None  # failure message, one line
    reason: str | None = None  # why the advice was dropped

    def __post_init__(self) -> None:
        if self.event not in QUERY_EVENT_KINDS:
            raise ValueError(f"query event {self.event!r} not in {QUERY_EVENT_KINDS}")

    def to_dict(self) -> dict[str, Any]:
        """Only the fields this kind of event has (None fields are left out)."""
        data: dict[str, Any] = {
            "t": self.t,
            "event": self.event,
            "t_start": self.t_start,
            "cues": None if self.cues is None else list(self.cues),
            "v": self.v,
            "w": self.w,
            "answer": self.answer,
            "behavior": None if self.behavior is None else self.behavior.to_dict(),
            "v_h": self.v_h,
            "w_h": self.w_h,
            "latency_s": self.latency_s,
            "kind": self.kind,
            "message": self.message,
            "reason": self.reason,
        }
        return _drop_none(data)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> QueryEvent:
        behavior = data.get("behavior")
        cues = data.get("cues")
        return cls(
            t=float(data["t"]),
            event=data["event"],
            t_start=_opt_float(data.get("t_start")),
            cues=None if cues is None else tuple(str(c) for c in cues),
            v=_opt_float(data.get("v")),
            w=_opt_float(data.get("w")),
            answer=data.get("answer"),
            behavior=None if behavior is None else Behavior.from_dict(behavior),
            v_h=_opt_float(data.get("v_h")),
            w_h=_opt_float(data.get("w_h")),
            latency_s=_opt_float(data.get("latency_s")),
            kind=data.get("kind"),
            message=data.get("message"),
            reason=data.get("reason"),
        )


@dataclass(frozen=True)
class StepInfo:
    """What a policy did at its last tick, for the episode record: the detections it saw, the
    advice it planned with, and the VLM query events of that tick."""

    detections: tuple[Detection, ...] = ()
    advice: Advice | None = None
    queries: tuple[QueryEvent, ...] = ()
    people: tuple[TrackedPerson, ...] = ()  # the tracks the planner kept its distance from


def _opt_float(value: Any) -> float | None:
    return None if value is None else float(value)


@dataclass(frozen=True)
class DoorState:
    """Ground truth of one door gap, in the robot frame (x forward, y left)."""

    x: float  # centre of the gap [m]
    y: float  # [m]
    width: float  # gap width [m]
    normal_x: float = 1.0  # unit normal of the wall the door is in, robot frame
    normal_y: float = 0.0


@dataclass(frozen=True)
class SceneDescription:
    """What the simulator knows of the scene around the robot; only the `oracle` backend reads it.

    Real VLMs never see this: it is ground truth.
    """

    people: tuple[PersonState, ...] = ()
    doors: tuple[DoorState, ...] = ()


@dataclass(frozen=True)
class LaserScan:
    """A planar range scan (sensor_msgs/LaserScan), in the robot frame."""

    ranges: np.ndarray  # (N,) [m]; inf where nothing was hit
    angle_min: float  # [rad]
    angle_increment: float  # [rad]
    range_max: float  # [m]

    @property
    def angles(self) -> np.ndarray:
        return self.angle_min + self.angle_increment * np.arange(len(self.ranges))

    def points(self) -> np.ndarray:
        """Hit points (M, 2) in the robot frame; beams without a hit are dropped."""
        r = np.asarray(self.ranges, dtype=float)
        ok = np.isfinite(r) & (r < self.range_max)
        a = self.angles[ok]
        return np.stack([r[ok] * np.cos(a), r[ok] * np.sin(a)], axis=1)


def robot_to_world(points: np.ndarray, state: RobotState) -> np.ndarray:
    """Transform (N, 2) robot-frame points into the world frame."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    c, s = math.cos(state.theta), math.sin(state.theta)
    out = np.empty((len(pts), 2))
    out[:, 0] = state.x + c * pts[:, 0] - s * pts[:, 1]
    out[:, 1] = state.y + s * pts[:, 0] + c * pts[:, 1]
    return out


def world_to_robot(points: np.ndarray, state: RobotState) -> np.ndarray:
    """Transform (N, 2) world-frame points into the robot frame."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    c, s = math.cos(state.theta), math.sin(state.theta)
    dx, dy = pts[:, 0] - state.x, pts[:, 1] - state.y
    out = np.empty((len(pts), 2))
    out[:, 0] = c * dx + s * dy
    out[:, 1] = -s * dx + c * dy
    return out


@runtime_checkable
class GroundTruthSource(Protocol):
    """What `Observation.truth` provides: the boxes a perfect detector would return this tick.

    The simulator's `sim.truth.CameraTruth` and the ROS node's `ros.convert.RelayedTruth`
    implement it; the `ground_truth` detector calls it.
    """

    def from_projection(self) -> list[Detection]:
        """Boxes from projecting each visible body into the camera model (no rendering)."""
        ...

    def from_segmentation(self) -> list[Detection]:
        """Boxes from the rendered segmentation of the frame (what is visible in it)."""
        ...


@dataclass
class Observation:
    """Everything a policy sees at one control tick, on a robot or in the simulator.

    The camera image is rendered lazily: `image()` calls `render` once and caches the frame,
    so a policy that never looks at the camera costs no rendering.
    """

    t: float  # time [s]: simulation time, or the robot's clock
    state: RobotState  # odometry
    goal: tuple[float, float]  # world frame [m]
    scan: LaserScan | None = None
    obstacles: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (N, 2) world [m]
    render: Callable[[], np.ndarray] | None = None  # returns an HxWx3 uint8 RGB frame
    scene: SceneDescription | None = None  # simulator ground truth (oracle only)
    # ground truth for the `ground_truth` detector (the simulator's sim.truth.CameraTruth, or
    # boxes relayed from a truth topic); None on a robot
    truth: GroundTruthSource | None = None
    _image: np.ndarray | None = field(default=None, repr=False)

    def image(self) -> np.ndarray | None:
        """The camera frame (HxWx3 uint8 RGB), rendered on first use, or None without a camera."""
        if self._image is None and self.render is not None:
            self._image = self.render()
        return self._image

    @property
    def has_image(self) -> bool:
        """True when a frame was already rendered (no rendering is triggered)."""
        return self._image is not None
