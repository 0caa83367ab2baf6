"""Ground-truth perception in simulation: the boxes a perfect detector would return.

The simulator attaches a ground-truth source to each observation (`Observation.truth`, a
`types.GroundTruthSource`: there `sim.truth.CameraTruth`). When the camera frame of that tick
was rendered, the boxes come from the rendered segmentation (what is actually visible,
occlusion included); otherwise from projecting each visible body's geometry into the camera
model, which costs no rendering. Both give the same boxes within a pixel or so for an
unoccluded body, so gating on box height behaves the same either way, and like YOLO on a
robot (kind person / gesture / door, score 1.0, the simulator's id as track id).

This module reads `obs.truth` through that protocol and imports nothing of `sim`.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from vlm_social_nav.perception.base import register_detector
from vlm_social_nav.types import DETECTION_KINDS, Detection, GroundTruthSource, Observation

Source = Literal["auto", "segmentation", "projection"]
SOURCES: tuple[str, ...] = ("auto", "segmentation", "projection")


class GroundTruthDetector:
    """Detections from the simulator's ground truth.

    `source`: "auto" (segmentation if the frame was rendered this tick, else projection),
    "segmentation" (always render it) or "projection" (never render). `kinds` keeps only
    those detection kinds.
    """

    name = "ground_truth"

    def __init__(
        self, source: Source = "auto", kinds: tuple[str, ...] | list[str] = DETECTION_KINDS
    ) -> None:
        if source not in SOURCES:
            raise ValueError(f"ground_truth detector: source {source!r} not in {SOURCES}")
        unknown = [k for k in kinds if k not in DETECTION_KINDS]
        if unknown:
            raise ValueError(
                f"ground_truth detector: kinds {unknown} not in {list(DETECTION_KINDS)}"
            )
        self.source = source
        self.kinds = tuple(kinds)

    def detect(self, obs: Observation) -> list[Detection]:
        truth = obs.truth
        if truth is None:
            return []
        if not isinstance(truth, GroundTruthSource):
            raise ValueError(
                "ground_truth detector: Observation.truth must provide from_projection() and "
                f"from_segmentation(), got {type(truth).__name__}"
            )
        use_segmentation = self.source == "segmentation" or (
            self.source == "auto" and obs.has_image
        )
        found = truth.from_segmentation() if use_segmentation else truth.from_projection()
        return [d for d in found if d.kind in self.kinds]

    def detect_image(self, image: np.ndarray) -> list[Detection]:
        """Not possible: the boxes come from the simulator, which a plain image does not carry."""
        raise ValueError(
            "the ground_truth detector needs the simulator's ground truth (Observation.truth), "
            "not a plain image: on footage use a detector that reads pixels, e.g. 'yolo'"
        )


@register_detector("ground_truth")
def make_ground_truth(**options) -> GroundTruthDetector:
    return GroundTruthDetector(**options)
