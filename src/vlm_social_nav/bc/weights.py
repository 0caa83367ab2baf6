"""BC weights files and torch-free inference.

Two formats hold the same content (format tag, model config, layer weights, training meta):

- `.pt`  : `torch.save` of {"format", "config", "state_dict", "meta"} (read with torch,
           `weights_only=True`);
- `.npz` : `numpy.savez` of the layer arrays plus the config and meta as JSON; reading it
           needs no torch, which is how the shipped default model runs in a core install.

`MLPInference` evaluates the network with numpy (Linear/ReLU layers, tanh-squashed outputs
scaled to the robot's limits), so running the `bc` policy never needs torch.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from vlm_social_nav.io import atomic_path

FORMAT = "vsn-bc-1"


class MLPInference:
    """features (B, F) -> (B, 2) [v m/s, w rad/s], with numpy only."""

    def __init__(self, config: dict[str, Any], layers: list[tuple[np.ndarray, np.ndarray]]):
        from vlm_social_nav.bc.config import BCModelConfig

        self.config = BCModelConfig(**config)
        self.layers = [(np.asarray(w, np.float32), np.asarray(b, np.float32)) for w, b in layers]
        lo, hi = self.config.min_speed, self.config.max_speed
        self.v_mid, self.v_half, self.w_max = (hi + lo) / 2, (hi - lo) / 2, self.config.max_yaw_rate

    def __call__(self, x: np.ndarray) -> np.ndarray:
        h = np.asarray(x, np.float32).reshape(-1, self.layers[0][0].shape[1])
        for i, (w, b) in enumerate(self.layers):
            h = h @ w.T + b
            if i < len(self.layers) - 1:
                h = np.maximum(h, 0.0)
        y = np.tanh(h)
        return np.stack([self.v_mid + self.v_half * y[:, 0], self.w_max * y[:, 1]], axis=1)


def _layers_from_state(state: dict[str, Any]) -> list[tuple[np.ndarray, np.ndarray]]:
    keys = sorted(
        {k.rsplit(".", 1)[0] for k in state if k.startswith("mlp.")},
        key=lambda k: int(k.split(".")[1]),
    )
    return [(np.asarray(state[f"{k}.weight"]), np.asarray(state[f"{k}.bias"])) for k in keys]


def save_npz(
    path: Path, config: dict[str, Any], state: dict[str, np.ndarray], meta: dict[str, Any]
) -> None:
    """Write the .npz form atomically."""
    arrays = {k: np.asarray(v) for k, v in state.items() if k.startswith("mlp.")}
    with atomic_path(path) as tmp:
        np.savez(
            tmp,
            __format__=np.array(FORMAT),
            __config__=np.array(json.dumps(config)),
            __meta__=np.array(json.dumps(meta)),
            **arrays,
        )


def _require_file(path: Path) -> None:
    if not path.is_file():
        raise ValueError(f"BC weights {path} do not exist (train some with `vsn bc train`)")


def read_torch_payload(path: str | Path) -> dict[str, Any]:
    """The dict a `.pt` weights file holds (format, config, state_dict, meta), checked."""
    path = Path(path)
    _require_file(path)
    try:
        import torch

        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise ValueError(f"BC weights {path} cannot be read: {exc}") from exc
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise ValueError(f"BC weights {path}: not a {FORMAT} file (missing 'format' field)")
    return payload


def load_weights(path: str | Path) -> tuple[MLPInference, dict[str, Any]]:
    """Read a .npz (numpy) or .pt (torch) weights file; ValueError names a bad or missing one."""
    path = Path(path)
    _require_file(path)
    if path.suffix == ".npz":
        try:
            with np.load(path, allow_pickle=False) as data:
                if str(data["__format__"]) != FORMAT:
                    raise ValueError("wrong format tag")
                config = json.loads(str(data["__config__"]))
                meta = json.loads(str(data["__meta__"]))
                state = {k: data[k] for k in data.files if not k.startswith("__")}
        except Exception as exc:
            raise ValueError(f"BC weights {path} cannot be read: {exc}") from exc
    else:
        payload = read_torch_payload(path)
        config, meta = payload["config"], dict(payload.get("meta", {}))
        state = {k: v.numpy() for k, v in payload["state_dict"].items()}
    return MLPInference(config, _layers_from_state(state)), meta
