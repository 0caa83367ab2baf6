"""Pedestrians: navground behaviours steering along waypoints, with scripted events.

Each pedestrian owns a `navground.core` behaviour (SocialForce by default, ORCA as an
option) with omnidirectional kinematics. Every tick it sees the robot and the other
pedestrians as neighbours and the map's box edges as line obstacles, and returns a velocity
that we integrate. A small state machine on top plays the scenario's script:

    delay --(start_delay elapsed)--> walk --(event fires)--> wait | gesture | wave
    wait | gesture | wave --(duration)--> walk --(last waypoint reached, no loop)--> done

An event fires once, while walking, at a time or when the robot comes within a distance.
While gesturing the pedestrian stands, turns to face the robot and raises the right hand;
while waving (the "proceed" gesture) it stands, faces the robot and stretches the right arm
out sideways: go ahead. Members of a group (`group` >= 0) do not see each other as
neighbours: a group keeps its formation by its waypoints (sim/groups.py), not by repulsion,
which would push people walking abreast 0.75 m apart away from each other.

Distance kept from the robot. navground's SocialForce is Helbing & Molnar (1995): a neighbour
repels with the potential V(b) = v_a exp(-b / v_r) (v_a = 2.1 m^2/s^2, v_r = 0.3 m), b the
semi-minor axis of the ellipse around the neighbour's next step, measured centre to centre;
it ignores both bodies' radii and the safety margin. With those values a person at 0.86 m/s
was seen following the robot at 0.7 m/s 0.52 m centre to centre (0.09 m between bodies), and
behind a robot driving straight at 0.3-0.7 m/s settles 0.65-0.91 m back, where people
following someone keep about 0.36 m + 1.06 s x v: 0.68-1.1 m (Seyfried et al. 2005,
single-file fundamental diagram). `robot_margin` moves the
robot's potential outwards by that distance, V(b - robot_margin) (the form of Helbing,
Farkas & Vicsek 2000, which measure from the body's surface); with ORCA it is added to the
robot's radius as a neighbour. Between pedestrians nothing changes. 0.3 m keeps a follower
0.95-1.2 m behind a robot driving 0.3-0.7 m/s (benchmarks/overtaking.py; docs/sim.md has the
table), but the default is 0 (the plain neighbour): the margin multiplies the robot's force by
exp(margin / v_r) (2.7 at 0.3 m) while the walls' repulsion stays as it is, and in the 2.8 m
corridor of the frontal approach people stepping round the robot were then pushed through the
walls (|y| up to 2.5 m with walls at 1.4 m). At 0 a follower settles 0.65-0.91 m behind the
robot, within 0.2 m of Seyfried's headway, never at 0.1 m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from navground import core
from navground.core.behaviors.social_force import SocialForceBehavior
from pydantic import ConfigDict, Field

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.sim.humanoid import STRIDE
from vlm_social_nav.types import PedestrianEvent


class PedestrianConfig(FiniteModel):
    """How simulated people walk (shared by all pedestrians of a world)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    horizon: float = Field(5.0, gt=0.0, description="navground behaviour horizon [s]")
    safety_margin: float = Field(0.1, ge=0.0, description="navground safety margin [m]")
    max_speed_factor: float = Field(
        1.3, ge=1.0, description="top speed as a multiple of the preferred speed"
    )
    max_accel: float = Field(1.5, gt=0.0, description="walking acceleration limit [m/s^2]")
    turn_rate: float = Field(4.0, gt=0.0, description="how fast the body turns [rad/s]")
    waypoint_tolerance: float = Field(0.4, gt=0.0, description="waypoint reached within [m]")
    wall_repulsion: float = Field(
        10.0, ge=0.0, description="SocialForce wall potential strength u_a [m^2/s^2]"
    )
    wall_range: float = Field(
        0.1, gt=0.0, description="SocialForce wall potential range u_r [m] (navground: 0.2, "
        "which stops people in front of a 0.95 m door)"
    )
    sensing_range: float = Field(
        4.0, gt=0.0, description="walls and people farther than this are ignored [m]"
    )
    see_robot: bool = Field(True, description="the robot is a neighbour pedestrians avoid")
    robot_margin: float = Field(
        0.0, ge=0.0, description="extra distance people keep from the robot [m]: SocialForce "
        "feels the robot as V(b - robot_margin), ORCA as a disc this much wider (see the "
        "module docstring; 0: the robot is a plain Helbing-Molnar neighbour)"
    )
    gesture_raise_time: float = Field(
        0.5, gt=0.0, description="time to raise the arm (stop gesture or wave) [s]"
    )
    gesture_visible: float = Field(
        0.8, gt=0.0, le=1.0, description="arm raised at least this much counts as gesturing "
        "(or waving)"
    )


@dataclass
class ScriptedEvent:
    """One event of the script, with its random values already drawn for this episode."""

    action: str  # "wait" | "gesture" | "wave"
    at_time: float | None  # [s]
    robot_within: float | None  # [m]
    duration: float  # [s], inf: until the end
    fired: bool = False


@dataclass
class Pedestrian:
    """The state of one simulated person."""

    id: int
    position: np.ndarray  # (2,) world [m]
    waypoints: list[tuple[float, float]]
    speed: float  # preferred walking speed [m/s]
    radius: float  # [m]
    start_delay: float  # [s]
    loop: bool
    events: list[ScriptedEvent]
    behavior: core.Behavior
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(2))  # [m/s]
    yaw: float = 0.0  # [rad]
    mode: str = "delay"  # delay | walk | wait | gesture | wave | done
    mode_until: float = 0.0  # [s]
    target_index: int = 0
    phase: float = 0.0  # gait phase [rad]
    amplitude: float = 0.0  # gait amplitude in [0, 1]
    gesture: float = 0.0  # arm raise blend in [0, 1]
    wave: float = 0.0  # arm out sideways blend in [0, 1] (the "proceed" gesture)
    group: int = -1  # index of the scenario group the person belongs to; -1: none


ROBOT_NEIGHBOR_ID = 2**31 - 1  # the robot as a navground neighbour (the pedestrians keep id 0)


class RobotAwareSocialForce(SocialForceBehavior):
    """navground's SocialForce, with the robot's potential moved out by `robot_margin`.

    V(b - m) = v_a exp(-(b - m) / v_r) = exp(m / v_r) V(b): the robot's repulsion is scaled by
    exp(m / v_r), everything else is navground's own code.
    """

    def __init__(self, robot_margin: float) -> None:
        super().__init__()
        self.robot_margin = robot_margin

    def neighbor_repulsion_force(self, neighbor: core.Neighbor) -> np.ndarray:
        force = super().neighbor_repulsion_force(neighbor)
        if neighbor.id == ROBOT_NEIGHBOR_ID and self.robot_margin > 0:
            force = force * math.exp(self.robot_margin / self.v_r)
        return force


def make_behavior(
    name: str, radius: float, speed: float, config: PedestrianConfig
) -> core.Behavior:
    """A navground behaviour for a walking person."""
    if name == "SocialForce":
        behavior = RobotAwareSocialForce(config.robot_margin)
    else:
        behavior = core.Behavior.make_type(name)
    if behavior is None:
        raise ValueError(f"navground has no behaviour {name!r}: use SocialForce or ORCA")
    kinematics = core.Kinematics.make_type("Omni")
    kinematics.max_speed = speed * config.max_speed_factor
    kinematics.max_angular_speed = 10.0
    behavior.kinematics = kinematics
    behavior.radius = radius
    behavior.optimal_speed = speed
    behavior.horizon = config.horizon
    behavior.safety_margin = config.safety_margin
    if name == "SocialForce":
        behavior.u_a = config.wall_repulsion
        behavior.u_r = config.wall_range
    return behavior


def segment_distances(point: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Distance from a point (2,) to each segment of `edges` (K, 4) [m]."""
    a, b = edges[:, :2], edges[:, 2:]
    ab = b - a
    length2 = np.maximum(np.sum(ab * ab, axis=1), 1e-12)
    t = np.clip(np.sum((point - a) * ab, axis=1) / length2, 0.0, 1.0)
    closest = a + t[:, None] * ab
    return np.hypot(*(point - closest).T)


def _turn_towards(yaw: float, target: float, max_step: float) -> float:
    delta = math.remainder(target - yaw, 2 * math.pi)
    return yaw + max(-max_step, min(max_step, delta))


class Crowd:
    """All pedestrians of a world, stepped together."""

    def __init__(
        self, pedestrians: list[Pedestrian], edges: list[tuple[float, float, float, float]],
        config: PedestrianConfig,
    ):
        self.pedestrians = pedestrians
        self.config = config
        self.edges = np.array(edges, dtype=float).reshape(-1, 4)
        self.segments = [core.LineSegment((x1, y1), (x2, y2)) for x1, y1, x2, y2 in self.edges]

    def step(
        self, t: float, dt: float, robot_xy: np.ndarray, robot_velocity: np.ndarray,
        robot_radius: float,
    ) -> list[PedestrianEvent]:
        """Advance everyone from time t to t + dt; returns the script events that happened."""
        events: list[PedestrianEvent] = []
        now = t + dt
        for ped in self.pedestrians:
            events.extend(self._update_mode(ped, now, robot_xy))
        snapshot = [(p.position.copy(), p.velocity.copy(), p.radius) for p in self.pedestrians]
        for ped in self.pedestrians:
            self._move(ped, dt, snapshot, robot_xy, robot_velocity, robot_radius)
            events.extend(self._check_waypoint(ped, now))
        return events

    # -- the script ------------------------------------------------------------------------
    def _update_mode(
        self, ped: Pedestrian, now: float, robot_xy: np.ndarray
    ) -> list[PedestrianEvent]:
        out: list[PedestrianEvent] = []
        if ped.mode == "delay" and now >= ped.start_delay:
            ped.mode = "walk"
            out.append(PedestrianEvent(round(now, 6), ped.id, "walk"))
        if ped.mode in ("wait", "gesture", "wave") and now >= ped.mode_until:
            out.append(PedestrianEvent(round(now, 6), ped.id, "resume"))
            ped.mode = "walk"
        if ped.mode == "walk":
            distance = float(np.hypot(*(robot_xy - ped.position)))
            for event in ped.events:
                if event.fired:
                    continue
                due = (event.at_time is not None and now >= event.at_time) or (
                    event.robot_within is not None and distance <= event.robot_within
                )
                if due:
                    event.fired = True
                    ped.mode = event.action
                    ped.mode_until = now + event.duration
                    duration = event.duration if math.isfinite(event.duration) else None
                    out.append(PedestrianEvent(round(now, 6), ped.id, event.action, duration))
                    break
        return out

    def _check_waypoint(self, ped: Pedestrian, now: float) -> list[PedestrianEvent]:
        if ped.mode != "walk":
            return []
        target = np.asarray(ped.waypoints[ped.target_index])
        if np.hypot(*(target - ped.position)) > self.config.waypoint_tolerance:
            return []
        if ped.target_index + 1 < len(ped.waypoints):
            ped.target_index += 1
        elif ped.loop:
            ped.target_index = 0
        else:
            ped.mode = "done"
            return [PedestrianEvent(round(now, 6), ped.id, "arrived")]
        return []

    # -- motion ----------------------------------------------------------------------------
    def _move(
        self, ped: Pedestrian, dt: float, snapshot: list, robot_xy: np.ndarray,
        robot_velocity: np.ndarray, robot_radius: float,
    ) -> None:
        cfg = self.config
        if ped.mode == "walk":
            desired = self._desired_velocity(ped, dt, snapshot, robot_xy, robot_velocity,
                                             robot_radius)
        else:
            desired = np.zeros(2)
        change = desired - ped.velocity
        limit = cfg.max_accel * dt
        norm = float(np.hypot(*change))
        if norm > limit:
            change *= limit / norm
        ped.velocity = ped.velocity + change
        ped.position = ped.position + ped.velocity * dt
        speed = float(np.hypot(*ped.velocity))
        if ped.mode in ("gesture", "wave"):
            to_robot = robot_xy - ped.position
            ped.yaw = _turn_towards(ped.yaw, math.atan2(to_robot[1], to_robot[0]),
                                    cfg.turn_rate * dt)
        elif speed > 0.1:
            ped.yaw = _turn_towards(ped.yaw, math.atan2(ped.velocity[1], ped.velocity[0]),
                                    cfg.turn_rate * dt)
        ped.phase = (ped.phase + 2 * math.pi * speed * dt / STRIDE) % (2 * math.pi)
        target_amplitude = min(1.0, speed / 1.2)
        ped.amplitude += (target_amplitude - ped.amplitude) * min(1.0, dt / 0.3)
        raise_step = dt / cfg.gesture_raise_time
        if ped.mode == "gesture":
            ped.gesture = min(1.0, ped.gesture + raise_step)
        else:
            ped.gesture = max(0.0, ped.gesture - raise_step)
        if ped.mode == "wave":
            ped.wave = min(1.0, ped.wave + raise_step)
        else:
            ped.wave = max(0.0, ped.wave - raise_step)

    def _desired_velocity(
        self, ped: Pedestrian, dt: float, snapshot: list, robot_xy: np.ndarray,
        robot_velocity: np.ndarray, robot_radius: float,
    ) -> np.ndarray:
        behavior = ped.behavior
        behavior.position = tuple(ped.position)
        behavior.velocity = tuple(ped.velocity)
        behavior.orientation = ped.yaw
        target = ped.waypoints[ped.target_index]
        behavior.target = core.Target(position=target, position_tolerance=0.05)
        # Only what is near matters (navground's SocialForce loops over everything in Python).
        near = self.config.sensing_range
        neighbors = [
            core.Neighbor(position=tuple(pos), radius=radius, velocity=tuple(vel))
            for other, (pos, vel, radius) in zip(self.pedestrians, snapshot, strict=True)
            if other is not ped
            and (ped.group < 0 or other.group != ped.group)
            and np.hypot(*(pos - ped.position)) < near + radius
        ]
        if self.config.see_robot and np.hypot(*(robot_xy - ped.position)) < near + robot_radius:
            # SocialForce reads the margin from the id, ORCA from the wider radius.
            neighbors.append(core.Neighbor(
                position=tuple(robot_xy), radius=robot_radius + self.config.robot_margin,
                velocity=tuple(robot_velocity), id=ROBOT_NEIGHBOR_ID))
        state = behavior.environment_state
        state.neighbors = neighbors
        if len(self.edges):
            close = np.flatnonzero(segment_distances(ped.position, self.edges) < near)
            state.line_obstacles = [self.segments[i] for i in close]
        twist = behavior.compute_cmd(dt, frame=core.Frame.absolute)
        return np.array(twist.velocity[:2], dtype=float)

    # -- views -----------------------------------------------------------------------------
    def gesturing(self, ped: Pedestrian) -> bool:
        return ped.mode == "gesture" and ped.gesture >= self.config.gesture_visible

    def waving(self, ped: Pedestrian) -> bool:
        return ped.mode == "wave" and ped.wave >= self.config.gesture_visible
