"""The BC network: a small PyTorch MLP, features -> (v, w), and its weights file.

Output: tanh-squashed and scaled to the robot's limits, so a prediction is always a command
the robot can execute (v in [min_speed, max_speed], |w| <= max_yaw_rate).

Weights files: `.pt` (torch) or `.npz` (numpy, readable without torch); see bc/weights.py.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from torch import nn

from vlm_social_nav.bc.config import BCModelConfig
from vlm_social_nav.bc.weights import FORMAT, read_torch_payload, save_npz
from vlm_social_nav.io import atomic_path

__all__ = ["BCModelConfig", "BCNet", "load_model", "save_model"]


class BCNet(nn.Module):
    def __init__(self, config: BCModelConfig):
        super().__init__()
        self.config = config
        layers: list[nn.Module] = []
        width = config.features.size
        for h in config.hidden:
            layers += [nn.Linear(width, h), nn.ReLU()]
            width = h
        layers.append(nn.Linear(width, 2))
        self.mlp = nn.Sequential(*layers)
        lo, hi = config.min_speed, config.max_speed
        self.register_buffer("v_mid", torch.tensor((hi + lo) / 2))
        self.register_buffer("v_half", torch.tensor((hi - lo) / 2))
        self.register_buffer("w_max", torch.tensor(config.max_yaw_rate))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, features) -> (B, 2) [v m/s, w rad/s]."""
        y = torch.tanh(self.mlp(x))
        return torch.stack([self.v_mid + self.v_half * y[:, 0], self.w_max * y[:, 1]], dim=1)


def save_model(net: BCNet, path: str | Path, meta: dict[str, Any] | None = None) -> None:
    """Write the weights file atomically (temp file, then rename); `.npz` for the numpy form."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix == ".npz":
        state = {k: v.detach().numpy() for k, v in net.state_dict().items()}
        save_npz(path, net.config.model_dump(mode="json"), state, meta or {})
        return
    payload = {
        "format": FORMAT,
        "config": net.config.model_dump(mode="json"),
        "state_dict": net.state_dict(),
        "meta": meta or {},
    }
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)


def load_model(path: str | Path) -> tuple[BCNet, dict[str, Any]]:
    """Load a weights file written by `save_model`; ValueError names a bad or missing file."""
    payload = read_torch_payload(path)
    net = BCNet(BCModelConfig(**payload["config"]))
    net.load_state_dict(payload["state_dict"])
    net.eval()
    return net, dict(payload.get("meta", {}))
