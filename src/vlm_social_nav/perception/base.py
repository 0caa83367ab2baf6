"""The detector protocol: social cues (people, stop gestures, doors) from an observation.

The simulator's ground truth and YOLO on real frames return the same `Detection` type, so the
advisor's gating behaves the same on both. Detectors register by name; `make_detector(name,
**options)` builds one. Adding a detector is adding one module to this package.
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

from vlm_social_nav.types import Detection, Observation


@runtime_checkable
class Detector(Protocol):
    name: str

    def detect(self, obs: Observation) -> list[Detection]:
        """Social cues visible in the robot's camera at this tick."""


DetectorFactory = Callable[..., Detector]
_REGISTRY: dict[str, DetectorFactory] = {}


def register_detector(name: str) -> Callable[[DetectorFactory], DetectorFactory]:
    def decorate(factory: DetectorFactory) -> DetectorFactory:
        _REGISTRY[name] = factory
        return factory

    return decorate


def _import_detector_modules() -> None:
    import vlm_social_nav.perception as package

    for info in pkgutil.iter_modules(package.__path__):
        importlib.import_module(f"{package.__name__}.{info.name}")


def detector_names() -> list[str]:
    _import_detector_modules()
    return sorted(_REGISTRY)


def make_detector(name: str, **options: Any) -> Detector:
    """Build the detector registered as `name`; ValueError names the allowed ones."""
    _import_detector_modules()
    if name not in _REGISTRY:
        raise ValueError(f"unknown detector {name!r}: allowed are {sorted(_REGISTRY)}")
    return _REGISTRY[name](**options)
