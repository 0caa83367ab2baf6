"""YOLO perception on real camera frames (ultralytics): people, stop gestures and doors.

Registered as detector "yolo". It returns the same `Detection`s as the simulator's ground
truth, so the advisor's gating (box height, gesture, door) is the same on real and simulated
data. Three roles, each a model given by a weights path (nothing is downloaded):

- person: a detection model; boxes of the classes `person_classes` (COCO: 0 = person). With
  no `weights` but a pose model, the pose model's person boxes are used.
- gesture: either a pose model and the keypoint rule of `perception.gestures` (a raised
  forearm), boxed around that forearm like the simulator's ground truth; or a custom gesture
  model (`gesture_weights`), whose classes `gesture_classes` mean "stop gesture", as the
  public ROS 2 port did.
- door: a custom-class model or an open-vocabulary model saved with its vocabulary set
  (YOLO-World / YOLOE after `set_classes([...])`); classes `door_classes`.

Classes are given by id or by name (matched against the model's `names`). Frames are RGB, as
everywhere in this project; they are handed to ultralytics as BGR (its numpy convention).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ConfigDict, Field

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.io import InputError
from vlm_social_nav.perception.base import register_detector
from vlm_social_nav.perception.gestures import GestureRuleConfig, gesture_boxes
from vlm_social_nav.perception.offline import import_yolo, require_weights
from vlm_social_nav.types import Detection, DetectionKind, Observation

# The model files ultralytics' YOLO() loads and predicts with here (PyTorch, TorchScript, ONNX).
YOLO_WEIGHT_SUFFIXES = (".pt", ".torchscript", ".onnx")

ClassList = list[int | str]


class YoloConfig(FiniteModel):
    """Models, classes and thresholds of the YOLO detector. Weights are local file paths."""

    model_config = ConfigDict(extra="forbid")

    weights: Path | None = Field(
        None, description="detection model for people (.pt), e.g. yolov8m.pt (COCO)"
    )
    person_classes: ClassList = Field(
        [0], description="class ids or names that are a person in `weights` (COCO: 0)"
    )
    pose_weights: Path | None = Field(
        None, description="pose model (.pt, COCO keypoints) for the keypoint stop-gesture rule"
    )
    gesture_weights: Path | None = Field(
        None, description="custom gesture detection model (.pt); used instead of the pose rule"
    )
    gesture_classes: ClassList = Field(
        [0], description="class ids or names of `gesture_weights` that are a stop gesture"
    )
    door_weights: Path | None = Field(
        None, description="custom-class or open-vocabulary (classes set) model with doors (.pt)"
    )
    door_classes: ClassList = Field(
        [0], description="class ids or names of `door_weights` that are a door"
    )
    conf: float = Field(0.25, ge=0.0, le=1.0, description="least box confidence [0-1]")
    iou: float = Field(0.45, ge=0.0, le=1.0, description="non-maximum suppression IoU [0-1]")
    imgsz: int = Field(640, gt=0, description="inference size [px] (multiple of 32)")
    max_det: int = Field(100, gt=0, description="most boxes per model and frame")
    device: str | None = Field(None, description="torch device ('cpu', 'cuda:0'); None: auto")
    gesture_rule: GestureRuleConfig = Field(default_factory=GestureRuleConfig)


def resolve_classes(names: dict[int, str], wanted: ClassList, field: str) -> list[int]:
    """Class ids for `wanted` (ids or names) in a model's `names`; ValueError lists the classes."""
    by_name = {str(n).lower(): i for i, n in names.items()}
    ids = []
    for item in wanted:
        if isinstance(item, int) and item in names:
            ids.append(item)
        elif isinstance(item, str) and item.lower() in by_name:
            ids.append(by_name[item.lower()])
        else:
            shown = dict(list(names.items())[:20])
            raise ValueError(
                f"{field}: class {item!r} is not in the model; its classes are {shown}"
                + (" ..." if len(names) > 20 else "")
            )
    return ids


def boxes_to_detections(
    xyxy: np.ndarray,
    cls: np.ndarray,
    conf: np.ndarray,
    class_ids: list[int],
    kind: DetectionKind,
) -> list[Detection]:
    """The boxes whose class is in `class_ids`, as Detections of `kind`."""
    xyxy = np.asarray(xyxy, dtype=float).reshape(-1, 4)
    cls = np.asarray(cls).reshape(-1).astype(int)
    conf = np.asarray(conf, dtype=float).reshape(-1)
    keep = np.isin(cls, class_ids)
    return [
        Detection(kind=kind, box=tuple(float(c) for c in box), score=float(s))
        for box, s in zip(xyxy[keep], conf[keep], strict=True)
    ]


class YoloDetector:
    """People, stop gestures and doors in an RGB frame, from up to four ultralytics models.

    A weights file named for several roles (e.g. one custom model with person and door
    classes) is loaded once and run once per frame.
    """

    name = "yolo"

    def __init__(self, config: YoloConfig | None = None) -> None:
        self.config = cfg = config or YoloConfig()
        if cfg.weights is None and cfg.pose_weights is None:
            raise ValueError(
                "yolo detector: set `weights` (a person detection model, e.g. yolov8m.pt) "
                "or `pose_weights` (a pose model, e.g. yolov8m-pose.pt)"
            )
        self._yolo = import_yolo()
        self._loaded: dict[Path, Any] = {}
        self.person_model = self.pose_model = self.gesture_model = self.door_model = None
        if cfg.weights is not None:
            self.person_model = self._load(cfg.weights, "YOLO person detection", "weights")
            self.person_ids = resolve_classes(
                self.person_model.names, cfg.person_classes, "person_classes"
            )
        if cfg.pose_weights is not None:
            self.pose_model = self._load(cfg.pose_weights, "YOLO pose", "pose_weights", "pose")
        if cfg.gesture_weights is not None:
            self.gesture_model = self._load(cfg.gesture_weights, "Gesture", "gesture_weights")
            self.gesture_ids = resolve_classes(
                self.gesture_model.names, cfg.gesture_classes, "gesture_classes"
            )
        if cfg.door_weights is not None:
            self.door_model = self._load(cfg.door_weights, "Door detection", "door_weights")
            self.door_ids = resolve_classes(self.door_model.names, cfg.door_classes, "door_classes")

    def _load(self, path: Path, role: str, option: str, task: str | None = None) -> Any:
        key = require_weights(path, role, option).resolve()
        if key.suffix.lower() not in YOLO_WEIGHT_SUFFIXES:  # ultralytics would fail at predict
            raise InputError(
                f"{option}: {path} is not a YOLO weights file: allowed suffixes are "
                f"{', '.join(YOLO_WEIGHT_SUFFIXES)}"
            )
        if key not in self._loaded:
            try:
                self._loaded[key] = self._yolo(str(key))
            except Exception as exc:  # a file that is no model (ultralytics: TypeError, ...)
                first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
                raise InputError(
                    f"{option}: {path} cannot be loaded as {role} weights "
                    f"({type(exc).__name__}: {first})"
                ) from exc
        model = self._loaded[key]
        if task is not None and model.task != task:
            raise ValueError(f"{option}: {path} is a {model.task!r} model, not a {task!r} model")
        return model

    def _predict(self, model: Any, bgr: np.ndarray, cache: dict[int, Any]) -> Any:
        """One model's result for this frame (`cache`: results already computed this frame)."""
        if id(model) not in cache:
            cfg = self.config
            cache[id(model)] = model.predict(
                bgr,
                conf=cfg.conf,
                iou=cfg.iou,
                imgsz=cfg.imgsz,
                max_det=cfg.max_det,
                device=cfg.device,
                verbose=False,
            )[0]
        return cache[id(model)]

    def _boxes(
        self, model: Any, class_ids: list[int], kind: DetectionKind, bgr: np.ndarray, cache: dict
    ) -> list[Detection]:
        r = self._predict(model, bgr, cache)
        return boxes_to_detections(
            r.boxes.xyxy.cpu().numpy(), r.boxes.cls.cpu().numpy(), r.boxes.conf.cpu().numpy(),
            class_ids, kind,
        )  # fmt: skip

    def detect_image(self, image: np.ndarray) -> list[Detection]:
        """Social cues in an HxWx3 uint8 RGB frame: people, then gestures, then doors."""
        img = np.asarray(image)
        if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
            raise ValueError(f"image must be HxWx3 uint8 RGB, got {img.shape} {img.dtype}")
        bgr = np.ascontiguousarray(img[:, :, ::-1])
        cache: dict[int, Any] = {}
        found: list[Detection] = []
        if self.person_model is not None:
            found += self._boxes(self.person_model, self.person_ids, "person", bgr, cache)
        if self.pose_model is not None:
            found += self._pose_detections(bgr, cache)
        if self.gesture_model is not None:
            found += self._boxes(self.gesture_model, self.gesture_ids, "gesture", bgr, cache)
        if self.door_model is not None:
            found += self._boxes(self.door_model, self.door_ids, "door", bgr, cache)
        return found

    def _pose_detections(self, bgr: np.ndarray, cache: dict[int, Any]) -> list[Detection]:
        """Gestures by the keypoint rule (without a gesture model); people without `weights`."""
        r = self._predict(self.pose_model, bgr, cache)
        xyxy = r.boxes.xyxy.cpu().numpy().reshape(-1, 4)
        conf = r.boxes.conf.cpu().numpy().reshape(-1)
        found = []
        if self.person_model is None:
            found += [
                Detection("person", tuple(float(c) for c in b), float(s))
                for b, s in zip(xyxy, conf, strict=True)
            ]
        if self.gesture_model is None and r.keypoints is not None and len(xyxy):
            keypoints = r.keypoints.data.cpu().numpy()
            raised, boxes = gesture_boxes(keypoints, xyxy, self.config.gesture_rule)
            found += [
                Detection("gesture", tuple(float(c) for c in b), float(s))
                for b, s in zip(boxes[raised], conf[raised], strict=True)
            ]
        return found

    def detect(self, obs: Observation) -> list[Detection]:
        """Social cues in the observation's camera frame; none without a camera."""
        image = obs.image()
        return [] if image is None else self.detect_image(image)


@register_detector("yolo")
def make_yolo_detector(
    config: YoloConfig | dict[str, Any] | None = None, **options: Any
) -> YoloDetector:
    """`make_detector("yolo", weights="yolov8m.pt", pose_weights=..., ...)`."""
    if isinstance(config, YoloConfig):
        return YoloDetector(config.model_copy(update=options))
    return YoloDetector(YoloConfig(**{**(config or {}), **options}))
