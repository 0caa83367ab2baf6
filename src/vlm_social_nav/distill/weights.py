"""The student's weights file and its torch-free inference.

File format (`FORMAT` = "vsn-student-1"): a `numpy.savez` archive (whatever the file's suffix,
`.npz` or `.pt`: the content is always this; `numpy.load` reads it without torch) holding

    __format__   the string "vsn-student-1"
    __config__   StudentNetConfig as JSON (the input sizes and the layers)
    __meta__     JSON: the training report (`distill.train.train`), free-form
    conv{i}.weight (O, C, k, k), conv{i}.bias (O,)   the image convolutions
    fc.weight (H, D), fc.bias (H,)                   the joint layer (image features + prompt)
    direction.weight (3, H), direction.bias (3,)     the heads
    speed.weight (4, H), speed.bias (4,)

`StudentInference` evaluates the net with numpy (convolutions as an im2col matrix product), the
same arithmetic as `distill.model.StudentNet` (PyTorch, for training); a test checks both
give the same logits. So the `student` backend runs in a core install, without torch.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ConfigDict, Field, ValidationError

from vlm_social_nav.distill.features import (
    DIRECTIONS,
    SPEEDS,
    StudentInputConfig,
    image_input,
    prompt_input,
    prompt_size,
)
from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.io import InputError, atomic_path

FORMAT = "vsn-student-1"


class ConvLayer(FiniteModel):
    """One convolution of the image branch (zero padding kernel // 2, then ReLU)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    channels: int = Field(description="output channels [-]", ge=1, le=256)
    kernel: int = Field(3, description="kernel size [px] (odd; default 3)", ge=1, le=11)
    stride: int = Field(2, description="stride [px] (default 2)", ge=1, le=4)


def _default_convs() -> list[ConvLayer]:
    return [
        ConvLayer(channels=8, kernel=5, stride=4),
        ConvLayer(channels=8, kernel=3, stride=2),
        ConvLayer(channels=8, kernel=3, stride=2),
    ]


class StudentNetConfig(FiniteModel):
    """The student's architecture: convolutions on the frame, flattened (the spatial layout
    kept: left / right matters), concatenated with the prompt vector, one hidden layer, two
    heads (direction: 3 logits, speed: 4 logits, in DIRECTIONS / SPEEDS order)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    inputs: StudentInputConfig = Field(
        default_factory=StudentInputConfig, description="input sizes (distill.features)"
    )
    convs: list[ConvLayer] = Field(
        default_factory=_default_convs,
        min_length=1,
        description="the image convolutions, in order (default 8x5/4, 8x3/2, 8x3/2: an 80x60 "
        "input -> 8x4x5)",
    )
    hidden: int = Field(64, ge=1, le=1024, description="units of the joint layer [-] (default 64)")

    def conv_shapes(self) -> list[tuple[int, int, int]]:
        """(channels, height, width) after each convolution."""
        c, h, w = 3, self.inputs.image_height, self.inputs.image_width
        shapes = []
        for layer in self.convs:
            pad = layer.kernel // 2
            h = (h + 2 * pad - layer.kernel) // layer.stride + 1
            w = (w + 2 * pad - layer.kernel) // layer.stride + 1
            c = layer.channels
            shapes.append((c, h, w))
        return shapes

    def joint_size(self) -> int:
        """Length of the vector into the joint layer: image features + prompt features."""
        c, h, w = self.conv_shapes()[-1]
        return c * h * w + prompt_size(self.inputs)

    def weight_shapes(self) -> dict[str, tuple[int, ...]]:
        """Name -> shape of every array of the weights file."""
        shapes: dict[str, tuple[int, ...]] = {}
        c = 3
        for i, layer in enumerate(self.convs):
            shapes[f"conv{i}.weight"] = (layer.channels, c, layer.kernel, layer.kernel)
            shapes[f"conv{i}.bias"] = (layer.channels,)
            c = layer.channels
        shapes["fc.weight"] = (self.hidden, self.joint_size())
        shapes["fc.bias"] = (self.hidden,)
        shapes["direction.weight"] = (len(DIRECTIONS), self.hidden)
        shapes["direction.bias"] = (len(DIRECTIONS),)
        shapes["speed.weight"] = (len(SPEEDS), self.hidden)
        shapes["speed.bias"] = (len(SPEEDS),)
        return shapes


def conv2d(x: np.ndarray, weight: np.ndarray, bias: np.ndarray, stride: int) -> np.ndarray:
    """(B, C, H, W) -> (B, O, H', W'): zero padding kernel // 2, as torch.nn.Conv2d."""
    k = weight.shape[2]
    pad = k // 2
    xp = np.pad(x, ((0, 0), (0, 0), (pad, pad), (pad, pad)))
    windows = np.lib.stride_tricks.sliding_window_view(xp, (k, k), axis=(2, 3))
    windows = windows[:, :, ::stride, ::stride]  # (B, C, H', W', k, k)
    B, C, Ho, Wo = windows.shape[:4]
    cols = windows.transpose(0, 2, 3, 1, 4, 5).reshape(B * Ho * Wo, C * k * k)
    out = cols @ weight.reshape(weight.shape[0], -1).T + bias  # (B*H'*W', O)
    return out.reshape(B, Ho, Wo, -1).transpose(0, 3, 1, 2)


class StudentInference:
    """(frame, prompt) -> (direction, speed) with numpy only; `logits` for batches."""

    def __init__(self, config: StudentNetConfig, arrays: dict[str, np.ndarray]):
        self.config = config
        self.arrays = {k: np.asarray(v, np.float32) for k, v in arrays.items()}

    def logits(self, images: np.ndarray, prompts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(B, 3, h, w) image inputs and (B, F) prompt vectors -> (B, 3), (B, 4) logits."""
        a = self.arrays
        h = np.asarray(images, np.float32)
        for i, layer in enumerate(self.config.convs):
            h = conv2d(h, a[f"conv{i}.weight"], a[f"conv{i}.bias"], layer.stride)
            h = np.maximum(h, 0.0)
        joint = np.concatenate([h.reshape(len(h), -1), np.asarray(prompts, np.float32)], axis=1)
        hidden = np.maximum(joint @ a["fc.weight"].T + a["fc.bias"], 0.0)
        direction = hidden @ a["direction.weight"].T + a["direction.bias"]
        speed = hidden @ a["speed.weight"].T + a["speed.bias"]
        return direction, speed

    def __call__(
        self, image: np.ndarray, prompt: str, tracks: np.ndarray | None = None
    ) -> tuple[str, str]:
        """The behaviour for one HxWx3 uint8 frame, its prompt and the tracks (n, 5) in the
        robot frame (`features.robot_frame_tracks`; None: none)."""
        x = image_input(image, self.config.inputs)[None]
        p = prompt_input(prompt, self.config.inputs, tracks)[None]
        direction, speed = self.logits(x, p)
        return DIRECTIONS[int(np.argmax(direction[0]))], SPEEDS[int(np.argmax(speed[0]))]


def save_student(
    path: str | Path, config: StudentNetConfig, arrays: dict[str, np.ndarray], meta: dict[str, Any]
) -> None:
    """Write the weights file atomically (any suffix: the content is the npz format)."""
    check_arrays(Path(path), config, arrays)
    with atomic_path(path) as tmp, open(tmp, "wb") as f:  # a file object: savez adds no suffix
        np.savez(
            f,
            __format__=np.array(FORMAT),
            __config__=np.array(config.model_dump_json()),
            __meta__=np.array(json.dumps(meta)),
            **{k: np.asarray(v, np.float32) for k, v in arrays.items()},
        )


def check_arrays(path: Path, config: StudentNetConfig, arrays: dict[str, np.ndarray]) -> None:
    """InputError naming `path` when the arrays are not exactly those of `config`'s net."""
    want = config.weight_shapes()
    missing = sorted(set(want) - set(arrays))
    extra = sorted(set(arrays) - set(want))
    if missing or extra:
        raise InputError(
            f"student weights {path}: another architecture (missing {missing}, unexpected {extra})"
        )
    for name, shape in want.items():
        got = tuple(np.shape(arrays[name]))
        if got != shape:
            raise InputError(
                f"student weights {path}: another architecture ({name} has shape {got}, "
                f"the config says {shape})"
            )
        if not np.all(np.isfinite(arrays[name])):
            raise InputError(f"student weights {path}: {name} holds NaN or inf")


def read_student(path: str | Path) -> tuple[StudentNetConfig, dict[str, np.ndarray], dict]:
    """The config, arrays and meta of a weights file; InputError (one line, naming the file)
    for a missing, corrupt or foreign file or one whose arrays do not fit its config."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"student weights {path} do not exist")
    try:
        with np.load(path, allow_pickle=False) as data:
            files = set(data.files)
            if "__format__" not in files:
                raise InputError(f"student weights {path}: not a {FORMAT} file (no format tag)")
            tag = str(data["__format__"])
            if tag != FORMAT:
                raise InputError(f"student weights {path}: format {tag!r}, expected {FORMAT!r}")
            config_json = str(data["__config__"])
            meta = json.loads(str(data["__meta__"]))
            arrays = {k: np.asarray(data[k]) for k in files if not k.startswith("__")}
    except InputError:
        raise
    except Exception as exc:
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise InputError(f"student weights {path} cannot be read: {reason}") from None
    try:
        config_data = json.loads(config_json)
    except json.JSONDecodeError:
        raise InputError(f"student weights {path}: its config is not JSON") from None
    try:
        config = StudentNetConfig.model_validate(_with_old_defaults(config_data))
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(p) for p in first["loc"])
        raise InputError(
            f"student weights {path}: bad config field {where!r}: {first['msg']}"
        ) from None
    check_arrays(path, config, arrays)
    return config, arrays, meta


def _with_old_defaults(config: Any) -> Any:
    """A config JSON of a file written before an input existed, with that input off: files
    from before the track slots (`StudentInputConfig.tracks`) have none."""
    inputs = config.get("inputs") if isinstance(config, dict) else None
    if isinstance(inputs, dict) and "tracks" not in inputs:
        config = {**config, "inputs": {**inputs, "tracks": 0}}
    return config


def load_student(path: str | Path) -> StudentInference:
    """The numpy inference of a weights file (see `read_student` for the errors)."""
    config, arrays, _ = read_student(path)
    return StudentInference(config, arrays)
