"""The YOLO detector on tiny random models built from ultralytics' bundled yaml files.

The models are saved to disk and reloaded (the real loading path), and run at 320 px on
frames: rendered by the simulator when its world is available, else synthetic.
"""

from __future__ import annotations

import importlib
import json
import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from vlm_social_nav.perception.base import make_detector
from vlm_social_nav.perception.gestures import GestureRuleConfig
from vlm_social_nav.perception.offline import MissingWeightsError, setup_ultralytics_offline
from vlm_social_nav.perception.yolo import (
    YoloConfig,
    YoloDetector,
    boxes_to_detections,
    resolve_classes,
)
from vlm_social_nav.types import Detection, Observation, RobotState

LOW_CONF = 1e-4  # random weights score everything low; keep all their boxes
PERMISSIVE_RULE = GestureRuleConfig(
    min_keypoint_conf=0.0, min_wrist_rise=0.0, max_forearm_angle_deg=90.0, min_forearm_length=0.0
)


def simulator_frame() -> np.ndarray | None:
    """A frame the simulator renders, or None while its world module is not there."""
    try:
        scenario = importlib.import_module("vlm_social_nav.sim.scenario")
        world_module = importlib.import_module("vlm_social_nav.sim.world")
    except ImportError:
        return None
    world = world_module.World(scenario.load_scenario("frontal_approach"))
    try:
        world.reset(0)
        return np.asarray(world.render_camera())
    finally:
        world.close()


@pytest.fixture(scope="module")
def frames() -> list[np.ndarray]:
    rng = np.random.default_rng(0)
    synthetic = rng.integers(0, 256, size=(240, 320, 3), dtype=np.uint8)
    sim = simulator_frame()
    return [synthetic] if sim is None else [sim, synthetic]


def config(**extra) -> YoloConfig:
    return YoloConfig(imgsz=320, conf=LOW_CONF, device="cpu", **extra)


def check_detections(found: list[Detection], image: np.ndarray, kinds: set[str]) -> None:
    h, w = image.shape[:2]
    for det in found:
        assert isinstance(det, Detection)
        assert det.kind in kinds
        x1, y1, x2, y2 = det.box
        assert -1.0 <= x1 <= x2 <= w + 1.0 and -1.0 <= y1 <= y2 <= h + 1.0
        assert LOW_CONF <= det.score <= 1.0


def test_people_from_a_detection_model(tiny_yolo_weights, frames):
    det = YoloDetector(config(weights=tiny_yolo_weights["detect"]))
    everything = YoloDetector(
        config(
            weights=tiny_yolo_weights["detect"],
            person_classes=list(range(80)),
        )
    )
    for image in frames:
        found = det.detect_image(image)
        check_detections(found, image, {"person"})
        assert len(everything.detect_image(image)) >= len(found)
        assert len(everything.detect_image(image)) > 0  # random weights still give boxes


def test_no_detection_above_the_confidence_threshold(tiny_yolo_weights, frames):
    strict = YoloConfig(imgsz=320, conf=0.99, device="cpu", weights=tiny_yolo_weights["detect"])
    assert YoloDetector(strict).detect_image(frames[0]) == []


def test_pose_model_gives_people_and_rule_gestures(tiny_yolo_weights, frames):
    cfg = config(pose_weights=tiny_yolo_weights["pose"])
    cfg.gesture_rule = PERMISSIVE_RULE
    det = YoloDetector(cfg)
    for image in frames:
        found = det.detect_image(image)
        check_detections(found, image, {"person", "gesture"})
        # the same model run directly, and the rule applied by hand
        r = det.pose_model.predict(
            image[:, :, ::-1], imgsz=320, conf=LOW_CONF, iou=cfg.iou, verbose=False, device="cpu"
        )[0]
        boxes = r.boxes.xyxy.numpy()
        kps = r.keypoints.data.numpy()
        expected = [permissive_gesture_box(k, b) for k, b in zip(kps, boxes, strict=True)]
        raised = np.array([e is not None for e in expected], dtype=bool)
        people = [d for d in found if d.kind == "person"]
        gestures = [d for d in found if d.kind == "gesture"]
        assert len(people) == len(boxes) > 0
        assert len(gestures) == int(raised.sum())
        want = [e for e in expected if e is not None]
        np.testing.assert_allclose([g.box for g in gestures], np.reshape(want, (-1, 4)))
        for g, person in zip(gestures, boxes[raised], strict=True):  # inside its person's box
            assert person[0] <= g.box[0] <= g.box[2] <= person[2]
            assert person[1] <= g.box[1] <= g.box[3] <= person[3]


def permissive_gesture_box(keypoints: np.ndarray, box: np.ndarray) -> tuple | None:
    """PERMISSIVE_RULE written out for one person, independently of perception.gestures: an arm
    (COCO shoulder, elbow, wrist: left 5, 7, 9; right 6, 8, 10) is raised when its wrist is no
    lower than its shoulder (image y grows down) and its forearm points up or sideways (elbow y
    - wrist y >= cos(90 deg) * forearm length, cos(90 deg) = 6e-17) with a length > 0; any
    confidence. The box spans the raised arms' elbows and wrists, padded by 6 % of the person's
    height (box_margin's default), clipped to the person's box; None when no arm is raised."""
    joints = []
    for shoulder, elbow, wrist in ((5, 7, 9), (6, 8, 10)):
        (_, sy), (ex, ey), (wx, wy) = (keypoints[j, :2] for j in (shoulder, elbow, wrist))
        length = math.hypot(wx - ex, ey - wy)
        if sy - wy >= 0 and ey - wy >= math.cos(math.radians(90.0)) * length and length > 0:
            joints += [(ex, ey), (wx, wy)]
    if not joints:
        return None
    pad = 0.06 * max(box[3] - box[1], 0.0)
    xs, ys = [x for x, _ in joints], [y for _, y in joints]
    return (max(min(xs) - pad, box[0]), max(min(ys) - pad, box[1]),
            min(max(xs) + pad, box[2]), min(max(ys) + pad, box[3]))  # fmt: skip


def test_strict_rule_finds_fewer_gestures(tiny_yolo_weights, frames):
    loose = config(pose_weights=tiny_yolo_weights["pose"])
    loose.gesture_rule = PERMISSIVE_RULE
    never = config(pose_weights=tiny_yolo_weights["pose"])
    never.gesture_rule = GestureRuleConfig(min_wrist_rise=10.0)  # 10 box heights: impossible
    image = frames[0]
    n_loose = sum(d.kind == "gesture" for d in YoloDetector(loose).detect_image(image))
    n_never = sum(d.kind == "gesture" for d in YoloDetector(never).detect_image(image))
    assert n_never == 0 < n_loose


def test_gesture_and_door_models_by_class_id(tiny_yolo_weights, frames):
    cfg = config(
        weights=tiny_yolo_weights["detect"],
        gesture_weights=tiny_yolo_weights["detect"],
        gesture_classes=list(range(80)),
        door_weights=tiny_yolo_weights["detect"],
        door_classes=["0", 1],  # a name (random models are named "0".."79") and an id
    )
    det = YoloDetector(cfg)
    calls = []
    predict = det.person_model.predict
    det.person_model.predict = lambda *a, **k: calls.append(1) or predict(*a, **k)
    found = det.detect_image(frames[0])
    check_detections(found, frames[0], {"person", "gesture", "door"})
    kinds = {d.kind for d in found}
    assert {"gesture", "door"} <= kinds
    # one file for three roles: loaded once, run once per frame
    assert det.person_model is det.gesture_model is det.door_model
    assert len(calls) == 1
    n_people = sum(d.kind == "person" for d in found)
    assert sum(d.kind == "gesture" for d in found) >= n_people  # all 80 classes vs class 0


def test_detect_reads_the_observation_image_and_uses_bgr(tiny_yolo_weights, frames):
    det = make_detector(
        "yolo", weights=tiny_yolo_weights["detect"], imgsz=320, conf=LOW_CONF, device="cpu"
    )
    assert det.name == "yolo"
    seen = []
    predict = det.person_model.predict

    def spy(source, **kwargs):
        seen.append(source)
        return predict(source, **kwargs)

    det.person_model.predict = spy
    image = frames[0]
    obs = Observation(t=0.0, state=RobotState(0, 0, 0), goal=(1, 0), render=lambda: image)
    assert det.detect(obs) == det.detect_image(image)
    np.testing.assert_array_equal(seen[0], image[:, :, ::-1])
    assert det.detect(Observation(t=0.0, state=RobotState(0, 0, 0), goal=(1, 0))) == []


def test_missing_weights_say_what_to_obtain(tmp_path):
    missing = tmp_path / "models" / "yolov8m.pt"
    with pytest.raises(MissingWeightsError) as info:
        YoloDetector(YoloConfig(weights=missing))
    message = str(info.value)
    assert "yolov8m.pt" in message and str(missing) in message
    assert "nothing is downloaded" in message
    assert not missing.exists()
    with pytest.raises(MissingWeightsError, match=r"yolov8n-pose\.pt"):
        YoloDetector(YoloConfig(pose_weights="yolov8n-pose.pt"))  # a hub name, not a file


def test_bad_configurations(tiny_yolo_weights):
    with pytest.raises(ValueError, match="weights"):
        YoloDetector(YoloConfig())
    with pytest.raises(ValueError, match="pose"):
        YoloDetector(YoloConfig(pose_weights=tiny_yolo_weights["detect"]))
    with pytest.raises(ValueError, match="door_classes"):
        YoloDetector(
            YoloConfig(
                weights=tiny_yolo_weights["detect"],
                door_weights=tiny_yolo_weights["detect"],
                door_classes=["door"],
            )
        )
    with pytest.raises(ValueError):
        YoloConfig(conf=2.0)
    with pytest.raises(ValueError):
        YoloConfig(wieghts="x.pt")
    with pytest.raises(ValueError, match="HxWx3"):
        YoloDetector(YoloConfig(weights=tiny_yolo_weights["detect"])).detect_image(
            np.zeros((10, 10), np.uint8)
        )


def test_class_resolution_and_box_filtering():
    names = {0: "person", 1: "bicycle", 2: "door"}
    assert resolve_classes(names, [0, "Door"], "door_classes") == [0, 2]
    with pytest.raises(ValueError, match="bicycle"):
        resolve_classes(names, ["gesture"], "gesture_classes")
    found = boxes_to_detections(
        np.array([[0, 0, 10, 20], [1, 1, 5, 5], [2, 2, 8, 9]]),
        np.array([0, 1, 2]),
        np.array([0.9, 0.8, 0.7]),
        [0, 2],
        "person",
    )
    assert [d.box for d in found] == [(0, 0, 10, 20), (2, 2, 8, 9)]
    assert [d.score for d in found] == pytest.approx([0.9, 0.7])
    assert found[0].height == 20


def test_offline_setup_puts_fonts_in_the_config_dir():
    folder = setup_ultralytics_offline()
    assert (folder / "Arial.ttf").stat().st_size > 100_000
    assert (folder / "Arial.Unicode.ttf").is_file()
    assert os.environ["YOLO_OFFLINE"] == "1" and os.environ["YOLO_AUTOINSTALL"] == "0"
    from ultralytics.utils import ONLINE

    assert ONLINE is False


NO_NETWORK_SCRIPT = textwrap.dedent(
    """
    import ipaddress, json, socket, sys

    attempts = []

    def loopback(host):
        if host in ("localhost", None, ""):
            return True
        try:
            return ipaddress.ip_address(host).is_loopback
        except ValueError:
            return False

    real_getaddrinfo = socket.getaddrinfo
    real_connect = socket.socket.connect
    real_connect_ex = socket.socket.connect_ex

    def getaddrinfo(host, *args, **kwargs):
        if not loopback(host):
            attempts.append(["getaddrinfo", str(host)])
            raise OSError("network disabled by the test")
        return real_getaddrinfo(host, *args, **kwargs)

    def guard(address):
        if isinstance(address, tuple) and not loopback(address[0]):
            attempts.append(["connect", str(address[0])])
            raise OSError("network disabled by the test")

    def connect(self, address):
        guard(address)
        return real_connect(self, address)

    def connect_ex(self, address):
        guard(address)
        return real_connect_ex(self, address)

    socket.getaddrinfo = getaddrinfo
    socket.socket.connect = connect
    socket.socket.connect_ex = connect_ex

    try:  # the guard itself works
        socket.create_connection(("192.0.2.1", 80), timeout=1)
    except OSError:
        pass
    guard_works = len(attempts) == 1  # refused at the address lookup
    attempts.clear()

    import numpy as np
    from vlm_social_nav.perception.base import make_detector
    from vlm_social_nav.replay.annotate import draw_detections

    detect, pose = sys.argv[1], sys.argv[2]
    det = make_detector("yolo", weights=detect, pose_weights=pose, imgsz=320, conf=1e-4,
                        device="cpu")
    image = np.random.default_rng(1).integers(0, 256, (240, 320, 3), dtype=np.uint8)
    found = det.detect_image(image)
    draw_detections(image, found, caption="Move right with slow down")
    from ultralytics.utils.plotting import Annotator
    Annotator(image.copy(), font="Arial.ttf").box_label([1, 1, 50, 50], "person")
    print(json.dumps({"guard_works": guard_works, "attempts": attempts, "n": len(found)}))
    """
)


def test_detection_opens_no_network_connection(tiny_yolo_weights, tmp_path):
    env = {k: v for k, v in os.environ.items() if not k.startswith("YOLO_")}
    env["VSN_CACHE_DIR"] = str(tmp_path / "cache")  # a fresh config dir: fonts not yet there
    script = tmp_path / "no_network.py"
    script.write_text(NO_NETWORK_SCRIPT)
    out = subprocess.run(
        [sys.executable, str(script), str(tiny_yolo_weights["detect"]),
         str(tiny_yolo_weights["pose"])],
        capture_output=True, text=True, timeout=240, env=env, check=False,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["guard_works"]
    assert result["attempts"] == []
    assert result["n"] > 0
    assert (tmp_path / "cache" / "ultralytics" / "Ultralytics" / "Arial.ttf").is_file()


def test_cli_detect_image_and_video(tiny_yolo_weights, frames, tmp_path):
    from typer.testing import CliRunner

    from vlm_social_nav.cli import app
    from vlm_social_nav.replay.video import VideoWriter, read_frames, read_image, write_image

    image = tmp_path / "frame.png"
    write_image(image, frames[0])
    runner = CliRunner()
    pose = str(tiny_yolo_weights["pose"])
    out = tmp_path / "annotated.png"
    result = runner.invoke(app, ["detect", str(image), "--pose-weights", pose, "--imgsz", "320",
                                 "--conf", "0.0001", "--json", "--out", str(out)])  # fmt: skip
    assert result.exit_code == 0, result.output
    payload = json.loads(result.output)
    assert payload["kind"] == "image" and payload["width"] == frames[0].shape[1]
    dets = payload["frames"][0]["detections"]
    assert dets and {d["kind"] for d in dets} <= {"person", "gesture"}
    annotated = read_image(out)
    assert annotated.shape == frames[0].shape and not np.array_equal(annotated, frames[0])

    clip = tmp_path / "clip.mp4"
    with VideoWriter(clip, 10.0) as writer:
        for _ in range(10):
            writer.append(frames[0])
    result = runner.invoke(app, ["detect", str(clip), "--weights", str(tiny_yolo_weights["detect"]),
                                 "--imgsz", "320", "--every", "0.5", "--out",
                                 str(tmp_path / "clip-annotated.mp4")])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert result.output.count("t=") == 2
    assert len(list(read_frames(tmp_path / "clip-annotated.mp4"))) == 2

    missing = runner.invoke(app, ["detect", str(image), "--weights", str(tmp_path / "yolov8m.pt")])
    assert missing.exit_code == 2 and "yolov8m.pt" in missing.output
    assert not (tmp_path / "yolov8m.pt").exists()
    bad_out = runner.invoke(app, ["detect", str(image), "--pose-weights", pose, "--out", "x.mp4"])
    assert bad_out.exit_code == 2
