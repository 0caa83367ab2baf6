"""The `student` backend: a small image model distilled from a teacher VLM (issue 12).

`student` uses the packaged weights (`vlm_social_nav/distill/default_student.npz`, trained by
`make student`), `student:PATH` a weights file of `vsn distill train`. The net reads the
camera frame, the prompt (ego state, the "People around you" lines) and the tracked people
(`VLMRequest.people` seen from `VLMRequest.state`; none: zeros) with numpy only
(`distill.weights.StudentInference`, no torch) and answers in the paper's grammar, "Move
DIRECTION with SPEED", so the parser, the scoring, the advisor and the logs apply unchanged.

Latency: on simulated time (`VLMRequest.simulated`) the fixed `StudentConfig.latency_s`, so an
episode stays deterministic; on a real clock the measured compute time. The backend holds no
state between queries (safe in the advisor's thread mode).
"""

from __future__ import annotations

import time
from functools import lru_cache
from pathlib import Path

from pydantic import ConfigDict, Field

from vlm_social_nav.distill.features import robot_frame_tracks
from vlm_social_nav.distill.weights import StudentInference, load_student
from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.vlm.base import VLMError, VLMReply, VLMRequest, register_backend

DEFAULT_WEIGHTS = Path(__file__).resolve().parent.parent / "distill" / "default_student.npz"


class StudentConfig(FiniteModel):
    """Options of the `student` backend."""

    model_config = ConfigDict(extra="forbid")

    latency_s: float = Field(
        0.02,
        ge=0,
        description="latency reported on simulated time [s] (default 0.02, about the "
        "benchmark's median answer time on one core); on a real clock the measured time",
    )


@lru_cache(maxsize=8)
def _cached(path: str, mtime_ns: int, size: int) -> StudentInference:
    return load_student(path)


def _load(path: Path) -> StudentInference:
    """The inference of `path`, read once per file version (episodes share it)."""
    try:
        stat = path.stat()
    except OSError:
        return load_student(path)  # the one-line "do not exist" error
    return _cached(str(path), stat.st_mtime_ns, stat.st_size)


class StudentBackend:
    """Answers from the student net; see the module docstring."""

    def __init__(self, model: StudentInference, config: StudentConfig, name: str) -> None:
        self.model = model
        self.config = config
        self.name = name

    def query(self, request: VLMRequest) -> VLMReply:
        if request.image is None:
            raise VLMError("student needs a camera frame")
        started = time.perf_counter()
        try:
            tracks = robot_frame_tracks(request.people, request.state)
            direction, speed = self.model(request.image, request.prompt, tracks)
        except ValueError as exc:
            raise VLMError(f"student: {exc}") from None
        elapsed = time.perf_counter() - started
        latency = self.config.latency_s if request.simulated else elapsed
        return VLMReply(text=f"Move {direction} with {speed}", latency_s=latency)


@register_backend("student", options=StudentConfig, deterministic=True)
def make_student(arg: str = "", **options: object) -> StudentBackend:
    """`student` (the packaged weights) or `student:PATH`; options are StudentConfig fields."""
    config = StudentConfig(**options)  # type: ignore[arg-type]
    if arg:
        path = Path(arg).expanduser()
    else:
        path = DEFAULT_WEIGHTS
        if not path.is_file():
            raise ValueError(
                f"the packaged student weights {path} do not exist yet: run `make student` "
                "(or give a file: --vlm student:PATH)"
            )
    return StudentBackend(_load(path), config, f"student:{arg}" if arg else "student")
