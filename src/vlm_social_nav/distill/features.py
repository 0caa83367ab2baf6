"""The student's inputs, with numpy only: the camera frame and the prompt as arrays.

- `image_input`: the HxWx3 uint8 RGB frame, shrunk by exact area means to the net's input
  size (`StudentInputConfig.image_width` x `image_height`), as a (3, h, w) float32 array in
  [0, 1]. A 320x240 frame -> 80x60 is the mean of each 4x4 block; a size that does not divide
  the frame averages the pixels of each (unequal) block between floor(i * H / h) and
  floor((i + 1) * H / h), so any frame at least as large as the input works.
- `prompt_input`: what the prompt says that one frame cannot show (`social.prompt`): the ego
  speed ("- linear velocity: 0.28"), the heading word, and the "People around you" lines
  (`social.prompt.describe_people`): the count, and for each of the nearest
  `StudentInputConfig.people` people the distance, the bearing sector (one-hot) and the motion
  word (one-hot). A prompt without the section (the paper's prompt, `vsn ask`) gives zeros
  there and a 0 in the "section present" slot; a line that does not parse is skipped.
- the tracks (`StudentInputConfig.tracks` > 0): the same people in numbers, as the advisor's
  tracker has them (`VLMRequest.people` and `.state`, turned into the robot frame by
  `robot_frame_tracks`; a dataset's `tracks`): for each of the nearest `tracks` tracks its
  position, velocity, bearing and, for the straight relative motion at the robot's speed,
  how fast it closes in, when and how near it comes closest (the usual features of learned
  crowd navigation, e.g. CADRL's, Chen et al. 2017). No tracks (`vsn ask`, a log) give zeros.

The layout of the prompt vector (`prompt_feature_names` names each slot):

    [0]      ego speed v [m/s] (clipped to [0, speed_max])
    [1..S]   speed thermometer: 1 where v >= k * speed_step, k = 1..S
    3 slots  heading word one-hot (DIRECTIONS order: left, straight, right)
    1 slot   people section present (0/1)
    1 slot   people count / max_count (clipped to 1)
    per person (nearest first, `people` of them): present (0/1), distance / people_range,
             x / people_range, y / people_range (the sector's middle bearing),
             sector one-hot (len(SECTORS)), motion one-hot (len(MOTIONS))
    motion grid (`motion_grid`, len(MOTIONS) x len(SECTORS), motion-major): for each motion
             word and sector, the nearest listed person's closeness 1 - distance /
             people_range (0 beyond people_range), 0 when nobody is there: every listed person,
             whatever their rank (the order-free summary the few person slots cannot give)
    per track (nearest first, `tracks` of them; robot frame, x forward, y left; R =
             people_range, S = speed_scale, relative motion r = (vx - v, vy)):
             present (0/1), x / R, y / R, vx / S, vy / S, distance / R, cos and sin of the
             bearing, closing speed -(p . r) / |p| / S, time of closest approach
             clip(-(p . r) / |r|^2, 0, approach_horizon) / approach_horizon, and at that time
             the distance / R and y / R (both clipped to [-1, 1])
"""

from __future__ import annotations

import math
import re

import numpy as np
from pydantic import ConfigDict, Field

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.types import DIRECTIONS, SPEEDS, RobotState, TrackedPerson

__all__ = [
    "DIRECTIONS",
    "MOTIONS",
    "SECTORS",
    "SPEEDS",
    "StudentInputConfig",
    "image_input",
    "prompt_feature_names",
    "prompt_input",
    "prompt_size",
    "robot_frame_tracks",
]

# social.prompt.bearing_words' sectors and the middle of each [deg, + left of the heading].
SECTORS: tuple[tuple[str, float], ...] = (
    ("ahead", 0.0),
    ("ahead, slightly left", 37.5),
    ("ahead, slightly right", -37.5),
    ("to your left", 90.0),
    ("to your right", -90.0),
    ("behind you, on the left", 142.5),
    ("behind you, on the right", -142.5),
    ("behind you", 180.0),
)
# social.prompt.motion_words' words.
MOTIONS: tuple[str, ...] = (
    "standing",
    "walking toward you",
    "walking away from you",
    "crossing from your right to your left",
    "crossing from your left to your right",
)
PEOPLE_SECTION = "People around you:"

_SPEED = re.compile(r"^- linear velocity:\s*([-+]?\d+(?:\.\d*)?)\s*$", re.MULTILINE)
_HEADING = re.compile(r"^- heading direction:\s*(\w+)\s*$", re.MULTILINE)
_COUNT = re.compile(r"^- (\d+) (?:person|people)$")
_PERSON = re.compile(r"^- (\d+(?:\.\d*)?) m (.+?), ([a-z ]+)$")


class StudentInputConfig(FiniteModel):
    """The sizes and scales of the student's inputs (see the module docstring)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    image_width: int = Field(
        80, ge=1, le=640, description="width of the net's input image [px] (default 80)"
    )
    image_height: int = Field(
        60, ge=1, le=480, description="height of the net's input image [px] (default 60)"
    )
    people: int = Field(
        3, ge=0, le=10, description="people lines encoded, nearest first [-] (default 3)"
    )
    people_range: float = Field(
        8.0, gt=0, description="distance scale of the people slots [m] (default 8.0)"
    )
    max_count: int = Field(
        6, ge=1, description="people count scale: count / max_count, clipped to 1 [-] (default 6)"
    )
    speed_max: float = Field(
        1.5, gt=0, description="the ego speed is clipped to [0, speed_max] [m/s] (default 1.5)"
    )
    speed_step: float = Field(
        0.05, gt=0, description="step of the speed thermometer slots [m/s] (default 0.05)"
    )
    speed_slots: int = Field(
        16, ge=0, le=100, description="number of speed thermometer slots [-] (default 16)"
    )
    motion_grid: bool = Field(
        True, description="append the motion x sector closeness grid (default True)"
    )
    tracks: int = Field(
        4, ge=0, le=10, description="tracks encoded, nearest first [-] (default 4; 0: none)"
    )
    speed_scale: float = Field(
        1.5, gt=0, description="velocity scale of the track slots [m/s] (default 1.5)"
    )
    approach_horizon: float = Field(
        10.0, gt=0, description="closest approaches later than this are clipped to it [s]"
    )


TRACK_SLOTS = (
    "present", "x", "y", "vx", "vy", "distance", "cos", "sin", "closing", "t_closest",
    "closest", "closest_y",
)  # fmt: skip


def prompt_size(config: StudentInputConfig) -> int:
    """Length of `prompt_input`'s vector."""
    per_person = 4 + len(SECTORS) + len(MOTIONS)
    grid = len(MOTIONS) * len(SECTORS) if config.motion_grid else 0
    words = 1 + config.speed_slots + len(DIRECTIONS) + 2 + config.people * per_person + grid
    return words + config.tracks * len(TRACK_SLOTS)


def prompt_feature_names(config: StudentInputConfig) -> list[str]:
    """A name per slot of `prompt_input`'s vector, in order."""
    names = ["v"] + [f"v>={(k + 1) * config.speed_step:g}" for k in range(config.speed_slots)]
    names += [f"heading={d}" for d in DIRECTIONS] + ["people_section", "people_count"]
    for i in range(config.people):
        names += [f"p{i}.present", f"p{i}.distance", f"p{i}.x", f"p{i}.y"]
        names += [f"p{i}.sector={s}" for s, _ in SECTORS]
        names += [f"p{i}.motion={m}" for m in MOTIONS]
    if config.motion_grid:
        names += [f"grid.{m}.{s}" for m in MOTIONS for s, _ in SECTORS]
    names += [f"t{i}.{slot}" for i in range(config.tracks) for slot in TRACK_SLOTS]
    return names


def image_input(image: np.ndarray, config: StudentInputConfig) -> np.ndarray:
    """The (3, image_height, image_width) float32 input in [0, 1]: block means of the frame.

    ValueError for anything but an HxWx3 uint8 array at least as large as the input.
    """
    image = np.asarray(image)
    h, w = config.image_height, config.image_width
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise ValueError(
            f"student image: expected an HxWx3 uint8 RGB array, got {image.shape} {image.dtype}"
        )
    rows_in, cols_in = image.shape[:2]
    if rows_in < h or cols_in < w:
        raise ValueError(
            f"student image: {cols_in}x{rows_in} is smaller than the net's input {w}x{h}"
        )
    rows = (np.arange(h + 1) * rows_in) // h  # block edges: floor(i * H / h)
    cols = (np.arange(w + 1) * cols_in) // w
    sums = np.add.reduceat(image.astype(np.float64), rows[:-1], axis=0)
    sums = np.add.reduceat(sums, cols[:-1], axis=1)
    counts = np.diff(rows)[:, None] * np.diff(cols)[None, :]
    means = sums / (255.0 * counts[:, :, None])
    return np.ascontiguousarray(means.transpose(2, 0, 1), dtype=np.float32)


def _people_lines(prompt: str) -> list[str] | None:
    """The lines of the "People around you" section, or None when there is none."""
    lines = prompt.splitlines()
    try:
        start = lines.index(PEOPLE_SECTION) + 1
    except ValueError:
        return None
    section = []
    for line in lines[start:]:
        if not line.startswith("- "):
            break
        section.append(line.strip())
    return section


def robot_frame_tracks(
    people: tuple[TrackedPerson, ...] | None, state: RobotState | None
) -> np.ndarray:
    """(n, 5) x, y, vx, vy, radius of the tracked people (world frame) seen from the robot at
    `state` (x forward, y left) [m, m/s]; (0, 5) without people or without a state."""
    if not people or state is None:
        return np.zeros((0, 5))
    return np.array([(*p.seen_from(state), p.radius) for p in people], dtype=float)


def _track_slots(tracks: np.ndarray | None, v: float, config: StudentInputConfig) -> np.ndarray:
    """The (config.tracks * len(TRACK_SLOTS),) slots of the tracks (n, >= 4), nearest first;
    zeros for None or no track."""
    out = np.zeros((config.tracks, len(TRACK_SLOTS)), dtype=np.float64)
    if tracks is None or np.size(tracks) == 0:
        return out.ravel()
    tracks = np.asarray(tracks, dtype=float)
    distance = np.hypot(tracks[:, 0], tracks[:, 1])
    R, S, T = config.people_range, config.speed_scale, config.approach_horizon
    for k, i in enumerate(np.argsort(distance, kind="stable")[: config.tracks]):
        x, y, vx, vy = (float(value) for value in tracks[i, :4])
        d = float(distance[i])
        rx, ry = vx - v, vy  # the person's motion relative to a robot driving straight at v
        rr = rx * rx + ry * ry
        t = min(max(-(x * rx + y * ry) / rr, 0.0), T) if rr > 1e-12 else 0.0
        cx, cy = x + rx * t, y + ry * t
        out[k] = (
            1.0, x / R, y / R, vx / S, vy / S, d / R,
            x / d if d > 0 else 1.0, y / d if d > 0 else 0.0,
            -(x * rx + y * ry) / d / S if d > 0 else 0.0, t / T,
            min(math.hypot(cx, cy) / R, 1.0), min(max(cy / R, -1.0), 1.0),
        )  # fmt: skip
    return np.clip(out, -10.0, 10.0).ravel()


def prompt_input(
    prompt: str, config: StudentInputConfig, tracks: np.ndarray | None = None
) -> np.ndarray:
    """The (prompt_size(config),) float32 vector of the prompt and the tracks (n, 5) in the
    robot frame (`robot_frame_tracks`; None: none), see the module docstring."""
    out = np.zeros(prompt_size(config), dtype=np.float32)
    match = _SPEED.search(prompt)
    v = min(max(float(match.group(1)), 0.0), config.speed_max) if match else 0.0
    out[0] = v
    if config.tracks:
        out[len(out) - config.tracks * len(TRACK_SLOTS) :] = _track_slots(tracks, v, config)
    for k in range(config.speed_slots):
        # thermometer: slot k is 1 from v = (k + 1) * step on (a tiny margin for rounding:
        # the prompt prints v with 2 decimals, 0.15 must reach the 0.15 slot)
        out[1 + k] = float(v >= (k + 1) * config.speed_step - 1e-6)
    i = 1 + config.speed_slots
    heading = _HEADING.search(prompt)
    if heading and heading.group(1) in DIRECTIONS:
        out[i + DIRECTIONS.index(heading.group(1))] = 1.0  # type: ignore[arg-type]
    i += len(DIRECTIONS)
    lines = _people_lines(prompt)
    if lines is None:
        return out
    out[i] = 1.0
    count = 0
    people: list[tuple[float, str, str]] = []
    for line in lines:
        if m := _COUNT.match(line):
            count = int(m.group(1))
        elif m := _PERSON.match(line):
            people.append((float(m.group(1)), m.group(2), m.group(3)))
    out[i + 1] = min(count / config.max_count, 1.0)
    i += 2
    sectors = [s for s, _ in SECTORS]
    per_person = 4 + len(SECTORS) + len(MOTIONS)
    for k, (distance, where, how) in enumerate(people[: config.people]):
        j = i + k * per_person
        out[j] = 1.0
        out[j + 1] = distance / config.people_range
        if where in sectors:
            bearing = math.radians(SECTORS[sectors.index(where)][1])
            out[j + 2] = distance * math.cos(bearing) / config.people_range
            out[j + 3] = distance * math.sin(bearing) / config.people_range
            out[j + 4 + sectors.index(where)] = 1.0
        if how in MOTIONS:
            out[j + 4 + len(SECTORS) + MOTIONS.index(how)] = 1.0
    if config.motion_grid:
        grid = i + config.people * per_person
        for distance, where, how in people:
            if where in sectors and how in MOTIONS:
                k = grid + MOTIONS.index(how) * len(SECTORS) + sectors.index(where)
                out[k] = max(out[k], 1.0 - distance / config.people_range)  # >= 0: out starts at 0
    return out
