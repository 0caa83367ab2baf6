"""The detector protocol: social cues (people, stop gestures, doors) from an observation.

The simulator's ground truth and YOLO on real frames return the same `Detection` type, so the
advisor's gating behaves the same on both. Detectors register by name
(`@register_detector("yolo")` on a factory `f(**options) -> Detector`); `make_detector(name,
**options)` builds one. Adding a detector is adding one module to this package: the registry
imports the package's modules on the first look-up, and a name registered twice is an error.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

import numpy as np

from vlm_social_nav.registry import Registry
from vlm_social_nav.types import Detection, Observation


@runtime_checkable
class Detector(Protocol):
    name: str

    def detect(self, obs: Observation) -> list[Detection]:
        """Social cues visible in the robot's camera at this tick."""

    def detect_image(self, image: np.ndarray) -> list[Detection]:
        """Social cues in one HxWx3 uint8 RGB frame (`vsn detect` on footage).

        A detector that needs more than pixels (the simulator's ground truth) raises a
        ValueError saying so.
        """


DetectorFactory = Callable[..., Detector]
DETECTORS: Registry[DetectorFactory] = Registry("detector", package="vlm_social_nav.perception")


def register_detector(name: str) -> Callable[[DetectorFactory], DetectorFactory]:
    """Register a factory `f(**options) -> Detector` under `name`; a taken name is an error."""
    return DETECTORS.register(name)


def detector_names() -> list[str]:
    return DETECTORS.names()


def make_detector(name: str, **options: Any) -> Detector:
    """Build the detector registered as `name`; ValueError names the allowed ones."""
    return DETECTORS.get(name)(**options)
