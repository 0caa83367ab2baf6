"""What a `World` builds once from its scenario: the MuJoCo model and its index, the solid
footprints the robot collides with, the pedestrians' line obstacles, the walls of the record
and the door zones.

All of it comes from one list of static boxes (`mjcf.static_boxes`), so what collides is what
the lidar hits, what the camera sees and what the people walk around. Nothing here draws a
random number or changes after it is built.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from vlm_social_nav.sim import humanoid
from vlm_social_nav.sim.camera import CameraConfig
from vlm_social_nav.sim.lidar import LidarConfig
from vlm_social_nav.sim.mjcf import MountSpec, StaticBox
from vlm_social_nav.sim.scenario import Scenario
from vlm_social_nav.types import DoorZone

Segment = tuple[float, float, float, float]  # (x1, y1, x2, y2) world frame [m]


def mount_spec(lidar: LidarConfig, camera: CameraConfig) -> MountSpec:
    """Where the lidar and the camera sit on the robot, as the MJCF needs it."""
    return MountSpec(
        lidar_height=lidar.height,
        camera_height=camera.mount_height,
        camera_forward=camera.mount_forward,
        camera_pitch=math.radians(camera.pitch),
        camera_fovy=camera.fovy,
        image_width=camera.width,
        image_height=camera.height,
        antialias_samples=camera.antialias_samples,
    )


@dataclass(frozen=True)
class ModelIndex:
    """MuJoCo ids of what the world moves or looks for, by pedestrian slot and door index."""

    robot_body: int
    robot_mocap: int
    ped_mocap: list[int]  # per slot
    ped_qpos: list[np.ndarray]  # per slot: qpos addresses of humanoid.JOINTS
    ped_geoms: list[np.ndarray]  # per slot: every geom of the figure
    gesture_geoms: list[np.ndarray]  # per slot: the raised hand (humanoid.GESTURE_GEOMS)
    door_geoms: list[np.ndarray]  # per door: posts and lintel


def index_model(
    model: mujoco.MjModel, n_slots: int, boxes: list[StaticBox], n_doors: int
) -> ModelIndex:
    """Look the names `mjcf.build_mjcf` gave up in the compiled model."""

    def geom_id(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)

    robot_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "robot")
    root_of_geom = model.body_rootid[model.geom_bodyid]
    ped_mocap, ped_qpos, ped_geoms, gesture_geoms = [], [], [], []
    for i in range(n_slots):
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"ped{i}")
        ped_mocap.append(int(model.body_mocapid[body]))
        joints = [
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"ped{i}_{j}")
            for j in humanoid.JOINTS
        ]
        ped_qpos.append(np.array([model.jnt_qposadr[j] for j in joints]))
        ped_geoms.append(np.flatnonzero(root_of_geom == body))
        gesture_geoms.append(np.array([geom_id(f"ped{i}_{g}") for g in humanoid.GESTURE_GEOMS]))
    door_geoms = [
        np.array([geom_id(b.name) for b in boxes if b.kind == "door" and b.door == i])
        for i in range(n_doors)
    ]
    return ModelIndex(
        robot_body=robot_body,
        robot_mocap=int(model.body_mocapid[robot_body]),
        ped_mocap=ped_mocap,
        ped_qpos=ped_qpos,
        ped_geoms=ped_geoms,
        gesture_geoms=gesture_geoms,
        door_geoms=door_geoms,
    )


class Footprints:
    """The floor footprints of the solid boxes (oriented rectangles), for distance queries."""

    def __init__(self, solid: list[StaticBox]) -> None:
        self.centers = np.array([[b.cx, b.cy] for b in solid]).reshape(-1, 2)
        self.half = np.array([[b.hx, b.hy] for b in solid]).reshape(-1, 2)
        self.cos = np.cos([b.yaw for b in solid])
        self.sin = np.sin([b.yaw for b in solid])

    def distance(self, point: np.ndarray) -> float:
        """Distance from a point to the nearest footprint [m] (0 inside one, inf: none)."""
        if len(self.centers) == 0:
            return math.inf
        d = point - self.centers
        local = np.stack(
            [self.cos * d[:, 0] + self.sin * d[:, 1], -self.sin * d[:, 0] + self.cos * d[:, 1]],
            axis=1,
        )
        outside = np.maximum(np.abs(local) - self.half, 0.0)
        return float(np.min(np.hypot(outside[:, 0], outside[:, 1])))


def solid_boxes(boxes: list[StaticBox], robot_height: float) -> list[StaticBox]:
    """The boxes the robot collides with: those starting below its top (not lintels)."""
    return [b for b in boxes if b.z0 < robot_height]


def pedestrian_edges(scenario: Scenario, solid: list[StaticBox]) -> list[Segment]:
    """The line obstacles people walk around: each wall once, as its centre line, and boxes by
    their edges.

    navground's SocialForce sums one potential per segment and ignores the body radius, so a
    wall box's four edges and a door post's would add up to a barrier across a 0.95 m door.
    """
    return [tuple(w.segment) for w in scenario.map.walls] + [
        e for b in solid if b.kind == "box" for e in b.edges()
    ]


def wall_segments(scenario: Scenario, solid: list[StaticBox]) -> list[Segment]:
    """The walls of the episode record: wall centre lines, box and door-post edges."""
    return [tuple(w.segment) for w in scenario.map.walls] + [
        e for b in solid if b.kind != "wall" for e in b.edges()
    ]


def door_zones(scenario: Scenario) -> list[DoorZone]:
    """The scenario's doors as the zones the metrics and the oracle use."""
    return [
        DoorZone(
            id=i,
            center=(float(d.center[0]), float(d.center[1])),
            width=d.width,
            yaw=d.yaw,
            zone_depth=d.zone_depth,
        )
        for i, d in enumerate(scenario.map.doors)
    ]
