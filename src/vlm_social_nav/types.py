"""Value types shared by every part of vlm_social_nav.

This module imports nothing else of the package: the planner, the social module, the
simulator, the policies and the ROS adapters all speak in these types.

Frames: the world frame is x east, y north, theta counter-clockwise from +x [rad]. The robot
frame is x forward, y left. Angular velocity w > 0 turns left.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

Direction = Literal["left", "straight", "right"]
Speed = Literal["slow down", "speed up", "constant", "stop"]
DetectionKind = Literal["person", "gesture", "door"]

DIRECTIONS: tuple[Direction, ...] = ("left", "straight", "right")
SPEEDS: tuple[Speed, ...] = ("slow down", "speed up", "constant", "stop")
DETECTION_KINDS: tuple[DetectionKind, ...] = ("person", "gesture", "door")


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
        checks = {
            "max_speed": self.max_speed > 0,
            "max_yaw_rate": self.max_yaw_rate > 0,
            "max_accel": self.max_accel > 0,
            "max_yaw_accel": self.max_yaw_accel > 0,
            "radius": self.radius > 0,
            "height": self.height > 0,
            "min_speed": self.min_speed <= self.max_speed,
        }
        for name, ok in checks.items():
            value = getattr(self, name)
            if not (ok and math.isfinite(value)):
                raise ValueError(
                    f"RobotLimits.{name}={value!r} is invalid: speeds, rates, accelerations, "
                    "radius and height must be finite and > 0, and min_speed <= max_speed"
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


@dataclass
class PedestrianStep:
    """One pedestrian at one time step, in the world frame (simulator truth, episode logs)."""

    id: int
    x: float  # [m]
    y: float  # [m]
    vx: float  # [m/s]
    vy: float  # [m/s]
    radius: float  # [m]
    gesturing: bool = False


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
    x = state.x + c * pts[:, 0] - s * pts[:, 1]
    y = state.y + s * pts[:, 0] + c * pts[:, 1]
    return np.stack([x, y], axis=1)


def world_to_robot(points: np.ndarray, state: RobotState) -> np.ndarray:
    """Transform (N, 2) world-frame points into the robot frame."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    c, s = math.cos(state.theta), math.sin(state.theta)
    dx, dy = pts[:, 0] - state.x, pts[:, 1] - state.y
    return np.stack([c * dx + s * dy, -s * dx + c * dy], axis=1)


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
    # simulator ground truth for the `ground_truth` detector (sim.world.CameraTruth): boxes
    # from segmentation of the rendered frame or from projection; None on a robot
    truth: Any = None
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
