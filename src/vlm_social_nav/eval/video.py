"""Episode videos like the paper's Fig. 4: the top-down map beside the robot's camera frame.

Left: the map (walls, door zones, goal) with the robot's trajectory (red) and the people's
(gray), the robot and the people as discs at their current positions (a person showing the
stop gesture in orange). Right: the egocentric camera frame, captioned at its top left with the
latest VLM answer. One video frame per control step, written as MP4 with imageio (its bundled
ffmpeg), to a temp file renamed on success, so no half-written video is left behind.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import ConfigDict, Field

from vlm_social_nav.eval.judge import judge
from vlm_social_nav.eval.record import EpisodeRecord, StepRecord
from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.io import atomic_path
from vlm_social_nav.secrets import redact
from vlm_social_nav.types import DoorZone

ROBOT_COLOR = "#d62728"  # red, as in the paper's figures
PERSON_COLOR = "#7f7f7f"
GESTURE_COLOR = "#ff7f0e"


class VideoConfig(FiniteModel):
    """Layout and encoding of an episode video."""

    model_config = ConfigDict(extra="forbid")

    fps: float = Field(10.0, gt=0, description="frames per second (10 = real time at dt 0.1 s)")
    width: int = Field(960, ge=160, description="video width [px]; a multiple of 16")
    height: int = Field(400, ge=96, description="video height [px]; a multiple of 16")
    margin: float = Field(0.8, ge=0, description="map border around the walls and the task [m]")
    quality: int = Field(7, ge=1, le=10, description="imageio/ffmpeg quality, 10 is best")
    preset: Literal[
        "ultrafast", "superfast", "veryfast", "faster", "fast", "medium", "slow", "slower"
    ] = Field(
        "veryfast",
        description="libx264's speed preset: veryfast encodes an episode (238 frames, "
        "640x272) in 0.9 s of CPU against 1.75 s for ffmpeg's medium, for a 4 % larger file",
    )

    def model_post_init(self, __context: object) -> None:
        for name in ("width", "height"):
            if getattr(self, name) % 16:
                raise ValueError(
                    f"VideoConfig.{name}={getattr(self, name)} must be a multiple of 16 (MP4 "
                    "macro blocks)"
                )


def latest_answer(step: StepRecord, previous: str | None) -> str | None:
    """The most recent raw VLM answer known at this step (from the query events or advice)."""
    for event in reversed(step.queries):
        if event.answer:
            return event.answer
    if step.advice is not None and step.advice.answer is not None:
        return step.advice.answer
    return previous


def caption_text(answer: str | None) -> str:
    """The caption drawn over the camera frame: the answer on one line, secrets redacted."""
    if not answer:
        return "VLM: (no answer yet)"
    return redact(f'VLM: "{" ".join(answer.split())}"')


def map_extent(
    walls: Sequence[Sequence[float]], points: Sequence[Sequence[float]], margin: float
) -> tuple[float, float, float, float]:
    """xmin, xmax, ymin, ymax [m] covering the walls and the given points."""
    xs = [p[0] for p in points] + [c for w in walls for c in (w[0], w[2])]
    ys = [p[1] for p in points] + [c for w in walls for c in (w[1], w[3])]
    if not xs:
        xs, ys = [0.0], [0.0]
    return min(xs) - margin, max(xs) + margin, min(ys) - margin, max(ys) + margin


def door_rectangle(door: DoorZone) -> tuple[np.ndarray, np.ndarray]:
    """Closed outline (xs, ys) of a door zone."""
    corners = np.array([*door.polygon(), door.polygon()[0]])
    return corners[:, 0], corners[:, 1]


class EpisodeVideo:
    """Streams one composite frame per step into an MP4 file (see the module docstring).

    Use as a context manager: on an exception the temp file is removed, on success it is
    renamed to `path`.
    """

    def __init__(
        self,
        path: str | Path,
        walls: Sequence[Sequence[float]],
        goal: tuple[float, float],
        start: tuple[float, float],
        robot_radius: float,
        doors: Sequence[DoorZone] = (),
        title: str = "",
        config: VideoConfig | None = None,
    ) -> None:
        import imageio.v2 as imageio
        import matplotlib

        matplotlib.use("Agg")
        from matplotlib.figure import Figure

        self.config = config or VideoConfig()
        self.path = Path(path)
        self._atomic = atomic_path(self.path)
        self.tmp = self._atomic.__enter__()
        self.robot_radius = robot_radius
        self.answer: str | None = None
        self.robot_xy: list[tuple[float, float]] = []
        self.people_xy: dict[int, list[tuple[float, float]]] = {}
        self.frames = 0

        c = self.config
        self.figure = Figure(figsize=(c.width / 100, c.height / 100), dpi=100)
        self.map_ax = self.figure.add_axes((0.01, 0.02, 0.47, 0.90))
        self.title = title
        self._title_font = title_font(TITLE_SIZE_PX)
        # The camera frame is pasted into the pixels (matplotlib's imshow costs ~50 ms a frame):
        # the right half below the title line.
        self.ego_region = (c.width // 2 + 10, 30, c.width - c.width // 2 - 20, c.height - 40)
        self._captions: dict[str, np.ndarray] = {}

        ax = self.map_ax
        xmin, xmax, ymin, ymax = map_extent(walls, [goal, start], c.margin)
        ax.set_xlim(xmin, xmax)
        ax.set_ylim(ymin, ymax)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xticks([])
        ax.set_yticks([])
        for door in doors:
            ax.fill(*door_rectangle(door), color="#c6dbef", alpha=0.6, lw=0)
        for x1, y1, x2, y2 in walls:
            ax.plot([x1, x2], [y1, y2], color="black", lw=2.5, solid_capstyle="butt")
        ax.plot(*goal, marker="*", color="#2ca02c", markersize=14, ls="none")
        (self.robot_path,) = ax.plot([], [], color=ROBOT_COLOR, lw=1.8)
        (self.robot_heading,) = ax.plot([], [], color="black", lw=1.5)
        self.robot_disc = _circle(ax, start, robot_radius, ROBOT_COLOR)
        self.people_paths: dict[int, Any] = {}
        self.people_discs: dict[int, Any] = {}
        self.ax_ref = ax

        self.writer = imageio.get_writer(
            self.tmp,
            format="FFMPEG",
            mode="I",
            fps=c.fps,
            quality=c.quality,
            macro_block_size=16,
            ffmpeg_params=["-preset", c.preset],
        )

    def add(self, step: StepRecord, ego: np.ndarray | None) -> None:
        """Draw the map at this step and the camera frame; append one video frame."""
        self.answer = latest_answer(step, self.answer)
        self.robot_xy.append((step.x, step.y))
        xs, ys = zip(*self.robot_xy, strict=True)
        self.robot_path.set_data(xs, ys)
        self.robot_disc.center = (step.x, step.y)
        tip = self.robot_radius * 2.0
        self.robot_heading.set_data(
            [step.x, step.x + tip * math.cos(step.theta)],
            [step.y, step.y + tip * math.sin(step.theta)],
        )
        seen = set()
        for person in step.pedestrians:
            seen.add(person.id)
            path = self.people_xy.setdefault(person.id, [])
            path.append((person.x, person.y))
            if person.id not in self.people_paths:
                (self.people_paths[person.id],) = self.ax_ref.plot([], [], color=PERSON_COLOR, lw=1)
                self.people_discs[person.id] = _circle(
                    self.ax_ref, (person.x, person.y), person.radius, PERSON_COLOR
                )
            px, py = zip(*path, strict=True)
            self.people_paths[person.id].set_data(px, py)
            disc = self.people_discs[person.id]
            disc.center = (person.x, person.y)
            disc.set_facecolor(GESTURE_COLOR if person.gesturing else PERSON_COLOR)
            disc.set_visible(True)
        for pid, disc in self.people_discs.items():
            if pid not in seen:
                disc.set_visible(False)

        canvas = self.figure.canvas
        if not hasattr(canvas, "buffer_rgba"):
            from matplotlib.backends.backend_agg import FigureCanvasAgg

            canvas = FigureCanvasAgg(self.figure)
        canvas.draw()
        frame = np.array(np.asarray(canvas.buffer_rgba())[:, :, :3])
        paste_camera(frame, ego, self.ego_region, self._caption(caption_text(self.answer)))
        title = f"{self.title}   t = {step.t:5.1f} s   v = {step.v:.2f} m/s"
        frame = draw_title(frame, title, self._title_font)
        self.writer.append_data(frame)
        self.frames += 1

    def _caption(self, text: str) -> np.ndarray:
        """The caption as an RGBA patch (white on translucent black), made once per text."""
        if text not in self._captions:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            width = self.ego_region[2]
            figure = Figure(figsize=(width / 100, 0.3), dpi=100)
            figure.patch.set_alpha(0.0)
            figure.text(
                0.01,
                0.5,
                text,
                va="center",
                ha="left",
                fontsize=11,
                color="white",
                bbox={"facecolor": "black", "alpha": 0.65, "pad": 3, "lw": 0},
            )
            canvas = FigureCanvasAgg(figure)
            canvas.draw()
            self._captions[text] = np.array(np.asarray(canvas.buffer_rgba()))
        return self._captions[text]

    def close(self, keep: bool = True) -> None:
        """Finish the file: renamed to `path` when `keep`, removed otherwise."""
        self.writer.close()
        if keep:
            self._atomic.__exit__(None, None, None)
        else:
            self.tmp.unlink(missing_ok=True)

    def __enter__(self) -> EpisodeVideo:
        return self

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        self.close(keep=exc_type is None)


TITLE_SIZE_PX = 13  # the title line's font size [px]
TITLE_BASELINE_PX = (6, 14)  # where the title's baseline starts, from the top left [px]


def title_font(size_px: int) -> Any:
    """Matplotlib's bundled monospace font (DejaVu Sans Mono) at `size_px`, for Pillow."""
    from matplotlib import font_manager
    from PIL import ImageFont

    path = font_manager.findfont(font_manager.FontProperties(family="monospace"))
    return ImageFont.truetype(path, size_px)


def draw_title(frame: np.ndarray, text: str, font: Any) -> np.ndarray:
    """`frame` with `text` written in black along the top (Pillow: under 1 ms, where
    matplotlib's text drawing takes about 11 ms a frame here, as much as all the rest)."""
    from PIL import Image, ImageDraw

    image = Image.fromarray(frame)
    ImageDraw.Draw(image).text(TITLE_BASELINE_PX, text, fill=(0, 0, 0), font=font, anchor="ls")
    return np.asarray(image)


def paste_camera(
    frame: np.ndarray,
    camera: np.ndarray | None,
    region: tuple[int, int, int, int],
    caption: np.ndarray | None = None,
) -> None:
    """Scale `camera` (nearest neighbour) into `region` (x, y, w, h [px]) of `frame`, in place,
    centred, with the RGBA `caption` blended over its top-left corner. No camera: dark gray."""
    x, y, w, h = region
    if camera is None:
        camera = np.full((3, 4, 3), 60, np.uint8)
    ch, cw = camera.shape[:2]
    scale = min(w / cw, h / ch)
    tw, th = max(1, int(cw * scale)), max(1, int(ch * scale))
    x0, y0 = x + (w - tw) // 2, y + (h - th) // 2
    rows = (np.arange(th) * ch / th).astype(int)
    cols = (np.arange(tw) * cw / tw).astype(int)
    frame[y0 : y0 + th, x0 : x0 + tw] = camera[rows][:, cols, :3]
    if caption is not None:
        patch = caption[: th - 8, : tw - 8]
        alpha = patch[:, :, 3:4].astype(np.float32) / 255.0
        target = frame[y0 + 4 : y0 + 4 + patch.shape[0], x0 + 4 : x0 + 4 + patch.shape[1]]
        target[:] = (target * (1.0 - alpha) + patch[:, :, :3] * alpha).astype(np.uint8)


def _circle(ax: Any, center: Sequence[float], radius: float, color: str) -> Any:
    from matplotlib.patches import Circle

    patch = Circle(tuple(center), radius, facecolor=color, edgecolor="black", lw=0.8, zorder=3)
    ax.add_patch(patch)
    return patch


def write_video(
    record: EpisodeRecord,
    frames: Sequence[np.ndarray | None],
    path: str | Path,
    config: VideoConfig | None = None,
) -> Path:
    """Write the video of a recorded episode, given one camera frame (or None) per step."""
    if len(frames) != len(record.steps):
        raise ValueError(
            f"write_video: {len(frames)} frames for {len(record.steps)} steps; give one per step"
        )
    verdict = judge(record).outcome
    title = f"{record.scenario}  policy={record.policy}  seed={record.seed}  -> {verdict}"
    with EpisodeVideo(
        path,
        record.walls,
        record.goal,
        record.start,
        record.robot_radius,
        record.doors,
        title=title,
        config=config,
    ) as video:
        for step, frame in zip(record.steps, frames, strict=True):
            video.add(step, frame)
    return Path(path)
