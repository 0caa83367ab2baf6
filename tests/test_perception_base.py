"""vlm_social_nav.perception.base: the detector registry and the Detector protocol."""

from __future__ import annotations

import numpy as np
import pytest

from vlm_social_nav.perception.base import (
    Detector,
    detector_names,
    make_detector,
    register_detector,
)
from vlm_social_nav.replay.detect import detect_file
from vlm_social_nav.types import Detection, Observation


class CornerDetector:
    """One person box in the top-left 10 x 20 px of any frame."""

    name = "test_corner"

    def __init__(self, score: float = 1.0) -> None:
        self.score = score

    def detect(self, obs: Observation) -> list[Detection]:
        image = obs.image()
        return [] if image is None else self.detect_image(image)

    def detect_image(self, image: np.ndarray) -> list[Detection]:
        return [Detection("person", (0.0, 0.0, 10.0, 20.0), self.score)]


register_detector("test_corner")(CornerDetector)


def test_packaged_detectors_are_registered_without_importing_them_first() -> None:
    assert {"ground_truth", "yolo"} <= set(detector_names())


def test_make_detector_passes_the_options() -> None:
    detector = make_detector("test_corner", score=0.5)
    assert isinstance(detector, Detector)  # detect and detect_image: the whole protocol
    assert detector.detect_image(np.zeros((4, 4, 3), np.uint8))[0].score == 0.5


def test_an_unknown_detector_lists_the_allowed_ones() -> None:
    with pytest.raises(ValueError, match=r"unknown detector 'lidar': allowed are \[.*'yolo'"):
        make_detector("lidar")


def test_a_name_registered_twice_is_an_error() -> None:
    with pytest.raises(ValueError, match="detector 'ground_truth' is registered twice"):
        register_detector("ground_truth")(CornerDetector)
    assert make_detector("ground_truth").name == "ground_truth"  # the packaged one stands


def test_ground_truth_on_a_plain_image_says_it_needs_the_simulator(tmp_path) -> None:
    detector = make_detector("ground_truth")
    with pytest.raises(ValueError, match=r"needs the simulator's ground truth.*'yolo'"):
        detector.detect_image(np.zeros((4, 4, 3), np.uint8))
    from vlm_social_nav.replay.video import write_image

    image = tmp_path / "frame.png"
    write_image(image, np.zeros((8, 6, 3), np.uint8))
    with pytest.raises(ValueError, match="needs the simulator's ground truth"):
        detect_file(image, detector)
    found = detect_file(image, make_detector("test_corner"))
    assert (found["width"], found["height"]) == (6, 8)
    assert found["frames"][0]["detections"][0]["box"] == [0.0, 0.0, 10.0, 20.0]
