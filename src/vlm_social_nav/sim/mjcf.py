"""The MuJoCo model of a scenario: floor, walls, door frames, the robot and the pedestrians.

Static geometry is first turned into plain oriented rectangles (`StaticBox`): the same list
builds the MJCF, the geometric collision test, the pedestrians' line obstacles and the wall
segments in the episode record, so what collides is what the lidar hits and the camera sees.
Everything is kinematic (mocap bodies and hinge joints set from Python): no contacts, no
dynamics, so `mj_kinematics` is all a tick needs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydantic import ConfigDict, Field

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.sim.humanoid import humanoid_xml
from vlm_social_nav.sim.scenario import Scenario


class GeometryConfig(FiniteModel):
    """How the scenario's map is turned into solid geometry."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    wall_height: float = Field(2.5, gt=0.0, description="height of walls [m]")
    door_height: float = Field(2.05, gt=0.0, description="clear height under the lintel [m]")
    door_post_width: float = Field(0.08, gt=0.0, description="door frame post width [m]")
    door_frame_depth: float = Field(0.16, gt=0.0, description="door frame depth [m]")


@dataclass(frozen=True)
class StaticBox:
    """An upright box standing on the floor (a wall piece, a door post, an obstacle box)."""

    name: str
    kind: str  # "wall" | "box" | "door"
    cx: float  # centre [m]
    cy: float
    hx: float  # half length along its own x [m]
    hy: float  # half width along its own y [m]
    yaw: float  # [rad]
    z0: float  # bottom [m]
    z1: float  # top [m]
    door: int = -1  # index of the door this frame part belongs to

    def corners(self) -> np.ndarray:
        """The four footprint corners (4, 2) in the world frame, counter-clockwise."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        local = np.array([[self.hx, self.hy], [-self.hx, self.hy], [-self.hx, -self.hy],
                          [self.hx, -self.hy]])
        return np.stack([self.cx + c * local[:, 0] - s * local[:, 1],
                         self.cy + s * local[:, 0] + c * local[:, 1]], axis=1)

    def edges(self) -> list[tuple[float, float, float, float]]:
        k = self.corners().tolist()
        return [(*k[i], *k[(i + 1) % 4]) for i in range(4)]


def static_boxes(scenario: Scenario, geometry: GeometryConfig) -> list[StaticBox]:
    """All solid static geometry of the scenario's map, as boxes."""
    boxes: list[StaticBox] = []
    for i, wall in enumerate(scenario.map.walls):
        x1, y1, x2, y2 = wall.segment
        boxes.append(StaticBox(
            name=f"wall{i}", kind="wall", cx=(x1 + x2) / 2, cy=(y1 + y2) / 2,
            hx=math.hypot(x2 - x1, y2 - y1) / 2, hy=wall.thickness / 2,
            yaw=math.atan2(y2 - y1, x2 - x1), z0=0.0, z1=geometry.wall_height))
    for i, box in enumerate(scenario.map.boxes):
        boxes.append(StaticBox(
            name=f"box{i}", kind="box", cx=box.center[0], cy=box.center[1],
            hx=box.size[0] / 2, hy=box.size[1] / 2, yaw=box.yaw, z0=0.0, z1=box.height))
    for i, door in enumerate(scenario.map.doors):
        ux, uy = math.cos(door.yaw), math.sin(door.yaw)
        post = geometry.door_post_width
        offset = door.width / 2 + post / 2
        for side, sign in (("a", 1.0), ("b", -1.0)):
            boxes.append(StaticBox(
                name=f"door{i}_post_{side}", kind="door",
                cx=door.center[0] + sign * offset * ux, cy=door.center[1] + sign * offset * uy,
                hx=post / 2, hy=geometry.door_frame_depth / 2, yaw=door.yaw,
                z0=0.0, z1=geometry.door_height + post, door=i))
        boxes.append(StaticBox(
            name=f"door{i}_lintel", kind="door", cx=door.center[0], cy=door.center[1],
            hx=door.width / 2 + post, hy=geometry.door_frame_depth / 2, yaw=door.yaw,
            z0=geometry.door_height, z1=geometry.door_height + post, door=i))
        if geometry.wall_height > geometry.door_height + post:
            boxes.append(StaticBox(
                name=f"door{i}_header", kind="wall", cx=door.center[0], cy=door.center[1],
                hx=door.width / 2, hy=0.05, yaw=door.yaw,
                z0=geometry.door_height + post, z1=geometry.wall_height))
    return boxes


@dataclass(frozen=True)
class MountSpec:
    """Where the sensors sit on the robot (from the lidar and camera configs)."""

    lidar_height: float  # [m]
    camera_height: float  # [m]
    camera_forward: float  # [m] ahead of the robot's centre
    camera_pitch: float  # [rad], > 0 looks down
    camera_fovy: float  # vertical field of view [deg]
    image_width: int  # [px]
    image_height: int  # [px]
    antialias_samples: int = 0  # offscreen multisampling


COLORS = {
    "wall": "0.82 0.80 0.76 1",
    "box": "0.55 0.45 0.35 1",
    "door": "0.45 0.28 0.14 1",
    "robot": "0.20 0.20 0.22 1",
    "robot_plate": "0.65 0.65 0.68 1",
}


def _box_xml(box: StaticBox) -> str:
    half_z = (box.z1 - box.z0) / 2
    return (
        f'<geom name="{box.name}" type="box" pos="{box.cx:.4f} {box.cy:.4f} '
        f'{box.z0 + half_z:.4f}" size="{box.hx:.4f} {box.hy:.4f} {half_z:.4f}" '
        f'euler="0 0 {box.yaw:.6f}" rgba="{COLORS[box.kind]}"/>'
    )


def _robot_xml(radius: float, height: float, mount: MountSpec) -> str:
    p = mount.camera_pitch
    cam_up = f"{math.sin(p):.6f} 0 {math.cos(p):.6f}"
    mast_top = mount.camera_height - 0.03
    return f"""
    <body name="robot" mocap="true" pos="0 0 0">
      <geom name="robot_base" type="cylinder" pos="0 0 {height / 2:.4f}"
            size="{radius:.4f} {height / 2:.4f}" rgba="{COLORS['robot']}"/>
      <geom name="robot_plate" type="cylinder" pos="0 0 {height:.4f}"
            size="{radius:.4f} 0.006" rgba="{COLORS['robot_plate']}"/>
      <geom name="robot_lidar" type="cylinder" pos="0 0 {mount.lidar_height:.4f}"
            size="0.05 0.036" rgba="0.1 0.1 0.1 1"/>
      <geom name="robot_mast" type="box"
            pos="{mount.camera_forward - 0.05:.4f} 0 {(height + mast_top) / 2:.4f}"
            size="0.015 0.015 {max(0.01, (mast_top - height) / 2):.4f}"
            rgba="{COLORS['robot_plate']}"/>
      <geom name="robot_camera" type="box"
            pos="{mount.camera_forward - 0.03:.4f} 0 {mount.camera_height:.4f}"
            size="0.015 0.09 0.015" rgba="0.1 0.1 0.1 1"/>
      <camera name="ego" pos="{mount.camera_forward:.4f} 0 {mount.camera_height:.4f}"
              xyaxes="0 -1 0 {cam_up}" fovy="{mount.camera_fovy:.4f}"/>
    </body>"""


def build_mjcf(
    scenario: Scenario,
    boxes: list[StaticBox],
    n_pedestrians: int,
    robot_radius: float,
    robot_height: float,
    mount: MountSpec,
) -> str:
    """The MJCF text of the whole world."""
    xs = [b.cx for b in boxes] + [scenario.robot.start[0], scenario.robot.goal[0]]
    ys = [b.cy for b in boxes] + [scenario.robot.start[1], scenario.robot.goal[1]]
    cx, cy = (min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2
    floor_half = max(max(xs) - min(xs), max(ys) - min(ys)) / 2 + 20.0
    statics = "\n    ".join(_box_xml(b) for b in boxes)
    peds = "".join(humanoid_xml(i) for i in range(n_pedestrians))
    return f"""<mujoco model="{scenario.name}">
  <compiler angle="radian"/>
  <option timestep="0.01" gravity="0 0 0"/>
  <statistic extent="10" center="{cx:.3f} {cy:.3f} 1"/>
  <visual>
    <global offwidth="{mount.image_width}" offheight="{mount.image_height}"/>
    <quality shadowsize="0" offsamples="{mount.antialias_samples}"/>
    <map znear="0.005" zfar="8"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.35 0.35 0.35" specular="0.05 0.05 0.05"/>
  </visual>
  <default>
    <geom contype="0" conaffinity="0"/>
  </default>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.85 0.88 0.92"
             rgb2="0.6 0.65 0.7" width="64" height="64"/>
    <texture name="floor" type="2d" builtin="checker" rgb1="0.62 0.60 0.56"
             rgb2="0.55 0.53 0.50" width="256" height="256"/>
    <material name="floor" texture="floor" texrepeat="{floor_half:.1f} {floor_half:.1f}"/>
  </asset>
  <worldbody>
    <light name="sun" directional="true" castshadow="false" pos="{cx:.3f} {cy:.3f} 10"
           dir="0.3 0.2 -1" diffuse="0.45 0.45 0.45"/>
    <light name="fill" directional="true" castshadow="false" dir="-0.3 0.9 -0.5"
           diffuse="0.25 0.25 0.25" specular="0 0 0"/>
    <geom name="floor" type="plane" pos="{cx:.3f} {cy:.3f} 0"
          size="{floor_half:.1f} {floor_half:.1f} 0.1" material="floor"/>
    {statics}
    {_robot_xml(robot_radius, robot_height, mount)}
    {peds}
  </worldbody>
</mujoco>
"""
