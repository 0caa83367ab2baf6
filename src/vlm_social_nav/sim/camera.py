"""The egocentric RGB camera: offscreen rendering, segmentation and pinhole projection.

Rendering goes through `mujoco.Renderer` (EGL or OSMesa, chosen by MUJOCO_GL before mujoco
is imported), created on the first frame, so an episode that never looks costs nothing.
Every camera renders in one OpenGL context of the process (`SharedContextRenderer`, any
thread, one at a time): the first render context made in a fresh GL context costs about 0.2 s
here (llvmpipe's start-up), each later one about 0.02 s, so episode after episode in one worker
pays the start-up once. Each camera still has its own MuJoCo render context (its model's
textures and buffers); the pixels are the same as from a `mujoco.Renderer` of its own (tested).
The same pinhole model (square pixels, vertical field of view `fovy`) projects world points
into the image, which is how ground-truth boxes are made without rendering.

Pixel coordinates: x to the right, y down, (0, 0) the top-left corner of the image; a box is
(x1, y1, x2, y2) in continuous edge coordinates, so a one-pixel box has width 1.
"""

from __future__ import annotations

import atexit
import contextlib
import math
import os
import threading
import warnings
import weakref
from collections.abc import Iterator
from typing import Any

import mujoco
import numpy as np
from mujoco.rendering.classic import gl_context
from pydantic import ConfigDict, Field

from vlm_social_nav import gl
from vlm_social_nav.finite import FiniteModel


def preload_triton() -> None:
    """With EGL, load triton (when installed) before the first frame is rendered.

    triton (torchvision imports it, hence ultralytics and transformers' vision models) bundles
    its own LLVM; loaded after Mesa's llvmpipe has rendered through EGL, it segfaults the
    process. Loaded first (about 0.6 s, once per process), both work, so YOLO can run on
    simulated frames. Not with OSMesa: there triton loaded first breaks the renderer instead.
    """
    if os.environ.get("MUJOCO_GL", "egl").lower() != "egl":
        return
    with contextlib.suppress(ImportError):
        import triton  # noqa: F401


class CameraConfig(FiniteModel):
    """Defaults: a ZED 2i on a TurtleBot 2 mast, downscaled to 320x240."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    width: int = Field(320, ge=16, le=4096, description="image width [px]")
    height: int = Field(240, ge=16, le=4096, description="image height [px]")
    fovy: float = Field(70.0, gt=1.0, lt=179.0, description="vertical field of view [deg]")
    mount_height: float = Field(0.75, gt=0.0, description="lens height above the floor [m]")
    mount_forward: float = Field(0.10, description="lens ahead of the robot's centre [m]")
    pitch: float = Field(0.0, ge=-60.0, le=60.0, description="downward tilt [deg]")
    min_box_px: float = Field(
        2.0, ge=0.0, description="ground-truth boxes smaller than this (width or height) [px]"
    )
    min_pixels: int = Field(
        12, ge=1, description="segmentation: fewest visible pixels for a detection [px]"
    )
    antialias_samples: int = Field(
        0, ge=0, le=16, description="multisample anti-aliasing (0: off, about 3x faster)"
    )

    @property
    def focal(self) -> float:
        """Focal length [px] (square pixels)."""
        return (self.height / 2) / math.tan(math.radians(self.fovy) / 2)

    @property
    def fovx(self) -> float:
        """Horizontal field of view [deg]."""
        return math.degrees(2 * math.atan((self.width / 2) / self.focal))


def project_points(
    points: np.ndarray, cam_pos: np.ndarray, cam_mat: np.ndarray, config: CameraConfig
) -> tuple[np.ndarray, np.ndarray]:
    """World points (N, 3) -> pixel coordinates (N, 2) and depth along the optical axis (N,).

    `cam_mat` is MuJoCo's camera frame (columns: image right, image up, backward).
    """
    local = (np.asarray(points, dtype=float) - cam_pos) @ cam_mat
    depth = -local[:, 2]
    safe = np.where(depth > 1e-9, depth, np.nan)
    u = config.width / 2 + config.focal * local[:, 0] / safe
    v = config.height / 2 - config.focal * local[:, 1] / safe
    return np.stack([u, v], axis=1), depth


def projected_box(
    points: np.ndarray,
    cam_pos: np.ndarray,
    cam_mat: np.ndarray,
    config: CameraConfig,
    near: float = 0.05,
) -> tuple[float, float, float, float] | None:
    """The image box of a point set, clipped to the image; None when nothing is in view.

    Points behind the near plane are dropped (a body partly behind the camera is boxed by
    its visible part's points).
    """
    pix, depth = project_points(points, cam_pos, cam_mat, config)
    pix = pix[depth > near]
    if len(pix) == 0:
        return None
    x1, y1 = np.min(pix, axis=0)
    x2, y2 = np.max(pix, axis=0)
    x1, x2 = max(0.0, float(x1)), min(float(config.width), float(x2))
    y1, y2 = max(0.0, float(y1)), min(float(config.height), float(y2))
    if x2 - x1 < config.min_box_px or y2 - y1 < config.min_box_px:
        return None
    return (x1, y1, x2, y2)


def segmentation_box(
    seg: np.ndarray, geom_ids: np.ndarray, min_pixels: int
) -> tuple[float, float, float, float] | None:
    """The box around the pixels whose geom id is in `geom_ids`; None if too few."""
    mask = np.isin(seg, geom_ids)
    if int(mask.sum()) < min_pixels:
        return None
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    return (float(cols[0]), float(rows[0]), float(cols[-1] + 1), float(rows[-1] + 1))


def sphere_silhouettes(
    centers: np.ndarray, radii: np.ndarray, cam_pos: np.ndarray, samples: int = 16
) -> np.ndarray:
    """Points (N * samples, 3) on the circles where the view cone touches each sphere.

    Their projection is each sphere's exact image outline (an ellipse off the optical axis),
    so their pixel bounds are the spheres' box up to the polygon's sampling error (the
    polygon is circumscribed, so it contains the true outline).
    """
    to_center = centers - cam_pos
    dist = np.maximum(np.linalg.norm(to_center, axis=1), radii * 1.0001)
    d = to_center / dist[:, None]
    helper = np.where(np.abs(d[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    e1 = _cross(d, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = _cross(d, e1)
    ring_center = centers - (radii**2 / dist)[:, None] * d
    ring_radius = radii * np.sqrt(1.0 - (radii / dist) ** 2) / math.cos(math.pi / samples)
    a = np.linspace(0.0, 2 * math.pi, samples, endpoint=False)
    ring = np.cos(a)[None, :, None] * e1[:, None, :] + np.sin(a)[None, :, None] * e2[:, None, :]
    return (ring_center[:, None, :] + ring_radius[:, None, None] * ring).reshape(-1, 3)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise a x b of (N, 3) arrays: np.cross's arithmetic (a1 b2 - a2 b1, ...), without
    its set-up, which costs more than the products for the few rows of a person's body."""
    out = np.empty_like(a)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


_SPHERE, _CAPSULE = int(mujoco.mjtGeom.mjGEOM_SPHERE), int(mujoco.mjtGeom.mjGEOM_CAPSULE)
_BOX_SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])


def geom_sample_points(
    model: mujoco.MjModel, data: mujoco.MjData, geom_ids: np.ndarray, cam_pos: np.ndarray
) -> np.ndarray:
    """Points (N, 3) whose projection bounds the image outline of the given geoms.

    Spheres and capsules: the silhouette circles of their end spheres (a capsule's outline is
    the hull of its two end spheres). Boxes, and other shapes as a box of their size: the
    8 corners.
    """
    geom_ids = np.asarray(geom_ids, dtype=int)
    kinds = model.geom_type[geom_ids]
    pos = data.geom_xpos[geom_ids]
    size = model.geom_size[geom_ids]
    axes = data.geom_xmat[geom_ids].reshape(-1, 3, 3)
    round_ = (kinds == _SPHERE) | (kinds == _CAPSULE)
    half = np.where(kinds == _CAPSULE, size[:, 1], 0.0)[round_]
    axis = axes[round_][:, :, 2]
    ends = np.concatenate([pos[round_] + half[:, None] * axis, pos[round_] - half[:, None] * axis])
    radii = np.concatenate([size[round_, 0], size[round_, 0]])
    points = [sphere_silhouettes(ends, radii, cam_pos)] if len(ends) else []
    boxy = ~round_
    if np.any(boxy):
        local = _BOX_SIGNS[None, :, :] * size[boxy][:, None, :]
        points.append(
            (pos[boxy][:, None, :] + local @ axes[boxy].transpose(0, 2, 1)).reshape(-1, 3)
        )
    return np.concatenate(points, axis=0) if points else np.zeros((0, 3))


_GL_LOCK = threading.RLock()  # one thread at a time in a shared GL context
_CONTEXTS: dict[tuple[int, int], Any] = {}  # (width, height) -> GLContext, for the process
_RENDERERS: weakref.WeakSet[SharedContextRenderer] = weakref.WeakSet()  # the open ones


@contextlib.contextmanager
def shared_gl_context(width: int, height: int) -> Iterator[Any]:
    """The process's OpenGL context for frames of at most width x height px, current in this
    thread (and locked) inside the block; made on first use, freed at exit. A GL context is
    current in one thread at a time: each use makes it current and gives it back after, so
    any thread can render (the simulator's, a test's, a ROS callback's)."""
    with _GL_LOCK:
        context = _CONTEXTS.get((width, height))
        if context is None:
            preload_triton()
            if not _CONTEXTS:
                atexit.register(_free_shared_contexts)
            context = _CONTEXTS[(width, height)] = gl_context.GLContext(width, height)
        with context.as_current():
            yield context


def _free_shared_contexts() -> None:
    """At exit, while the interpreter still runs: the open renderers, then the contexts."""
    with _GL_LOCK:
        for renderer in list(_RENDERERS):
            renderer.close()
        for context in _CONTEXTS.values():
            context.free()
        _CONTEXTS.clear()


class SharedContextRenderer(mujoco.Renderer):
    """`mujoco.Renderer` in the process's shared GL context (`shared_gl_context`) instead of
    a GL context of its own: the same scene, render and segmentation code (mujoco's), with
    the set-up of mujoco.Renderer.__init__ (mujoco is pinned in pyproject.toml) and a
    `close` that frees only the render context."""

    def __init__(self, model: mujoco.MjModel, height: int, width: int) -> None:
        self._gl_context = None
        self._mjr_context = None
        offscreen = model.vis.global_
        if width > offscreen.offwidth or height > offscreen.offheight:
            raise ValueError(
                f"image {width}x{height} px is larger than the model's offscreen buffer "
                f"{offscreen.offwidth}x{offscreen.offheight} px (<visual><global offwidth "
                "offheight/>)"
            )
        self._width, self._height, self._model = width, height, model
        self._scene = mujoco.MjvScene(model=model, maxgeom=10000)
        self._scene_option = mujoco.MjvOption()
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._depth_rendering = False
        self._segmentation_rendering = False
        with shared_gl_context(width, height) as context:
            self._mjr_context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150.value)
            self._mjr_context.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
            self._gl_context = context
        _RENDERERS.add(self)

    def render(self, *, out: np.ndarray | None = None) -> np.ndarray:
        if self._mjr_context is None:
            raise RuntimeError("render cannot be called after close.")
        with shared_gl_context(self._width, self._height):
            # into this renderer's buffer (another renderer may have bound its own since)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._mjr_context)
            return super().render(out=out)

    def close(self) -> None:
        """Free the render context; the shared GL context stays for the next camera."""
        if self._mjr_context is not None:
            with shared_gl_context(self._width, self._height):
                self._mjr_context.free()
        self._mjr_context = None
        self._gl_context = None
        _RENDERERS.discard(self)


class Camera:
    """The offscreen renderer of the robot's camera named `camera_name` in the model."""

    def __init__(self, model: mujoco.MjModel, config: CameraConfig, camera_name: str = "ego"):
        self.model = model
        self.config = config
        self.camera_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera_name)
        if self.camera_id < 0:
            raise ValueError(f"the model has no camera named {camera_name!r}")
        self._renderer: mujoco.Renderer | None = None
        self.frames_rendered = 0

    def _get_renderer(self) -> mujoco.Renderer:
        if self._renderer is None:
            with warnings.catch_warnings(record=True) as caught:  # GLFW warns, then fails
                warnings.simplefilter("always")
                try:
                    self._renderer = SharedContextRenderer(
                        self.model, height=self.config.height, width=self.config.width
                    )
                except ValueError:  # a size the model's offscreen buffer cannot hold
                    raise
                except Exception as exc:  # no usable OpenGL: one line naming what to install
                    raise gl.unavailable(exc, [str(w.message) for w in caught]) from exc
            for w in caught:  # it worked: pass the warnings on
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        return self._renderer

    def render(self, data: mujoco.MjData) -> np.ndarray:
        """An HxWx3 uint8 RGB frame of the current state of `data`."""
        renderer = self._get_renderer()
        renderer.update_scene(data, camera=self.camera_id)
        self.frames_rendered += 1
        return renderer.render().copy()

    def render_segmentation(self, data: mujoco.MjData) -> np.ndarray:
        """HxW int32 geom ids per pixel (-1 where no geom is seen)."""
        renderer = self._get_renderer()
        renderer.enable_segmentation_rendering()
        try:
            renderer.update_scene(data, camera=self.camera_id)
            seg = renderer.render()
        finally:
            renderer.disable_segmentation_rendering()
        ids = seg[:, :, 0].astype(np.int32)
        ids[seg[:, :, 1] != int(mujoco.mjtObj.mjOBJ_GEOM)] = -1
        return ids

    def pose(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Camera position (3,) and frame (3, 3) in the world, from the current kinematics."""
        return (
            data.cam_xpos[self.camera_id].copy(),
            data.cam_xmat[self.camera_id].reshape(3, 3).copy(),
        )

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
