"""Camera ground truth: the boxes a perfect detector would return for one tick.

`CameraTruth` is what the simulator attaches as `Observation.truth` (a `GroundTruthSource`):
`from_projection()` projects each visible entity's geometry into the camera model (no
rendering; occlusion by a line-of-sight test), `from_segmentation()` renders the
segmentation and boxes each entity's visible pixels. Both refuse to run once the world has
stepped past the observation's tick (`World.require_tick`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

from vlm_social_nav.sim import humanoid
from vlm_social_nav.sim.camera import geom_sample_points, projected_box, segmentation_box
from vlm_social_nav.types import Detection

if TYPE_CHECKING:
    from vlm_social_nav.sim.world import World

# Heights on a person's axis a line of sight may reach to count the person visible [m].
PERSON_REFERENCE_HEIGHTS = (humanoid.HEAD_HEIGHT, 1.2, humanoid.HIP_HEIGHT, 0.4)

Target = tuple[str, int, np.ndarray, np.ndarray]  # kind, track id, geom ids, test points


def detection_targets(world: World) -> list[Target]:
    """What a detector should find: (kind, track id, geom ids, visibility test points)."""
    index, data = world.index, world.data
    targets: list[Target] = []
    for p in world.pedestrians:
        refs = np.array([[p.x, p.y, h] for h in PERSON_REFERENCE_HEIGHTS])
        targets.append(("person", p.id, index.ped_geoms[p.id], refs))
        if p.gesturing:
            hand = index.gesture_geoms[p.id]
            targets.append(("gesture", p.id, hand, data.geom_xpos[hand].copy()))
    for i, geoms in enumerate(index.door_geoms):
        targets.append(("door", i, geoms, data.geom_xpos[geoms].copy()))
    return targets


def visible(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    robot_body: int,
    cam_pos: np.ndarray,
    geoms: np.ndarray,
    refs: np.ndarray,
) -> bool:
    """True if a straight line from the camera reaches one of `refs` unblocked."""
    geomid = np.zeros(1, dtype=np.int32)
    for ref in refs:
        vec = ref - cam_pos
        x = mujoco.mj_ray(model, data, cam_pos, vec, None, 1, robot_body, geomid)
        if x < 0 or x >= 0.999 or int(geomid[0]) in geoms:
            return True
    return False


class CameraTruth:
    """Ground-truth detections for one tick's observation (a `types.GroundTruthSource`)."""

    def __init__(self, world: World, tick: int) -> None:
        self._world = world
        self.tick = tick

    @property
    def image_size(self) -> tuple[int, int]:
        cam = self._world.config.camera
        return cam.width, cam.height

    def from_projection(self) -> list[Detection]:
        world = self._world
        world.require_tick(self.tick)
        cam_pos, cam_mat = world.camera.pose(world.data)
        out = []
        for kind, track, geoms, refs in detection_targets(world):
            if not visible(world.model, world.data, world.index.robot_body, cam_pos, geoms, refs):
                continue
            points = geom_sample_points(world.model, world.data, geoms, cam_pos)
            box = projected_box(points, cam_pos, cam_mat, world.config.camera)
            if box is not None:
                out.append(Detection(kind=kind, box=box, score=1.0, track_id=track))
        return out

    def from_segmentation(self) -> list[Detection]:
        world = self._world
        world.require_tick(self.tick)
        seg = world.render_segmentation()
        out = []
        for kind, track, geoms, _ in detection_targets(world):
            box = segmentation_box(seg, geoms, world.config.camera.min_pixels)
            if box is not None:
                out.append(Detection(kind=kind, box=box, score=1.0, track_id=track))
        return out
