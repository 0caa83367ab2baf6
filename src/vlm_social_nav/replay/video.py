"""Reading frames from images and videos, writing annotated videos (imageio, its own ffmpeg).

Frames are HxWx3 uint8 RGB. Videos are read in order with their timestamps; writing goes to a
temporary file that is renamed at the end, so no half-written video is left behind.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path
from types import TracebackType

import numpy as np

from vlm_social_nav.io import atomic_path

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".webp", ".tif", ".tiff")
VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".webm", ".gif")


def is_image(path: str | Path) -> bool:
    return Path(path).suffix.lower() in IMAGE_SUFFIXES


def is_video(path: str | Path) -> bool:
    return Path(path).suffix.lower() in VIDEO_SUFFIXES


def _check_suffix(path: Path, allowed: tuple[str, ...], what: str) -> None:
    if path.suffix.lower() not in allowed:
        raise ValueError(f"{path}: the {what} must end in one of {', '.join(allowed)}")


def as_rgb(frame: np.ndarray) -> np.ndarray:
    """HxWx3 uint8 RGB from a grey, RGB or RGBA frame."""
    f = np.asarray(frame)
    if f.ndim == 2:
        f = np.repeat(f[:, :, None], 3, axis=2)
    if f.ndim != 3 or f.shape[2] < 3:
        raise ValueError(f"not an image frame: shape {f.shape}")
    f = f[:, :, :3]
    if f.dtype != np.uint8:
        f = np.clip(f, 0, 255).astype(np.uint8)
    return np.ascontiguousarray(f)


def read_image(path: str | Path) -> np.ndarray:
    """One image file as HxWx3 uint8 RGB; ValueError when missing or unreadable."""
    import imageio.v3 as iio

    p = Path(path)
    if not p.is_file():
        raise ValueError(f"image file not found: {p}")
    try:
        return as_rgb(iio.imread(p))
    except Exception as exc:  # imageio raises many kinds
        raise ValueError(f"{p}: cannot read the image ({exc})") from exc


def video_fps(path: str | Path) -> float:
    """Frames per second of a video file (GIF: from its frame duration)."""
    import imageio

    p = Path(path)
    with imageio.get_reader(p) as reader:
        meta = reader.get_meta_data()
    if meta.get("fps"):
        return float(meta["fps"])
    if meta.get("duration"):  # GIF: milliseconds per frame
        return 1000.0 / float(meta["duration"])
    raise ValueError(f"{p}: the video gives no frame rate")


def read_frames(path: str | Path, every_s: float = 0.0) -> Iterator[tuple[int, float, np.ndarray]]:
    """Yield (frame index, time [s], RGB frame) for the frames every `every_s` seconds.

    `every_s` = 0 yields every frame. Time is index / fps from the start of the file.
    """
    import imageio

    p = Path(path)
    if not p.is_file():
        raise ValueError(f"video file not found: {p}")
    _check_suffix(p, VIDEO_SUFFIXES, "video")
    if not (math.isfinite(every_s) and every_s >= 0):
        raise ValueError(f"--every must be a finite number >= 0 (seconds), got {every_s}")
    fps = video_fps(p)
    next_t = 0.0
    with imageio.get_reader(p) as reader:
        for index, frame in enumerate(reader):
            t = index / fps
            if t + 0.5 / fps < next_t:
                continue
            yield index, t, as_rgb(frame)
            next_t = t + every_s


class VideoWriter:
    """Writes RGB frames to an .mp4 or .gif at `fps`; the file appears only on a clean close."""

    def __init__(self, path: str | Path, fps: float) -> None:
        import imageio

        self.path = Path(path)
        _check_suffix(self.path, (".mp4", ".gif"), "annotated video")
        if fps <= 0:
            raise ValueError(f"fps must be > 0, got {fps}")
        self._atomic = atomic_path(self.path)
        self._tmp = self._atomic.__enter__()
        if self.path.suffix.lower() == ".gif":
            self._writer = imageio.get_writer(self._tmp, duration=1000.0 / fps, loop=0)
        else:
            self._writer = imageio.get_writer(self._tmp, fps=fps, macro_block_size=1)
        self.frames = 0

    def append(self, frame: np.ndarray) -> None:
        self._writer.append_data(as_rgb(frame))
        self.frames += 1

    def close(self, keep: bool = True) -> None:
        self._writer.close()
        if keep and self.frames:
            self._atomic.__exit__(None, None, None)
        else:
            self._tmp.unlink(missing_ok=True)

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(
        self, exc_type: type | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close(keep=exc_type is None)


def write_image(path: str | Path, image: np.ndarray) -> None:
    """Write an RGB image atomically (format from the suffix)."""
    import imageio.v3 as iio

    p = Path(path)
    _check_suffix(p, IMAGE_SUFFIXES, "image")
    with atomic_path(p) as tmp:
        iio.imwrite(tmp, as_rgb(image))
