"""Answer time of the `student` backend on one CPU core (issue 12's target: <= 20 ms median).

One process pinned to one core (sched_setaffinity) with BLAS/OpenMP threads 1, numpy only (no
torch is imported): each query is a 320x240 frame (simulator-sized RGB noise) and a prompt with
three people lines and the same three people as tracks through `StudentBackend.query` (block
means, prompt parsing, the track slots, the numpy forward pass). Weights: `--weights FILE`,
else the packaged default, else random weights of the default architecture (the compute is
the same). Prints one JSON object: median and p90 of the whole answer and of its parts, on the
machine it ran on.

    .venv/bin/python benchmarks/student.py [--queries 200] [--weights FILE]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # before numpy is imported: one BLAS thread

import argparse  # noqa: E402
import json  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from vlm_social_nav.machine import cpu_model  # noqa: E402


def timed(fn, n: int) -> dict[str, float]:
    for _ in range(3):
        fn()  # warm-up
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    ms = np.array(times) * 1e3
    return {
        "median_ms": round(float(np.median(ms)), 3),
        "p90_ms": round(float(np.percentile(ms, 90)), 3),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--queries", type=int, default=200, help="timed queries")
    parser.add_argument("--weights", type=Path, default=None, help="student weights file")
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})

    from vlm_social_nav.distill.features import image_input, prompt_input, robot_frame_tracks
    from vlm_social_nav.distill.weights import StudentNetConfig, save_student
    from vlm_social_nav.social.prompt import build_prompt
    from vlm_social_nav.types import RobotState, TrackedPerson
    from vlm_social_nav.vlm.base import VLMRequest
    from vlm_social_nav.vlm.student import DEFAULT_WEIGHTS, make_student

    weights = args.weights
    source = "file"
    if weights is None and DEFAULT_WEIGHTS.is_file():
        weights, source = DEFAULT_WEIGHTS, "packaged"
    if weights is None:
        config = StudentNetConfig()
        rng = np.random.default_rng(0)
        arrays = {
            k: (0.1 * rng.standard_normal(s)).astype(np.float32)
            for k, s in config.weight_shapes().items()
        }
        weights = Path(tempfile.mkdtemp(prefix="vsn-bench-student-")) / "random.npz"
        save_student(weights, config, arrays, {})
        source = "random (default architecture)"
    backend = make_student(str(weights))
    model = backend.model
    frame = np.random.default_rng(1).integers(0, 256, (240, 320, 3), dtype=np.uint8)
    people = [
        "- 3 people",
        "- 1.8 m ahead, slightly left, walking toward you",
        "- 3.2 m to your right, standing",
        "- 2.5 m behind you, walking toward you",
    ]
    prompt = build_prompt(0.42, 0.0, people=people)
    state = RobotState(0.0, 0.0, 0.0, 0.42, 0.0)
    tracked = (
        TrackedPerson(1, 1.43, 1.10, -1.0, 0.0),
        TrackedPerson(2, 0.0, -3.2, 0.0, 0.0),
        TrackedPerson(3, -2.5, 0.0, 1.2, 0.0),
    )
    request = VLMRequest(prompt=prompt, image=frame, people=tracked, state=state)
    tracks = robot_frame_tracks(tracked, state)
    x = image_input(frame, model.config.inputs)[None]
    p = prompt_input(prompt, model.config.inputs, tracks)[None]
    n_weights = sum(int(a.size) for a in model.arrays.values())
    result = {
        "machine": f"{cpu_model()}, {os.cpu_count()} cores (pinned to 1)",
        "weights": source,
        "weights_file_bytes": Path(weights).stat().st_size,
        "parameters": n_weights,
        "queries": args.queries,
        "answer": backend.query(request).text,
        **timed(lambda: backend.query(request), args.queries),
        "image_input": timed(lambda: image_input(frame, model.config.inputs), args.queries),
        "prompt_input": timed(
            lambda: prompt_input(prompt, model.config.inputs, tracks), args.queries
        ),
        "forward": timed(lambda: model.logits(x, p), args.queries),
        "target_median_ms": 20.0,
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
