"""Articulated pedestrian figures: the MJCF of one human and its joint angles per tick.

A pedestrian is a mocap body (moved by the pedestrian model) with a head, a torso, two arms
and two legs on hinge joints, set kinematically through `qpos` (no dynamics). Legs and arms
swing with a walking phase that advances with the distance walked; the stop gesture raises
the right arm sideways with the forearm up and the palm facing forward (toward the robot, as
the figure turns to face it while gesturing). The wave (the "proceed" gesture: go ahead)
stretches the right arm out sideways at shoulder height, elbow straight, swung a little
forward: the arm points along the way the robot should take, and no forearm stands up, so it
does not read as the stop gesture.

Body frame: x forward, y left, z up, origin on the floor between the feet. Sizes are those
of a 1.76 m adult.
"""

from __future__ import annotations

import math

import numpy as np

# Joint order in qpos for one figure (all hinges). The right shoulder has a second hinge
# (abduction, about x) and the right elbow bends about x: together they make the gesture.
JOINTS: tuple[str, ...] = (
    "hip_l",
    "knee_l",
    "hip_r",
    "knee_r",
    "shoulder_l",
    "shoulder_r",
    "shoulder_abd_r",
    "elbow_r",
)
HIP_HEIGHT = 0.95  # [m]
SHOULDER_HEIGHT = 1.42  # [m]
HEAD_HEIGHT = 1.65  # head centre [m]
HEIGHT = 1.76  # top of the head [m]
STRIDE = 1.4  # distance walked per full gait cycle [m]
GESTURE_ABDUCTION = -1.40  # right upper arm out to the side, slightly below horizontal [rad]
GESTURE_ELBOW = -1.75  # forearm up [rad]
WAVE_ABDUCTION = -1.57  # right arm out to the side, horizontal [rad]
WAVE_FLEXION = -0.35  # and swung a little forward (negative: forward) [rad]

SHIRTS = ((0.15, 0.35, 0.70), (0.70, 0.20, 0.15), (0.20, 0.55, 0.25), (0.85, 0.60, 0.10),
          (0.45, 0.25, 0.60), (0.10, 0.55, 0.60))
TROUSERS = ((0.12, 0.12, 0.18), (0.25, 0.22, 0.35), (0.30, 0.25, 0.20), (0.10, 0.20, 0.35))
SKINS = ((0.93, 0.76, 0.62), (0.76, 0.57, 0.42), (0.55, 0.38, 0.26), (0.98, 0.84, 0.72))

# Geoms that make up the gesture (what a gesture detector would box).
GESTURE_GEOMS: tuple[str, ...] = ("forearm_r", "hand_r")


def _rgba(color: tuple[float, float, float]) -> str:
    return f"{color[0]:.2f} {color[1]:.2f} {color[2]:.2f} 1"


def humanoid_xml(index: int) -> str:
    """The MJCF <body> of pedestrian `index` (a mocap body named 'ped{index}')."""
    p = f"ped{index}_"
    shirt = _rgba(SHIRTS[index % len(SHIRTS)])
    trousers = _rgba(TROUSERS[index % len(TROUSERS)])
    skin = _rgba(SKINS[index % len(SKINS)])
    shoes = "0.08 0.08 0.08 1"
    hip, sh = HIP_HEIGHT, SHOULDER_HEIGHT

    def leg(side: str, y: float) -> str:
        return f"""
      <body name="{p}thigh_{side}" pos="0 {y} {hip}">
        <joint name="{p}hip_{side}" type="hinge" axis="0 1 0"/>
        <geom name="{p}thigh_{side}" type="capsule" fromto="0 0 0 0 0 -0.45" size="0.07"
              rgba="{trousers}"/>
        <body name="{p}shin_{side}" pos="0 0 -0.45">
          <joint name="{p}knee_{side}" type="hinge" axis="0 1 0"/>
          <geom name="{p}shin_{side}" type="capsule" fromto="0 0 0 0 0 -0.41" size="0.055"
                rgba="{trousers}"/>
          <geom name="{p}foot_{side}" type="box" pos="0.05 0 -0.455" size="0.11 0.045 0.035"
                rgba="{shoes}"/>
        </body>
      </body>"""

    return f"""
    <body name="ped{index}" mocap="true" pos="0 0 0">
      <geom name="{p}pelvis" type="capsule" fromto="0 -0.10 {hip} 0 0.10 {hip}" size="0.10"
            rgba="{trousers}"/>
      <geom name="{p}torso" type="capsule" fromto="0 0 {hip + 0.10} 0 0 {sh - 0.06}"
            size="0.15" rgba="{shirt}"/>
      <geom name="{p}neck" type="capsule" fromto="0 0 {sh} 0 0 {HEAD_HEIGHT - 0.08}" size="0.05"
            rgba="{skin}"/>
      <geom name="{p}head" type="sphere" pos="0 0 {HEAD_HEIGHT}" size="0.11" rgba="{skin}"/>
      <geom name="{p}hair" type="sphere" pos="-0.02 0 {HEAD_HEIGHT + 0.03}" size="0.10"
            rgba="0.15 0.10 0.05 1"/>
      {leg("l", 0.10)}
      {leg("r", -0.10)}
      <body name="{p}upperarm_l" pos="0 0.21 {sh}">
        <joint name="{p}shoulder_l" type="hinge" axis="0 1 0"/>
        <geom name="{p}upperarm_l" type="capsule" fromto="0 0 0 0 0 -0.29" size="0.045"
              rgba="{shirt}"/>
        <geom name="{p}forearm_l" type="capsule" fromto="0 0 -0.29 0 0 -0.55" size="0.04"
              rgba="{skin}"/>
        <geom name="{p}hand_l" type="box" pos="0 0 -0.62" size="0.015 0.045 0.07"
              rgba="{skin}"/>
      </body>
      <body name="{p}upperarm_r" pos="0 -0.21 {sh}">
        <joint name="{p}shoulder_r" type="hinge" axis="0 1 0"/>
        <joint name="{p}shoulder_abd_r" type="hinge" axis="1 0 0"/>
        <geom name="{p}upperarm_r" type="capsule" fromto="0 0 0 0 0 -0.29" size="0.045"
              rgba="{shirt}"/>
        <body name="{p}forearm_r" pos="0 0 -0.29">
          <joint name="{p}elbow_r" type="hinge" axis="1 0 0"/>
          <geom name="{p}forearm_r" type="capsule" fromto="0 0 0 0 0 -0.26" size="0.04"
                rgba="{skin}"/>
          <geom name="{p}hand_r" type="box" pos="0 0 -0.33" size="0.015 0.05 0.08"
                rgba="{skin}"/>
        </body>
      </body>
    </body>"""


def pose_angles(phase: float, amplitude: float, gesture: float, wave: float = 0.0) -> np.ndarray:
    """Joint angles (in `JOINTS` order) for a gait `phase` [rad], a stop-gesture blend and a
    wave blend in [0, 1] (a person does one or the other, never both).

    `amplitude` in [0, 1] scales the swing (0 standing, 1 a brisk walk). Positive hip and
    shoulder angles move the limb backward; knees only bend backward.
    """
    swing = 0.38 * amplitude * math.sin(phase)
    knee_l = 0.6 * amplitude * max(0.0, math.sin(phase + 0.4 * math.pi))
    knee_r = 0.6 * amplitude * max(0.0, math.sin(phase + 1.4 * math.pi))
    arm = 0.7 * swing
    return np.array(
        [
            swing,
            knee_l,
            -swing,
            knee_r,
            -arm,
            arm * (1.0 - gesture - wave) + WAVE_FLEXION * wave,
            GESTURE_ABDUCTION * gesture + WAVE_ABDUCTION * wave,
            GESTURE_ELBOW * gesture,
        ]
    )
