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
"""

from __future__ import annotations

import math
from functools import partial

import mujoco
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from vlm_social_nav.sim import humanoid
from vlm_social_nav.sim.camera import (
    Camera,
    CameraConfig,
    geom_sample_points,
    projected_box,
    segmentation_box,
)
from vlm_social_nav.sim.lidar import Lidar, LidarConfig
from vlm_social_nav.sim.mjcf import GeometryConfig, MountSpec, build_mjcf, static_boxes
from vlm_social_nav.sim.pedestrians import (
    Crowd,
    Pedestrian,
    PedestrianConfig,
    ScriptedEvent,
    make_behavior,
)
from vlm_social_nav.sim.scenario import PedestrianSpec, Scenario
from vlm_social_nav.types import (
    Command,
    Detection,
    DoorState,
    DoorZone,
    Observation,
    PedestrianEvent,
    PedestrianStep,
    PersonState,
    RobotLimits,
    RobotState,
    SceneDescription,
    world_to_robot,
)

PARKED_Z = -50.0  # unused pedestrian figures wait below the floor, out of every ray [m]


class WorldConfig(BaseModel):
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
        self.scenario = scenario
        self.config = config = config or WorldConfig()
        self.dt = config.dt
        limits = config.limits
        self.boxes = static_boxes(scenario, config.geometry)
        crowd_max = scenario.crowd.count[1] if scenario.crowd is not None else 0
        self.n_slots = len(scenario.pedestrians) + crowd_max
        mount = MountSpec(
            lidar_height=config.lidar.height, camera_height=config.camera.mount_height,
            camera_forward=config.camera.mount_forward,
            camera_pitch=math.radians(config.camera.pitch), camera_fovy=config.camera.fovy,
            image_width=config.camera.width, image_height=config.camera.height,
            antialias_samples=config.camera.antialias_samples,
        )
        self.mjcf = build_mjcf(scenario, self.boxes, self.n_slots, limits.radius,
                               limits.height, mount)
        self.model = mujoco.MjModel.from_xml_string(self.mjcf)
        self.data = mujoco.MjData(self.model)
        self._index_model()
        self.lidar = Lidar(self.model, config.lidar, self._robot_body)
        self.camera = Camera(self.model, config.camera)

        # Boxes that start below the robot's top (not lintels) collide with it.
        solid = [b for b in self.boxes if b.z0 < limits.height]
        self._solid_centers = np.array([[b.cx, b.cy] for b in solid]).reshape(-1, 2)
        self._solid_half = np.array([[b.hx, b.hy] for b in solid]).reshape(-1, 2)
        self._solid_cos = np.cos([b.yaw for b in solid])
        self._solid_sin = np.sin([b.yaw for b in solid])
        # Pedestrians feel each wall once, as its centre line (navground's SocialForce sums
        # one potential per segment and ignores the body radius, so a box's four edges and a
        # door post's would add up to a barrier across a 0.95 m door); boxes by their edges.
        self._edges = [tuple(w.segment) for w in scenario.map.walls] + [
            e for b in solid if b.kind == "box" for e in b.edges()
        ]
        self.walls: list[tuple[float, float, float, float]] = [
            tuple(w.segment) for w in scenario.map.walls
        ] + [e for b in solid if b.kind != "wall" for e in b.edges()]
        self.door_zones = [self._door_zone(i) for i in range(len(scenario.map.doors))]

        self.t = 0.0
        self.tick = -1  # no episode yet
        self.events: list[PedestrianEvent] = []
        self._pedestrians: list[Pedestrian] = []
        self._crowd: Crowd | None = None
        self._obs: Observation | None = None

    # -- model bookkeeping -------------------------------------------------------------------
    def _index_model(self) -> None:
        m = self.model
        self._robot_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "robot")
        self._robot_mocap = int(m.body_mocapid[self._robot_body])
        self._ped_mocap, self._ped_qpos, self._ped_geoms, self._gesture_geoms = [], [], [], []
        root_of_geom = m.body_rootid[m.geom_bodyid]
        for i in range(self.n_slots):
            body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"ped{i}")
            self._ped_mocap.append(int(m.body_mocapid[body]))
            joints = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"ped{i}_{j}")
                      for j in humanoid.JOINTS]
            self._ped_qpos.append(np.array([m.jnt_qposadr[j] for j in joints]))
            self._ped_geoms.append(np.flatnonzero(root_of_geom == body))
            self._gesture_geoms.append(np.array(
                [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"ped{i}_{g}")
                 for g in humanoid.GESTURE_GEOMS]))
        self._door_geoms = []
        for i in range(len(self.scenario.map.doors)):
            names = [b.name for b in self.boxes if b.kind == "door" and b.door == i]
            self._door_geoms.append(np.array(
                [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n) for n in names]))

    def _door_zone(self, i: int) -> DoorZone:
        door = self.scenario.map.doors[i]
        return DoorZone(id=i, center=(float(door.center[0]), float(door.center[1])),
                        width=door.width, yaw=door.yaw, zone_depth=door.zone_depth)

    # -- episode -----------------------------------------------------------------------------
    def reset(self, seed: int) -> Observation:
        """Start an episode; every random draw comes from `np.random.default_rng(seed)`."""
        self.rng = rng = np.random.default_rng(seed)
        self.seed = seed
        sc = self.scenario
        jx, jy, jth = sc.randomization.robot_start_jitter
        sx, sy, sth = sc.robot.start
        self._robot = RobotState(
            x=sx + rng.uniform(-jx, jx), y=sy + rng.uniform(-jy, jy),
            theta=math.remainder(sth + rng.uniform(-jth, jth), 2 * math.pi),
        )
        self._start = (self._robot.x, self._robot.y)
        gx, gy = sc.randomization.robot_goal_jitter
        self._goal = (sc.robot.goal[0] + rng.uniform(-gx, gx),
                      sc.robot.goal[1] + rng.uniform(-gy, gy))
        pedestrians = [self._scripted_pedestrian(i, spec, rng)
                       for i, spec in enumerate(sc.pedestrians)]
        if sc.crowd is not None:
            pedestrians += self._crowd_pedestrians(len(pedestrians), rng)
        self._pedestrians = pedestrians
        self._crowd = Crowd(pedestrians, self._edges, self.config.pedestrians)
        self.t = 0.0
        self.tick = 0
        self.events = []
        self._sync()
        self._obs = self._observe()
        return self._obs

    def _scripted_pedestrian(
        self, index: int, spec: PedestrianSpec, rng: np.random.Generator
    ) -> Pedestrian:
        jx, jy = self.scenario.randomization.pedestrian_start_jitter
        start = np.array([spec.start[0] + rng.uniform(-jx, jx),
                          spec.start[1] + rng.uniform(-jy, jy)])
        speed = rng.uniform(*spec.speed)
        delay = rng.uniform(*spec.start_delay)
        events = []
        for event in spec.events:
            at_time = rng.uniform(*event.when.at_time) if event.when.at_time else None
            within = rng.uniform(*event.when.robot_within) if event.when.robot_within else None
            duration = rng.uniform(*event.duration) if event.duration else math.inf
            events.append(ScriptedEvent(event.action, at_time, within, duration))
        return self._make_pedestrian(index, start, list(spec.waypoints), speed, spec.radius,
                                     delay, spec.loop, events, spec.behavior)

    def _make_pedestrian(
        self, index: int, start: np.ndarray, waypoints: list[tuple[float, float]], speed: float,
        radius: float, delay: float, loop: bool, events: list[ScriptedEvent], behavior: str,
    ) -> Pedestrian:
        first = np.asarray(waypoints[0]) - start
        return Pedestrian(
            id=index, position=start, waypoints=waypoints, speed=speed, radius=radius,
            start_delay=delay, loop=loop, events=events,
            behavior=make_behavior(behavior, radius, speed, self.config.pedestrians),
            yaw=math.atan2(first[1], first[0]), mode="delay" if delay > 0 else "walk",
        )

    def _crowd_pedestrians(self, first_id: int, rng: np.random.Generator) -> list[Pedestrian]:
        crowd = self.scenario.crowd
        assert crowd is not None
        count = int(rng.integers(crowd.count[0], crowd.count[1] + 1))
        taken = [np.array([self._robot.x, self._robot.y]), np.asarray(self._goal)]
        out = []
        for k in range(count):
            start = self._free_point(rng, crowd.area, taken, crowd.min_separation)
            taken.append(start)
            waypoints = [tuple(self._free_point(rng, crowd.area, [], 0.0))
                         for _ in range(crowd.waypoints)]
            speed = rng.uniform(*crowd.speed)
            out.append(self._make_pedestrian(first_id + k, start, waypoints, speed, 0.25, 0.0,
                                             True, [], crowd.behavior))
        return out

    def _free_point(
        self, rng: np.random.Generator, area: tuple[float, float, float, float],
        taken: list[np.ndarray], separation: float, tries: int = 200,
    ) -> np.ndarray:
        """A uniform point in `area`, clear of the map's boxes and of the `taken` points."""
        xmin, ymin, xmax, ymax = area
        point = np.array([rng.uniform(xmin, xmax), rng.uniform(ymin, ymax)])
        for _ in range(tries):
            clear_of_map = self._distance_to_solids(point) > 0.5
            clear_of_others = all(np.hypot(*(point - p)) >= separation for p in taken)
            if clear_of_map and clear_of_others:
                return point
            point = np.array([rng.uniform(xmin, xmax), rng.uniform(ymin, ymax)])
        return point

    def step(self, command: Command) -> Observation:
        """Advance one control period under `command`; returns the new observation."""
        if self._crowd is None:
            raise RuntimeError("World.step() before reset(seed)")
        if not (math.isfinite(command.v) and math.isfinite(command.w)):
            raise ValueError(f"command must be finite, got v={command.v}, w={command.w}")
        dt = self.dt
        before = self._robot
        executed = limit_command(before, command, self.config.limits, dt)
        self._robot = integrate_unicycle(before, executed.v, executed.w, dt)
        robot_xy = np.array([before.x, before.y])
        robot_vel = np.array([executed.v * math.cos(before.theta),
                              executed.v * math.sin(before.theta)])
        self.events.extend(self._crowd.step(self.t, dt, robot_xy, robot_vel,
                                            self.config.limits.radius))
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
            PedestrianStep(id=p.id, x=float(p.position[0]), y=float(p.position[1]),
                           vx=float(p.velocity[0]), vy=float(p.velocity[1]), radius=p.radius,
                           gesturing=self._crowd.gesturing(p))
            for p in self._pedestrians
        ]

    def _distance_to_solids(self, point: np.ndarray) -> float:
        """Distance from a point to the nearest solid box footprint [m] (0 inside one)."""
        if len(self._solid_centers) == 0:
            return math.inf
        d = point - self._solid_centers
        local = np.stack([self._solid_cos * d[:, 0] + self._solid_sin * d[:, 1],
                          -self._solid_sin * d[:, 0] + self._solid_cos * d[:, 1]], axis=1)
        outside = np.maximum(np.abs(local) - self._solid_half, 0.0)
        return float(np.min(np.hypot(outside[:, 0], outside[:, 1])))

    def collision(self) -> bool:
        """The robot's footprint touches a wall, a door frame, a box or a person."""
        r = self.config.limits.radius
        point = np.array([self._robot.x, self._robot.y])
        if self._distance_to_solids(point) < r:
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
        d.mocap_pos[self._robot_mocap] = (r.x, r.y, 0.0)
        d.mocap_quat[self._robot_mocap] = (math.cos(r.theta / 2), 0, 0, math.sin(r.theta / 2))
        for slot in range(self.n_slots):
            mocap = self._ped_mocap[slot]
            if slot < len(self._pedestrians):
                p = self._pedestrians[slot]
                d.mocap_pos[mocap] = (p.position[0], p.position[1], 0.0)
                d.mocap_quat[mocap] = (math.cos(p.yaw / 2), 0, 0, math.sin(p.yaw / 2))
                d.qpos[self._ped_qpos[slot]] = humanoid.pose_angles(p.phase, p.amplitude,
                                                                     p.gesture)
            else:
                d.mocap_pos[mocap] = (0.0, 0.0, PARKED_Z)
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_camlight(self.model, d)

    def _observe(self) -> Observation:
        r = self._robot
        scan, points = self.lidar.scan(self.data, r.x, r.y, r.theta, self.rng)
        tick = self.tick
        return Observation(
            t=self.t, state=r, goal=self._goal, scan=scan, obstacles=points,
            render=partial(self._render_at, tick), scene=self._scene(),
            truth=CameraTruth(self, tick),
        )

    def _scene(self) -> SceneDescription:
        r = self._robot
        assert self._crowd is not None
        c, s = math.cos(r.theta), math.sin(r.theta)
        people = []
        if self._pedestrians:
            xy = world_to_robot(np.array([p.position for p in self._pedestrians]), r)
            for p, (x, y) in zip(self._pedestrians, xy, strict=True):
                vx, vy = p.velocity
                people.append(PersonState(
                    x=float(x), y=float(y), vx=float(c * vx + s * vy), vy=float(-s * vx + c * vy),
                    radius=p.radius, gesturing=self._crowd.gesturing(p), person_id=p.id))
        doors = []
        for zone in self.door_zones:
            (x, y), = world_to_robot(np.array([zone.center]), r)
            nx, ny = zone.normal
            doors.append(DoorState(x=float(x), y=float(y), width=zone.width,
                                   normal_x=c * nx + s * ny, normal_y=-s * nx + c * ny))
        return SceneDescription(people=tuple(people), doors=tuple(doors))

    # -- camera ------------------------------------------------------------------------------
    def _check_tick(self, tick: int) -> None:
        if tick != self.tick:
            raise RuntimeError(
                f"stale observation: it is from tick {tick}, the world is at tick {self.tick}; "
                "render a frame before stepping the world"
            )

    def _render_at(self, tick: int) -> np.ndarray:
        self._check_tick(tick)
        return self.camera.render(self.data)

    def render_camera(self) -> np.ndarray:
        """The robot's camera frame now (HxWx3 uint8 RGB)."""
        return self.camera.render(self.data)

    def render_segmentation(self) -> np.ndarray:
        """The camera's per-pixel MuJoCo geom ids now (HxW int32, -1: nothing)."""
        return self.camera.render_segmentation(self.data)

    def person_geoms(self, index: int) -> np.ndarray:
        """MuJoCo geom ids of pedestrian `index`'s figure (for segmentation masks)."""
        return self._ped_geoms[index]

    def door_geoms(self, index: int) -> np.ndarray:
        """MuJoCo geom ids of door `index`'s frame (posts and lintel)."""
        return self._door_geoms[index]

    def detection_targets(self) -> list[tuple[str, int, np.ndarray, np.ndarray]]:
        """What a detector should find: (kind, track id, geom ids, visibility test points)."""
        assert self._crowd is not None
        d = self.data
        targets = []
        for p in self._pedestrians:
            geoms = self._ped_geoms[p.id]
            refs = np.array([[p.position[0], p.position[1], h]
                             for h in (humanoid.HEAD_HEIGHT, 1.2, humanoid.HIP_HEIGHT, 0.4)])
            targets.append(("person", p.id, geoms, refs))
            if self._crowd.gesturing(p):
                hand = self._gesture_geoms[p.id]
                targets.append(("gesture", p.id, hand, d.geom_xpos[hand].copy()))
        for i, geoms in enumerate(self._door_geoms):
            targets.append(("door", i, geoms, d.geom_xpos[geoms].copy()))
        return targets

    def visible(self, cam_pos: np.ndarray, geoms: np.ndarray, refs: np.ndarray) -> bool:
        """True if a straight line from the camera reaches one of `refs` unblocked."""
        geomid = np.zeros(1, dtype=np.int32)
        for ref in refs:
            vec = ref - cam_pos
            x = mujoco.mj_ray(self.model, self.data, cam_pos, vec, None, 1, self._robot_body,
                              geomid)
            if x < 0 or x >= 0.999 or int(geomid[0]) in geoms:
                return True
        return False

    def close(self) -> None:
        self.camera.close()


class CameraTruth:
    """Ground-truth detections for one tick's observation (what the ground_truth detector reads).

    `from_projection()` projects each visible entity's geometry into the camera model (no
    rendering; occlusion by a line-of-sight test); `from_segmentation()` renders the
    segmentation and boxes each entity's visible pixels. Both refuse to run once the world has
    stepped past this observation's tick.
    """

    def __init__(self, world: World, tick: int) -> None:
        self._world = world
        self.tick = tick

    @property
    def image_size(self) -> tuple[int, int]:
        cam = self._world.config.camera
        return cam.width, cam.height

    def from_projection(self) -> list[Detection]:
        world = self._world
        world._check_tick(self.tick)
        cam_pos, cam_mat = world.camera.pose(world.data)
        out = []
        for kind, track, geoms, refs in world.detection_targets():
            if not world.visible(cam_pos, geoms, refs):
                continue
            points = geom_sample_points(world.model, world.data, geoms, cam_pos)
            box = projected_box(points, cam_pos, cam_mat, world.config.camera)
            if box is not None:
                out.append(Detection(kind=kind, box=box, score=1.0, track_id=track))
        return out

    def from_segmentation(self) -> list[Detection]:
        world = self._world
        world._check_tick(self.tick)
        seg = world.render_segmentation()
        out = []
        for kind, track, geoms, _ in world.detection_targets():
            box = segmentation_box(seg, geoms, world.config.camera.min_pixels)
            if box is not None:
                out.append(Detection(kind=kind, box=box, score=1.0, track_id=track))
        return out
