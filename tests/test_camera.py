"""The egocentric camera: frames render offscreen, on demand, and agree with the projection."""

from __future__ import annotations

import subprocess
import sys
import threading

import mujoco
import numpy as np
import pytest

from vlm_social_nav.sim.camera import (
    CameraConfig,
    preload_triton,
    project_points,
    segmentation_box,
)
from vlm_social_nav.sim.scenario import parse_scenario
from vlm_social_nav.sim.world import World, WorldConfig
from vlm_social_nav.types import Command


def room(pedestrians=(), start=(0.0, 0.0, 0.0)):
    walls = [{"segment": [-5, 3, 8, 3]}, {"segment": [-5, -3, 8, -3]},
             {"segment": [-5, -3, -5, 3]}, {"segment": [8, -3, 8, 3]}]
    return parse_scenario({
        "name": "camera_room", "expected": "none", "timeout": 10.0, "map": {"walls": walls},
        "robot": {"start": list(start), "goal": [4.0, 0.0]}, "pedestrians": list(pedestrians),
    })


STANDING = {"start": [3.0, 0.3], "waypoints": [[-3.0, 0.3]], "start_delay": 100.0}


def stock_frame(world: World) -> tuple[np.ndarray, np.ndarray]:
    """The RGB frame and segmentation ids of a mujoco.Renderer with its own GL context."""
    cam = world.config.camera
    preload_triton()  # as every camera does before its first frame (else triton segfaults)
    renderer = mujoco.Renderer(world.model, height=cam.height, width=cam.width)
    try:
        renderer.update_scene(world.data, camera=world.camera.camera_id)
        rgb = renderer.render().copy()
        renderer.enable_segmentation_rendering()
        renderer.update_scene(world.data, camera=world.camera.camera_id)
        seg = renderer.render()[:, :, 0].copy()
    finally:
        renderer.close()
    return rgb, seg


def test_cameras_sharing_the_gl_context_render_what_their_own_renderer_would():
    """Two worlds of other geometry alive at once, rendered in turn, one closed, and a camera
    in another thread: every frame equals a stock mujoco.Renderer's of that world."""
    first = World(room([STANDING]))
    second = World(room([], start=(1.0, 1.0, 0.5)), WorldConfig(camera=CameraConfig(fovy=60.0)))
    first.reset(0)
    second.reset(0)
    for world in (first, second, first, second):
        rgb, seg = stock_frame(world)
        assert np.array_equal(world.camera.render(world.data), rgb)
        ids = world.camera.render_segmentation(world.data)
        assert np.array_equal(ids >= 0, seg >= 0)  # the same pixels show a geom
    assert not np.array_equal(first.camera.render(first.data), second.camera.render(second.data))
    first.close()
    rgb, _ = stock_frame(second)
    assert np.array_equal(second.camera.render(second.data), rgb)
    out: list[np.ndarray] = []
    third = World(room([STANDING]))
    third.reset(0)
    worker = threading.Thread(target=lambda: out.append(third.camera.render(third.data)))
    worker.start()
    worker.join(timeout=60)
    assert len(out) == 1 and np.array_equal(out[0], stock_frame(third)[0])
    second.close()


def test_projection_of_points_in_front_of_the_camera():
    world = World(room())
    world.reset(0)
    cam = world.config.camera
    pos, mat = world.camera.pose(world.data)
    assert pos == pytest.approx([cam.mount_forward, 0.0, cam.mount_height])
    ahead = pos + np.array([2.0, 0.0, 0.0])
    left_up = pos + np.array([2.0, 0.5, 0.25])
    pix, depth = project_points(np.stack([ahead, left_up]), pos, mat, cam)
    assert pix[0] == pytest.approx([cam.width / 2, cam.height / 2])
    assert pix[1] == pytest.approx([cam.width / 2 - cam.focal * 0.25,
                                    cam.height / 2 - cam.focal * 0.125])
    assert depth == pytest.approx([2.0, 2.0])
    assert cam.fovx == pytest.approx(2 * np.degrees(np.arctan(160 / cam.focal)))


def test_frames_render_only_on_demand_and_are_not_blank():
    world = World(room([STANDING]))
    obs = world.reset(0)
    for _ in range(5):
        obs = world.step(Command(0.2, 0.0))
    assert world.camera.frames_rendered == 0 and world.camera._renderer is None
    assert not obs.has_image
    frame = obs.image()
    assert obs.has_image and obs.image() is frame  # cached: one render per observation
    assert world.camera.frames_rendered == 1
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8
    assert float(frame.std()) > 10.0  # floor, walls, sky and a person: not one colour
    small = World(room(), WorldConfig(camera=CameraConfig(width=160, height=120)))
    assert small.reset(0).image().shape == (120, 160, 3)
    world.close()


def test_person_pixels_are_where_the_projection_says():
    with_person = World(room([STANDING]))
    obs = with_person.reset(0)
    frame = obs.image()
    seg = with_person.render_segmentation()
    mask = np.isin(seg, with_person.person_geoms(0))
    assert mask.sum() > 300
    (projected,) = [d for d in obs.truth.from_projection() if d.kind == "person"]
    x1, y1, x2, y2 = projected.box
    rows, cols = np.nonzero(mask)
    inside = (cols >= x1 - 1) & (cols < x2 + 1) & (rows >= y1 - 1) & (rows < y2 + 1)
    assert inside.mean() == 1.0
    seg_box = segmentation_box(seg, with_person.person_geoms(0), 1)
    np.testing.assert_allclose(seg_box, projected.box, atol=2.0)
    # the RGB frame differs from the empty room exactly around the person
    # the segmentation pass leaves the RGB rendering as it was
    np.testing.assert_array_equal(with_person.render_camera(), frame)
    empty = World(room()).reset(0).image()
    changed = np.any(np.abs(frame.astype(int) - empty.astype(int)) > 30, axis=2)
    rows, cols = np.nonzero(changed)
    assert changed.sum() > 0.8 * mask.sum()
    within = (cols >= x1 - 2) & (cols < x2 + 2) & (rows >= y1 - 2) & (rows < y2 + 2)
    assert within.mean() > 0.98


@pytest.mark.parametrize("pitch", [-10.0, 15.0])
def test_tilted_camera_render_and_projection_agree(pitch: float):
    world = World(room([STANDING]), WorldConfig(camera={"pitch": pitch}))
    obs = world.reset(0)
    (projected,) = obs.truth.from_projection()
    (segmented,) = obs.truth.from_segmentation()
    np.testing.assert_allclose(segmented.box, projected.box, atol=2.0)
    level = World(room([STANDING])).reset(0).truth.from_projection()[0]
    centre = (projected.box[1] + projected.box[3]) / 2
    level_centre = (level.box[1] + level.box[3]) / 2
    # looking down moves the person up in the image, looking up moves it down
    assert (centre < level_centre) == (pitch > 0)


def test_osmesa_renders_too(tmp_path):
    """The OSMesa fallback (MUJOCO_GL=osmesa) renders the same scene in a fresh process."""
    import ctypes.util
    import os
    import subprocess
    import sys

    if ctypes.util.find_library("OSMesa") is None:
        pytest.skip("libOSMesa is not installed")
    script = (
        "from vlm_social_nav.sim.scenario import load_scenario\n"
        "from vlm_social_nav.sim.world import World\n"
        "w = World(load_scenario('frontal_approach'))\n"
        "f = w.reset(0).image()\n"
        "print(f.shape, round(float(f.std()), 1))\n"
        "w.close()\n"
    )
    env = dict(os.environ, MUJOCO_GL="osmesa", PYOPENGL_PLATFORM="osmesa")
    done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                          text=True, timeout=120, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    shape, std = done.stdout.strip().rsplit(" ", 1)
    assert shape == "(240, 320, 3)" and float(std) > 10.0


def test_torchvision_after_a_rendered_frame_does_not_crash_the_process():
    # triton (via torchvision) loaded after Mesa has rendered used to segfault: camera.py
    # preloads it. A fresh process, so nothing the test session imported can hide it.
    pytest.importorskip("torchvision")
    script = (
        "from vlm_social_nav.sim.scenario import load_scenario\n"
        "from vlm_social_nav.sim.world import World, WorldConfig\n"
        "w = World(load_scenario('frontal_gesture'), WorldConfig()); w.reset(0)\n"
        "w.render_camera()\n"
        "import torchvision  # noqa: F401\n"
        "print(w.render_camera().shape)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=240
    )
    assert done.returncode == 0, (done.returncode, done.stderr[-2000:])
    assert "(240, 320, 3)" in done.stdout


def test_row_cross_product_is_numpys():
    from vlm_social_nav.sim.camera import _cross

    rng = np.random.default_rng(4)
    for rows in (1, 7, 300):
        a, b = rng.normal(size=(rows, 3)), rng.normal(size=(rows, 3))
        np.testing.assert_array_equal(_cross(a, b), np.cross(a, b))
    assert np.array_equal(_cross(np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]])), [[0, 0, 1.0]])
