"""The distillation dataset on disk: DIR/manifest.jsonl, DIR/images/*.png, DIR/dataset.json.

    DIR/manifest.jsonl   one JSON object per line, a `DistillSample` (keys sorted)
    DIR/images/ID.png    the exact frame the teacher got (HxWx3 uint8 RGB, full resolution)
    DIR/dataset.json     summary: teacher, scenarios, seeds, counts per class, the config

A sample is labelled when its answer parsed (`direction` and `speed` not None); training and
evaluation skip the others. Reading is strict: a missing manifest, a line that is not JSON, a
field the model rejects, a missing or corrupt image is an `InputError` whose one-line message
names the file (and the line and field).

Writing is atomic as a whole: `DatasetWriter` writes into a hidden temp folder beside DIR
and renames it to DIR only when everything is written (`commit`); an exception leaves no
DIR and no temp folder behind.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections import Counter
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ConfigDict, Field, ValidationError

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.io import InputError, format_validation_error
from vlm_social_nav.types import DIRECTIONS, SPEEDS

MANIFEST = "manifest.jsonl"
SUMMARY = "dataset.json"
IMAGES = "images"


class DistillSample(FiniteModel):
    """One teacher query: the frame, the prompt, and what the teacher answered."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    id: str = Field(description="unique sample id, e.g. 'frontal_approach-s0003-q007'")
    episode: str = Field(
        description="group key for splits, e.g. 'frontal_approach-s0003' (a log: its stem)"
    )
    scenario: str = Field(description="scenario name (the records' name), or 'log:<stem>'")
    seed: int | None = Field(description="episode seed; None for a log")
    t: float = Field(description="time the query was asked [s]")
    image: str = Field(description="frame path relative to DIR, e.g. 'images/ID.png'")
    prompt: str = Field(description="the exact prompt the teacher got")
    v: float = Field(description="ego linear velocity of the prompt [m/s]")
    w: float = Field(description="ego angular velocity of the prompt [rad/s]")
    cues: list[str] = Field(description="cue kinds that triggered the query, sorted")
    teacher: str = Field(description="the teacher's VLM spec, e.g. 'oracle'")
    answer: str = Field(description="the teacher's raw answer text (after bound_reply)")
    direction: str | None = Field(
        description="parsed direction (left, straight, right); None: the answer did not parse"
    )
    speed: str | None = Field(
        description="parsed speed (stop, slow down, constant, speed up); None: did not parse"
    )
    scene: dict[str, Any] | None = Field(
        None, description="the SceneDescription as JSON (simulator only), for the oracle"
    )
    tracks: list[tuple[float, float, float, float, float]] | None = Field(
        None,
        description="the advisor's tracked people at the query, robot frame: x, y [m], vx, vy "
        "[m/s], radius [m] each (features.robot_frame_tracks); None: no tracker (a log)",
    )

    def track_array(self) -> np.ndarray:
        """`tracks` as an (n, 5) array ((0, 5) when None)."""
        return np.asarray(self.tracks or [], dtype=float).reshape(-1, 5)

    @property
    def labelled(self) -> bool:
        """True when the answer parsed into a direction and a speed."""
        return self.direction is not None and self.speed is not None

    def to_line(self) -> str:
        """The manifest line: JSON with sorted keys (equal samples give equal bytes)."""
        return json.dumps(self.model_dump(), sort_keys=True)  # finite numbers only (the model)


def manifest_path(dir: str | Path) -> Path:
    return Path(dir) / MANIFEST


def json_objects(path: Path) -> Iterator[tuple[int, dict[str, Any]]]:
    """(line number, object) for each non-blank line of the JSONL file `path` (read as bytes,
    decoded UTF-8); InputError naming "PATH:LINE" for a line that is not JSON or not an
    object, naming PATH for a file that cannot be read."""
    try:
        text = path.read_bytes().decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read: {exc}") from None
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        where = f"{path}:{number}"
        try:
            data = json.loads(line)
        except json.JSONDecodeError as exc:
            raise InputError(f"{where}: not JSON ({exc.msg} at column {exc.colno})") from None
        if not isinstance(data, dict):
            raise InputError(f"{where}: expected a JSON object, got {type(data).__name__}")
        yield number, data


def read_manifest(dir: str | Path) -> list[DistillSample]:
    """The samples of DIR/manifest.jsonl, in file order.

    InputError (one line naming the manifest, the line number and the field) for a missing
    folder or manifest, a line that is not a JSON object, a field DistillSample rejects, a
    duplicate id or an image path outside DIR. Blank lines are skipped.
    """
    path = manifest_path(dir)
    if not Path(dir).is_dir():
        raise InputError(f"dataset {str(dir)!r} is not a folder")
    if not path.is_file():
        raise InputError(f"{path}: no manifest in dataset folder {str(dir)!r}")
    samples: list[DistillSample] = []
    seen: dict[str, int] = {}
    for number, data in json_objects(path):
        where = f"{path}:{number}"
        try:
            sample = DistillSample.model_validate(data)
        except ValidationError as exc:
            message = format_validation_error(where, exc, DistillSample)
            raise InputError("; ".join(message.splitlines())) from None
        _check_sample(sample, where)
        if sample.id in seen:
            raise InputError(f"{where}: id {sample.id!r} repeats line {seen[sample.id]}")
        seen[sample.id] = number
        samples.append(sample)
    return samples


def _check_sample(sample: DistillSample, where: str) -> None:
    """Class names from the paper's lists, an image path inside the folder; InputError
    naming `where` and the field otherwise."""
    if sample.direction is not None and sample.direction not in DIRECTIONS:
        raise InputError(
            f"{where}: field 'direction': {sample.direction!r} is not one of {list(DIRECTIONS)}"
        )
    if sample.speed is not None and sample.speed not in SPEEDS:
        raise InputError(f"{where}: field 'speed': {sample.speed!r} is not one of {list(SPEEDS)}")
    image = Path(sample.image)
    if image.is_absolute() or ".." in image.parts:
        raise InputError(f"{where}: field 'image': {sample.image!r} must be a path inside DIR")


def load_image(dir: str | Path, sample: DistillSample) -> np.ndarray:
    """The sample's frame, HxWx3 uint8 RGB; InputError naming the file when it is missing,
    corrupt or not an RGB image."""
    import imageio.v3 as iio

    path = Path(dir) / sample.image
    if not path.is_file():
        raise InputError(f"{path}: image of sample {sample.id!r} is missing")
    try:
        image = np.asarray(iio.imread(path, plugin="pillow"))
    except Exception as exc:
        raise InputError(f"{path}: cannot read the image of sample {sample.id!r}: {exc}") from None
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
        raise InputError(
            f"{path}: expected an HxWx3 uint8 RGB image, got shape {image.shape} {image.dtype}"
        )
    return image


def class_counts(samples: Iterable[DistillSample]) -> dict[str, Any]:
    """Counts of the labelled samples per direction, per speed and per 'direction|speed'
    pair, and of the unlabelled ones."""
    samples = list(samples)
    labelled = [s for s in samples if s.labelled]
    pairs = Counter(f"{s.direction}|{s.speed}" for s in labelled)
    return {
        "samples": len(samples),
        "labelled": len(labelled),
        "unlabelled": len(samples) - len(labelled),
        "direction": {d: sum(s.direction == d for s in labelled) for d in DIRECTIONS},
        "speed": {v: sum(s.speed == v for s in labelled) for v in SPEEDS},
        "pair": {k: pairs[k] for k in sorted(pairs)},
    }


def check_output(out: str | Path, force: bool) -> None:
    """ValueError (one line naming `out`) when `out` is a file, or a non-empty folder and
    not `force`."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"{out} is a file, not a dataset folder")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise ValueError(f"{out} exists and is not empty: give another folder, or --force")


class DatasetWriter:
    """Writes a dataset into a temp folder beside `out`; `commit()` renames it to `out`.

    Use as a context manager: leaving it removes the temp folder (after `commit` it is gone
    already), so an exception leaves `out` as it was. With `force`, an existing `out` is
    replaced at commit (only then).
    """

    def __init__(self, out: str | Path, force: bool = False) -> None:
        self.out = Path(out)
        check_output(self.out, force)
        self.out.parent.mkdir(parents=True, exist_ok=True)
        self.tmp = Path(tempfile.mkdtemp(dir=self.out.parent, prefix=f".{self.out.name}.partial-"))
        (self.tmp / IMAGES).mkdir()
        self.samples: list[DistillSample] = []
        self._ids: set[str] = set()

    def __enter__(self) -> DatasetWriter:
        return self

    def __exit__(self, kind: Any, exc: Any, tb: Any) -> None:
        shutil.rmtree(self.tmp, ignore_errors=True)  # nothing there after a commit

    def add(self, sample: DistillSample, image: np.ndarray) -> None:
        """Write the sample's frame as PNG (at `sample.image`, whatever its suffix) and keep
        the sample. ValueError for a repeated id, a path outside the folder, a frame that is
        not HxWx3 uint8."""
        import imageio.v3 as iio

        if sample.id in self._ids:
            raise ValueError(f"sample id {sample.id!r} is used twice")
        _check_sample(sample, f"sample {sample.id!r}")
        frame = np.asarray(image)
        if frame.dtype != np.uint8 or frame.ndim != 3 or frame.shape[2] != 3:
            raise ValueError(
                f"sample {sample.id!r}: the frame must be HxWx3 uint8, got {frame.shape} "
                f"{frame.dtype}"
            )
        path = self.tmp / sample.image
        path.parent.mkdir(parents=True, exist_ok=True)
        iio.imwrite(path, frame, extension=".png")
        self._ids.add(sample.id)
        self.samples.append(sample)

    def commit(self, summary: dict[str, Any]) -> dict[str, Any]:
        """Write manifest.jsonl and dataset.json (the summary plus the class counts: JSON,
        indent 1, keys sorted; ValueError for NaN or inf) and rename the folder to `out` (an
        existing `out` is replaced). Returns dataset.json's content."""
        data = {**summary, "counts": class_counts(self.samples)}
        text = json.dumps(data, indent=1, sort_keys=True, allow_nan=False) + "\n"
        (self.tmp / SUMMARY).write_text(text, encoding="utf-8")
        lines = [s.to_line() + "\n" for s in self.samples]
        (self.tmp / MANIFEST).write_text("".join(lines), encoding="utf-8")
        if self.out.exists():  # --force: the old dataset goes only now
            old = self.out.with_name(f".{self.out.name}.old-{os.getpid()}")
            os.replace(self.out, old)
            os.replace(self.tmp, self.out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(self.tmp, self.out)
        return data


def scene_to_json(scene: Any) -> dict[str, Any] | None:
    """A SceneDescription as a JSON mapping (people, doors: lists of their fields)."""
    from dataclasses import asdict

    return None if scene is None else asdict(scene)


def scene_from_json(data: dict[str, Any] | None, where: str = "scene") -> Any:
    """The SceneDescription of `scene_to_json`'s mapping (None: None); InputError naming
    `where` for a mapping that is not one."""
    from vlm_social_nav.types import DoorState, PersonState, SceneDescription

    if data is None:
        return None
    try:
        people = tuple(PersonState(**p) for p in data.get("people", ()))
        doors = tuple(DoorState(**d) for d in data.get("doors", ()))
    except (TypeError, AttributeError) as exc:
        raise InputError(f"{where}: not a scene description: {exc}") from None
    return SceneDescription(people=people, doors=doors)
