"""Latency of YOLO perception per frame (`YoloDetector.detect_image`) and of the gesture rule.

The models are yolov8n-sized, randomly initialised from ultralytics' bundled yaml files and
reloaded from disk (real weights of the same architecture cost the same compute; random
weights only change how many boxes reach NMS, so the usual conf 0.25 is used). Frames are
320x240 simulator-sized RGB noise, predicted at `--imgsz`. Prints one JSON object with the
median and p90 per configuration, on the machine it ran on.

    .venv/bin/python benchmarks/perception.py [--frames 30] [--imgsz 320 640] [--device cpu]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from vlm_social_nav.machine import cpu_model


def machine() -> str:
    return f"{cpu_model()}, {os.cpu_count()} cores"


def timed(fn, n: int) -> dict[str, float]:
    fn()  # warm-up (first call builds the predictor)
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    ms = np.array(times) * 1e3
    return {
        "median_ms": round(float(np.median(ms)), 2),
        "p90_ms": round(float(np.percentile(ms, 90)), 2),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=30, help="timed frames per configuration")
    parser.add_argument("--imgsz", type=int, nargs="+", default=[320, 640], help="inference sizes")
    parser.add_argument("--device", default="cpu", help="torch device")
    args = parser.parse_args()

    import torch

    from vlm_social_nav.perception.gestures import stop_gestures
    from vlm_social_nav.perception.offline import import_yolo
    from vlm_social_nav.perception.yolo import YoloConfig, YoloDetector

    YOLO = import_yolo()
    torch.manual_seed(0)
    folder = Path(tempfile.mkdtemp(prefix="vsn-bench-yolo-"))
    detect, pose = folder / "detect.pt", folder / "pose.pt"
    YOLO("yolov8n.yaml").save(str(detect))
    YOLO("yolov8n-pose.yaml").save(str(pose))
    image = np.random.default_rng(0).integers(0, 256, (240, 320, 3), dtype=np.uint8)

    results: dict[str, object] = {
        "benchmark": "perception", "machine": machine(), "device": args.device,
        "torch_threads": torch.get_num_threads(), "frame": "320x240", "frames": args.frames,
    }  # fmt: skip
    for imgsz in args.imgsz:
        setups = {
            "person": {"weights": detect},
            "pose_gesture": {"pose_weights": pose},
            "person_and_pose": {"weights": detect, "pose_weights": pose},
        }
        for name, weights in setups.items():
            det = YoloDetector(YoloConfig(imgsz=imgsz, device=args.device, **weights))
            key = f"{name}_{imgsz}px"
            results[key] = timed(lambda det=det: det.detect_image(image), args.frames)

    rng = np.random.default_rng(1)
    keypoints = rng.uniform(0, 300, (100, 17, 3))
    boxes = np.tile([0.0, 0.0, 300.0, 300.0], (100, 1))
    results["gesture_rule_100_people"] = timed(lambda: stop_gestures(keypoints, boxes), 200)
    print(json.dumps(results))


if __name__ == "__main__":
    main()
