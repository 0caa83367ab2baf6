"""Test-wide environment: offscreen rendering, no model hub, no network for ultralytics.

Set before any test module imports mujoco, transformers or ultralytics.
"""

from __future__ import annotations

import os
import tempfile

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])
os.environ.setdefault("MESA_SHADER_CACHE_DIR", tempfile.mkdtemp(prefix="vsn-mesa-"))
os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("TRANSFORMERS_OFFLINE", "1")
os.environ.setdefault("YOLO_OFFLINE", "1")
os.environ.setdefault("YOLO_AUTOINSTALL", "0")
os.environ.setdefault("HYPOTHESIS_STORAGE_DIRECTORY", tempfile.mkdtemp(prefix="vsn-hyp-"))
os.environ.setdefault("VSN_CACHE_DIR", tempfile.mkdtemp(prefix="vsn-cache-"))  # ultralytics cfg



def _build_tiny_yolo_weights(folder):
    """Randomly initialised YOLO models from ultralytics' bundled yaml files, saved as .pt."""
    import torch

    from vlm_social_nav.perception.offline import import_yolo

    YOLO = import_yolo()
    torch.manual_seed(0)
    paths = {}
    for role, yaml in (("detect", "yolov8n.yaml"), ("pose", "yolov8n-pose.yaml")):
        paths[role] = folder / f"tiny-{role}.pt"
        YOLO(yaml).save(str(paths[role]))
    return paths


@pytest.fixture(scope="session")
def tiny_yolo_weights(tmp_path_factory):
    """{'detect': path, 'pose': path}: tiny random YOLO weights, built once per test session."""
    return _build_tiny_yolo_weights(tmp_path_factory.mktemp("yolo"))
