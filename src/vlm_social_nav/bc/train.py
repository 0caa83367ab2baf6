"""Train the BC MLP on demonstration bags (`vsn bc train`)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from pydantic import ConfigDict, Field

from vlm_social_nav.bc.dataset import DatasetConfig, load_dataset
from vlm_social_nav.bc.model import BCModelConfig, BCNet, save_model
from vlm_social_nav.data.bags import TopicMap
from vlm_social_nav.finite import FiniteModel


class TrainConfig(FiniteModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    epochs: int = Field(40, ge=1, description="passes over the data")
    batch_size: int = Field(256, ge=1, description="samples per step")
    lr: float = Field(2e-3, gt=0, description="Adam learning rate")
    weight_decay: float = Field(1e-5, ge=0, description="Adam weight decay")
    val_fraction: float = Field(0.1, ge=0, lt=1, description="held-out share of samples")
    seed: int = Field(0, description="seeds the split, the initial weights and the batches")


def train_bc(
    bags: Sequence[str | Path],
    out: str | Path,
    model: BCModelConfig | None = None,
    train: TrainConfig | None = None,
    topics: TopicMap | None = None,
    dataset: DatasetConfig | None = None,
    progress: Callable[[int, float, float], None] | None = None,
) -> dict[str, Any]:
    """Fit the MLP (MSE on v / max_speed and w / max_yaw_rate) and write `out`.

    Returns the training summary that is also stored in the weights' meta.
    """
    model = model or BCModelConfig()
    train = train or TrainConfig()
    X, Y = load_dataset(bags, topics, model.features, dataset)
    rng = np.random.default_rng(train.seed)
    order = rng.permutation(len(X))
    n_val = int(len(X) * train.val_fraction)
    val, fit = order[:n_val], order[n_val:]
    torch.manual_seed(train.seed)
    net = BCNet(model)
    opt = torch.optim.Adam(net.parameters(), lr=train.lr, weight_decay=train.weight_decay)
    scale = torch.tensor([model.max_speed, model.max_yaw_rate])
    Xt, Yt = torch.from_numpy(X), torch.from_numpy(Y)

    def loss_of(idx: np.ndarray) -> torch.Tensor:
        pred = net(Xt[idx])
        return torch.mean(((pred - Yt[idx]) / scale) ** 2)

    history = []
    for epoch in range(train.epochs):
        net.train()
        perm = fit[rng.permutation(len(fit))]
        total = 0.0
        for start in range(0, len(perm), train.batch_size):
            idx = perm[start : start + train.batch_size]
            opt.zero_grad()
            loss = loss_of(idx)
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(idx)
        net.eval()
        with torch.no_grad():
            val_loss = float(loss_of(val)) if len(val) else float("nan")
        fit_loss = total / max(len(fit), 1)
        history.append((fit_loss, val_loss))
        if progress is not None:
            progress(epoch, fit_loss, val_loss)
    summary = {
        "samples": len(X),
        "bags": [Path(b).name for b in bags],
        "train_loss": history[-1][0],
        "val_loss": history[-1][1],
        "train": train.model_dump(),
        "dataset": (dataset or DatasetConfig()).model_dump(),
        "topics": (topics or TopicMap()).model_dump(),
    }
    save_model(net, out, meta=summary)
    return summary
