"""Offscreen rendering: pick MuJoCo's OpenGL backend once, before mujoco is imported.

`choose_backend()` runs first in every entry point (`vsn`, `vsn-ros1`, `vsn-ros2`). MuJoCo
reads `MUJOCO_GL` (and PyOpenGL `PYOPENGL_PLATFORM`) when it is imported and falls back to
GLFW, which needs a display; the project renders offscreen only, so:

1. `MUJOCO_GL` set by the user: kept (`PYOPENGL_PLATFORM` defaults to the same value for
   egl and osmesa);
2. otherwise EGL when libEGL loads and reports at least one device
   (`eglQueryDevicesEXT`, about 5 ms; a GPU or Mesa's llvmpipe);
3. otherwise OSMesa when libOSMesa loads;
4. otherwise EGL is set anyway, and the first frame rendered raises `RenderingUnavailable`
   (one line naming what to install, see `camera.py`); commands that never render work.

This module imports nothing else of vlm_social_nav.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os

INSTALL_HINT = (
    "install EGL (Debian/Ubuntu: apt-get install libegl1 libgl1-mesa-dri) or OSMesa "
    "(apt-get install libosmesa6), or set MUJOCO_GL to a backend that works here"
)


class RenderingUnavailable(RuntimeError):
    """No offscreen OpenGL backend could be initialised; the message says what to install."""


def _load(name: str, fallback: str) -> ctypes.CDLL | None:
    try:
        return ctypes.CDLL(ctypes.util.find_library(name) or fallback)
    except OSError:
        return None


def egl_available() -> bool:
    """Whether libEGL loads and reports at least one EGL device (what MuJoCo's EGL uses)."""
    lib = _load("EGL", "libEGL.so.1")
    if lib is None:
        return False
    try:
        lib.eglGetProcAddress.restype = ctypes.c_void_p
        lib.eglGetProcAddress.argtypes = [ctypes.c_char_p]
        address = lib.eglGetProcAddress(b"eglQueryDevicesEXT")
        if not address:
            return False
        query = ctypes.CFUNCTYPE(
            ctypes.c_uint,
            ctypes.c_int,
            ctypes.POINTER(ctypes.c_void_p),
            ctypes.POINTER(ctypes.c_int),
        )(address)
        devices = (ctypes.c_void_p * 4)()
        count = ctypes.c_int(0)
        return bool(query(4, devices, ctypes.byref(count))) and count.value > 0
    except (AttributeError, OSError):
        return False


def osmesa_available() -> bool:
    """Whether libOSMesa loads."""
    return _load("OSMesa", "libOSMesa.so.8") is not None


def choose_backend() -> str:
    """Set `MUJOCO_GL` / `PYOPENGL_PLATFORM` (unless set) as the module docstring says; the
    backend chosen. Call before mujoco is imported (a later call changes nothing in mujoco)."""
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    if not chosen:
        chosen = "egl" if egl_available() or not osmesa_available() else "osmesa"
        os.environ["MUJOCO_GL"] = chosen
    if chosen in ("egl", "osmesa"):
        os.environ.setdefault("PYOPENGL_PLATFORM", chosen)
    return chosen


def unavailable(error: BaseException, warnings: list[str] | None = None) -> RenderingUnavailable:
    """The error to raise when creating a renderer failed with `error` (after `warnings`,
    whose first line is named when there is one: GLFW's "DISPLAY ... missing")."""
    backend = os.environ.get("MUJOCO_GL", "(unset)")
    texts = [*(warnings or []), str(error)]
    first = next((t.strip().splitlines()[0] for t in texts if t.strip()), type(error).__name__)
    return RenderingUnavailable(
        f"offscreen rendering failed (MUJOCO_GL={backend}: {first}): {INSTALL_HINT}"
    )
