"""The simulated world: a scenario as a MuJoCo model, a unicycle robot, walking people.

One `World` holds the model built once from the scenario; `reset(seed)` draws every random
value of the episode from `np.random.default_rng(seed)` and `step(command)` advances one
control period:

1. the command is clipped to the robot's limits and acceleration bounds, then the unicycle is
   integrated exactly along its arc over dt;
2. the pedestrians move (navground behaviours, scripted events), seeing the robot as it was at
   the start of the tick;
3. the MuJoCo kinematics are updated (mocap bodies, hinge angles) and the lidar is cast.

Collisions are geometric (footprint disc against the map's boxes and the people's discs);
the world never stops on its own: the episode runner decides what an outcome ends.
The camera is rendered only when something asks for a frame.

The world holds the state and steps it; the rest lives by concern: `build` (the model, its
index, footprints, walls, door zones: built once), `spawn` (an episode's start, every random
draw in its order), `pedestrians` (the people's motion and script), `scene` (the oracle's
`SceneDescription`) and `truth` (`CameraTruth`, the ground-truth detector's source).
"""

from __future__ import annotations

import math
from functools import partial

import mujoco
import numpy as np
from pydantic import ConfigDict, Field

from vlm_social_nav.finite import FiniteModel, finite_number
from vlm_social_nav.sim import humanoid
from vlm_social_nav.sim.build import (
    Footprints,
    door_zones,
    index_model,
    mount_spec,
    pedestrian_edges,
    solid_boxes,
    wall_segments,
)
from vlm_social_nav.sim.camera import Camera, CameraConfig
from vlm_social_nav.sim.lidar import Lidar, LidarConfig
from vlm_social_nav.sim.mjcf import GeometryConfig, build_mjcf, static_boxes
from vlm_social_nav.sim.pedestrians import Crowd, Pedestrian, PedestrianConfig
from vlm_social_nav.sim.scenario import Scenario
from vlm_social_nav.sim.scene import scene_description
from vlm_social_nav.sim.spawn import group_members, place
from vlm_social_nav.sim.truth import CameraTruth
from vlm_social_nav.types import (
    Command,
    Observation,
    PedestrianEvent,
    PedestrianStep,
    RobotLimits,
    RobotState,
)

PARKED_Z = -50.0  # unused pedestrian figures wait below the floor, out of every ray [m]


class WorldConfig(FiniteModel):
    """Everything about the simulator that is not the scenario."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    dt: float = Field(0.1, gt=0.0, le=1.0, description="control period [s]")
    limits: RobotLimits = Field(
        default_factory=RobotLimits, description="robot kinematic limits (TurtleBot 2)"
    )
    lidar: LidarConfig = Field(default_factory=LidarConfig)
    camera: CameraConfig = Field(default_factory=CameraConfig)
    pedestrians: PedestrianConfig = Field(default_factory=PedestrianConfig)
    geometry: GeometryConfig = Field(default_factory=GeometryConfig)


def integrate_unicycle(state: RobotState, v: float, w: float, dt: float) -> RobotState:
    """Exact unicycle motion over dt at constant (v, w) (a circular arc)."""
    theta = state.theta
    if abs(w) < 1e-9:
        x = state.x + v * math.cos(theta) * dt
        y = state.y + v * math.sin(theta) * dt
    else:
        x = state.x + v / w * (math.sin(theta + w * dt) - math.sin(theta))
        y = state.y - v / w * (math.cos(theta + w * dt) - math.cos(theta))
    theta = math.remainder(theta + w * dt, 2 * math.pi)
    return RobotState(x=x, y=y, theta=theta, v=v, w=w)


def limit_command(state: RobotState, command: Command, limits: RobotLimits, dt: float) -> Command:
    """The command the base can execute this tick: within speed and acceleration limits."""
    dv, dw = limits.max_accel * dt, limits.max_yaw_accel * dt
    v = min(max(command.v, state.v - dv), state.v + dv)
    w = min(max(command.w, state.w - dw), state.w + dw)
    v = min(max(v, limits.min_speed), limits.max_speed)
    w = min(max(w, -limits.max_yaw_rate), limits.max_yaw_rate)
    return Command(v=v, w=w)


class World:
    """A scenario running in MuJoCo; see the module docstring for one tick."""

    def __init__(self, scenario: Scenario, config: WorldConfig | None = None) -> None:
        if not isinstance(scenario, Scenario):
            raise ValueError(
                f"World: scenario must be a Scenario (sim.scenario.load_scenario), "
                f"got {type(scenario).__name__}"
            )
        if config is not None and not isinstance(config, WorldConfig):
            raise ValueError(f"World: config must be a WorldConfig, got {type(config).__name__}")
        self.scenario = scenario
        self.config = config = config or WorldConfig()
        self.dt = config.dt
        limits = config.limits
        self.boxes = static_boxes(scenario, config.geometry)
        crowd_max = scenario.crowd.count[1] if scenario.crowd is not None else 0
        self.n_slots = len(scenario.pedestrians) + group_members(scenario) + crowd_max
        self.mjcf = build_mjcf(
            scenario,
            self.boxes,
            self.n_slots,
            limits.radius,
            limits.height,
            mount_spec(config.lidar, config.camera),
        )
        self.model = mujoco.MjModel.from_xml_string(self.mjcf)
        self.data = mujoco.MjData(self.model)
        self.index = index_model(self.model, self.n_slots, self.boxes, len(scenario.map.doors))
        self.lidar = Lidar(self.model, config.lidar, self.index.robot_body)
        self.camera = Camera(self.model, config.camera)

        solid = solid_boxes(self.boxes, limits.height)
        self.footprints = Footprints(solid)
        self._edges = pedestrian_edges(scenario, solid)
        self.walls = wall_segments(scenario, solid)
        self.door_zones = door_zones(scenario)

        self.rng = np.random.default_rng(0)  # replaced by reset(seed)
        self.seed: int | None = None
        self.t = 0.0
        self.tick = -1  # no episode yet
        self.events: list[PedestrianEvent] = []
        self._robot = RobotState(0.0, 0.0, 0.0)
        self._start = (0.0, 0.0)
        self._goal = (0.0, 0.0)
        self._pedestrians: list[Pedestrian] = []
        self._crowd: Crowd | None = None
        self._obs: Observation | None = None

    # -- episode -----------------------------------------------------------------------------
    def reset(self, seed: int) -> Observation:
        """Start an episode; every random draw comes from `np.random.default_rng(seed)`."""
        self.rng = np.random.default_rng(seed)
        self.seed = seed
        placement = place(
            self.scenario, self.rng, self.config.pedestrians, self.footprints.distance
        )
        self._robot = placement.robot
        self._start = (placement.robot.x, placement.robot.y)
        self._goal = placement.goal
        self._pedestrians = placement.pedestrians
        self._crowd = Crowd(self._pedestrians, self._edges, self.config.pedestrians)
        self.t = 0.0
        self.tick = 0
        self.events = []
        self._sync()
        self._obs = self._observe()
        return self._obs

    def step(self, command: Command) -> Observation:
        """Advance one control period under `command`; returns the new observation."""
        if self._crowd is None:
            raise RuntimeError("World.step() before reset(seed)")
        if not isinstance(command, Command):
            raise ValueError(f"World.step: command must be a Command, got {type(command).__name__}")
        command = Command(
            v=finite_number(command.v, "World.step: command.v"),
            w=finite_number(command.w, "World.step: command.w"),
        )
        dt = self.dt
        before = self._robot
        executed = limit_command(before, command, self.config.limits, dt)
        self._robot = integrate_unicycle(before, executed.v, executed.w, dt)
        robot_xy = np.array([before.x, before.y])
        robot_vel = np.array(
            [executed.v * math.cos(before.theta), executed.v * math.sin(before.theta)]
        )
        self.events.extend(
            self._crowd.step(self.t, dt, robot_xy, robot_vel, self.config.limits.radius)
        )
        self.tick += 1
        self.t = round(self.tick * dt, 9)
        self._sync()
        self._obs = self._observe()
        return self._obs

    def observation(self) -> Observation:
        """The observation of the current tick (the one reset/step returned)."""
        if self._obs is None:
            raise RuntimeError("World.observation() before reset(seed)")
        return self._obs

    # -- state views -------------------------------------------------------------------------
    @property
    def robot(self) -> RobotState:
        return self._robot

    @property
    def goal(self) -> tuple[float, float]:
        return self._goal

    @property
    def robot_radius(self) -> float:
        """The robot's footprint radius [m] (from the limits)."""
        return self.config.limits.radius

    @property
    def start(self) -> tuple[float, float]:
        """Where the robot started this episode (world frame) [m]."""
        return self._start

    @property
    def pedestrians(self) -> list[PedestrianStep]:
        assert self._crowd is not None
        return [
            PedestrianStep(
                id=p.id,
                x=float(p.position[0]),
                y=float(p.position[1]),
                vx=float(p.velocity[0]),
                vy=float(p.velocity[1]),
                radius=p.radius,
                gesturing=self._crowd.gesturing(p),
                waving=self._crowd.waving(p),
            )
            for p in self._pedestrians
        ]

    @property
    def groups(self) -> list[tuple[int, ...]]:
        """The pedestrian ids of each scenario group (people who stand or walk together)."""
        members: dict[int, list[int]] = {}
        for p in self._pedestrians:
            if p.group >= 0:
                members.setdefault(p.group, []).append(p.id)
        return [tuple(ids) for _, ids in sorted(members.items())]

    def collision(self) -> bool:
        """The robot's footprint touches a wall, a door frame, a box or a person."""
        r = self.config.limits.radius
        point = np.array([self._robot.x, self._robot.y])
        if self.footprints.distance(point) < r:
            return True
        return any(np.hypot(*(p.position - point)) < r + p.radius for p in self._pedestrians)

    def at_goal(self) -> bool:
        return math.hypot(self._robot.x - self._goal[0], self._robot.y - self._goal[1]) <= (
            self.scenario.robot.goal_tolerance
        )

    def timed_out(self) -> bool:
        return self.t >= self.scenario.timeout - 1e-9

    # -- MuJoCo state ------------------------------------------------------------------------
    def _sync(self) -> None:
        """Write the robot and pedestrian poses into MuJoCo and update the kinematics."""
        d = self.data
        r = self._robot
        d.mocap_pos[self.index.robot_mocap] = (r.x, r.y, 0.0)
        d.mocap_quat[self.index.robot_mocap] = (math.cos(r.theta / 2), 0, 0, math.sin(r.theta / 2))
        for slot in range(self.n_slots):
            mocap = self.index.ped_mocap[slot]
            if slot < len(self._pedestrians):
                p = self._pedestrians[slot]
                d.mocap_pos[mocap] = (p.position[0], p.position[1], 0.0)
                d.mocap_quat[mocap] = (math.cos(p.yaw / 2), 0, 0, math.sin(p.yaw / 2))
                d.qpos[self.index.ped_qpos[slot]] = humanoid.pose_angles(
                    p.phase, p.amplitude, p.gesture, p.wave
                )
            else:
                d.mocap_pos[mocap] = (0.0, 0.0, PARKED_Z)
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_camlight(self.model, d)

    def _observe(self) -> Observation:
        r = self._robot
        scan, points = self.lidar.scan(self.data, r.x, r.y, r.theta, self.rng)
        tick = self.tick
        return Observation(
            t=self.t,
            state=r,
            goal=self._goal,
            scan=scan,
            obstacles=points,
            render=partial(self._render_at, tick),
            scene=scene_description(r, self.pedestrians, self.door_zones),
            truth=CameraTruth(self, tick),
        )

    # -- camera ------------------------------------------------------------------------------
    def require_tick(self, tick: int) -> None:
        """Raise unless the world is still at `tick` (a frame or a box of a past tick is
        refused: the bodies have moved since)."""
        if tick != self.tick:
            raise RuntimeError(
                f"stale observation: it is from tick {tick}, the world is at tick {self.tick}; "
                "render a frame before stepping the world"
            )

    def _render_at(self, tick: int) -> np.ndarray:
        self.require_tick(tick)
        return self.camera.render(self.data)

    def render_camera(self) -> np.ndarray:
        """The robot's camera frame now (HxWx3 uint8 RGB)."""
        return self.camera.render(self.data)

    def render_segmentation(self) -> np.ndarray:
        """The camera's per-pixel MuJoCo geom ids now (HxW int32, -1: nothing)."""
        return self.camera.render_segmentation(self.data)

    def person_geoms(self, index: int) -> np.ndarray:
        """MuJoCo geom ids of pedestrian `index`'s figure (for segmentation masks)."""
        return self.index.ped_geoms[index]

    def door_geoms(self, index: int) -> np.ndarray:
        """MuJoCo geom ids of door `index`'s frame (posts and lintel)."""
        return self.index.door_geoms[index]

    def close(self) -> None:
        self.camera.close()
