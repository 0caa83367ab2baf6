"""The student net in PyTorch (for training): frame + prompt vector -> direction and speed logits.

Architecture (`distill.weights.StudentNetConfig`): convolutions with ReLU on the (3, h, w)
frame, flattened as they are (no global pooling: where a person or a door is, left or right,
is what the answer depends on), concatenated with the prompt vector
(`distill.features.prompt_input`), one hidden ReLU layer, two linear heads (3 direction and
4 speed logits). `distill.weights.StudentInference` is the same net in numpy.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from vlm_social_nav.distill.features import DIRECTIONS, SPEEDS
from vlm_social_nav.distill.weights import StudentNetConfig

__all__ = ["StudentNet", "arrays_of", "net_from_arrays"]


class StudentNet(nn.Module):
    def __init__(self, config: StudentNetConfig, dropout: float = 0.0):
        super().__init__()
        self.config = config
        convs: list[nn.Module] = []
        channels = 3
        for layer in config.convs:
            convs.append(
                nn.Conv2d(channels, layer.channels, layer.kernel, layer.stride, layer.kernel // 2)
            )
            channels = layer.channels
        self.convs = nn.ModuleList(convs)
        self.dropout = nn.Dropout(dropout)
        self.fc = nn.Linear(config.joint_size(), config.hidden)
        self.direction = nn.Linear(config.hidden, len(DIRECTIONS))
        self.speed = nn.Linear(config.hidden, len(SPEEDS))

    def forward(
        self, images: torch.Tensor, prompts: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """(B, 3, h, w), (B, F) -> direction logits (B, 3), speed logits (B, 4)."""
        h = images
        for conv in self.convs:
            h = torch.relu(conv(h))
        joint = torch.cat([h.flatten(1), prompts], dim=1)
        hidden = self.dropout(torch.relu(self.fc(self.dropout(joint))))
        return self.direction(hidden), self.speed(hidden)


def arrays_of(net: StudentNet) -> dict[str, np.ndarray]:
    """The weights file's arrays (distill.weights names) of `net`."""
    arrays: dict[str, np.ndarray] = {}
    for i, conv in enumerate(net.convs):
        arrays[f"conv{i}.weight"] = conv.weight.detach().numpy().copy()
        arrays[f"conv{i}.bias"] = conv.bias.detach().numpy().copy()
    for name in ("fc", "direction", "speed"):
        layer = getattr(net, name)
        arrays[f"{name}.weight"] = layer.weight.detach().numpy().copy()
        arrays[f"{name}.bias"] = layer.bias.detach().numpy().copy()
    return arrays


def net_from_arrays(config: StudentNetConfig, arrays: dict[str, np.ndarray]) -> StudentNet:
    """A StudentNet holding `arrays` (the inverse of `arrays_of`)."""
    net = StudentNet(config)
    with torch.no_grad():
        for i, conv in enumerate(net.convs):
            conv.weight.copy_(torch.from_numpy(np.asarray(arrays[f"conv{i}.weight"])))
            conv.bias.copy_(torch.from_numpy(np.asarray(arrays[f"conv{i}.bias"])))
        for name in ("fc", "direction", "speed"):
            layer = getattr(net, name)
            layer.weight.copy_(torch.from_numpy(np.asarray(arrays[f"{name}.weight"])))
            layer.bias.copy_(torch.from_numpy(np.asarray(arrays[f"{name}.bias"])))
    net.eval()
    return net
