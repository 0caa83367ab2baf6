"""Train the student on a distillation dataset (`vsn distill train DIR [DIR...] --out FILE`).

Several dataset folders train as one (`make student` collects two in parallel); an episode is
named by its folder too, so two folders never share one. The dataset (`distill.dataset`:
DIR/manifest.jsonl + the frames) is split by episode group, never frames of one episode on
both sides: the episodes of `TrainConfig.val_scenarios` are
held out whole (unseen scenarios), and `val_fraction` of the other episodes (a seeded draw:
unseen seeds of the training scenarios). The net (`distill.model.StudentNet`) is fitted with
Adam on the sum of two cross-entropies (direction, speed), each class weighted by
(N / (K * n_class)) ** class_weight_power (1: fully class-balanced), cosine learning rate.

Deterministic for a seed: numpy Generator and torch.manual_seed from `seed`, deterministic
torch algorithms, `threads` torch threads (the same seed and threads give the same weights).

The output is always the npz weights format (`distill.weights`, whatever the suffix: `.npz`
or `.pt`), written atomically; an existing file is refused unless `overwrite`. The returned
report (also stored in the file's meta) holds the counts, and agreement (direction and speed
both equal), direction-only and speed-only agreement, the confusion per head, per class and
per (direction, speed) pair, on the training set, all validation samples, the held-out
scenarios, the held-out seeds, and per validation scenario.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from pydantic import ConfigDict, Field

from vlm_social_nav.distill.features import DIRECTIONS, SPEEDS, image_input, prompt_input
from vlm_social_nav.distill.model import StudentNet, arrays_of
from vlm_social_nav.distill.weights import StudentNetConfig, save_student
from vlm_social_nav.finite import FiniteModel


class TrainConfig(FiniteModel):
    """How the student is trained (see the module docstring)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    epochs: int = Field(40, ge=1, le=10_000, description="passes over the training set [-] (40)")
    seed: int = Field(0, description="seeds the split, the initial weights, the batches (0)")
    batch_size: int = Field(32, ge=1, description="samples per step [-] (32)")
    lr: float = Field(3e-3, gt=0, description="peak Adam learning rate, cosine decay (3e-3)")
    weight_decay: float = Field(1e-3, ge=0, description="AdamW weight decay [-] (1e-3)")
    dropout: float = Field(
        0.1, ge=0, lt=1, description="dropout before and after the joint layer [-] (0.1)"
    )
    val_scenarios: list[str] = Field(
        default_factory=list,
        description="scenarios held out whole for validation (names as in the manifest) ([])",
    )
    val_fraction: float = Field(
        0.15,
        ge=0,
        lt=1,
        description="share of the other episodes held out (unseen seeds), a seeded draw [-] (0.15)",
    )
    class_weight_power: float = Field(
        0.5,
        ge=0,
        le=2,
        description="class weight (N / (K * n_class)) ** power: 1 fully class-balanced, 0 "
        "none [-] (0.5: half-way, rare classes count more without swamping the common ones)",
    )
    shift_px: int = Field(
        2,
        ge=0,
        le=8,
        description="training augmentation: random shift of the input image by up to this "
        "many pixels, edges repeated [px of the net's input] (2)",
    )
    frame_dropout: float = Field(
        0.0,
        ge=0,
        lt=1,
        description="training augmentation: the share of each batch whose frame is blanked "
        "(all zeros), a seeded draw, so that the net also learns to answer from the prompt "
        "and the tracks and cannot lean on the look of the training scenes alone [-] (0.0)",
    )
    threads: int = Field(2, ge=1, le=64, description="torch threads [-] (2)")
    net: StudentNetConfig = Field(
        default_factory=StudentNetConfig, description="the architecture (distill.weights)"
    )


def split_episodes(
    scenarios: Sequence[str], episodes: Sequence[str], config: TrainConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Indices (train, val) of the samples whose scenario / episode group are given.

    Val: every sample of a `val_scenarios` scenario, and the samples of a seeded draw of
    round(val_fraction * n) of the other n episode groups. An episode is never on both sides.
    ValueError for a val scenario the dataset does not hold.
    """
    known = set(scenarios)
    unknown = [s for s in config.val_scenarios if s not in known]
    if unknown:
        raise ValueError(f"val_scenarios {unknown}: not in the dataset (it has {sorted(known)})")
    held = set(config.val_scenarios)
    others = sorted({e for s, e in zip(scenarios, episodes, strict=True) if s not in held})
    rng = np.random.default_rng(config.seed)
    n_val = round(config.val_fraction * len(others))
    val_episodes = {others[i] for i in rng.permutation(len(others))[:n_val]}
    is_val = np.array(
        [s in held or e in val_episodes for s, e in zip(scenarios, episodes, strict=True)],
        dtype=bool,
    )
    return np.flatnonzero(~is_val), np.flatnonzero(is_val)


def class_weights(labels: np.ndarray, n_classes: int, power: float) -> np.ndarray:
    """(N / (K * n_c)) ** power per class c (1 for a class with no sample)."""
    counts = np.bincount(labels, minlength=n_classes).astype(np.float64)
    present = counts > 0
    weights = np.ones(n_classes)
    weights[present] = (len(labels) / (present.sum() * counts[present])) ** power
    return weights.astype(np.float32)


def agreement_report(
    true_dir: np.ndarray, true_speed: np.ndarray, pred_dir: np.ndarray, pred_speed: np.ndarray
) -> dict[str, Any]:
    """Agreement (both heads equal), each head alone, confusions and per-class numbers of
    label indices (DIRECTIONS / SPEEDS order)."""
    n = len(true_dir)
    ok_dir, ok_speed = true_dir == pred_dir, true_speed == pred_speed
    both = ok_dir & ok_speed

    def rate(mask: np.ndarray) -> float | None:
        return float(mask.mean()) if len(mask) else None

    def confusion(true: np.ndarray, pred: np.ndarray, names: Sequence[str]) -> dict:
        return {
            a: {b: int(np.sum((true == i) & (pred == j))) for j, b in enumerate(names)}
            for i, a in enumerate(names)
        }

    def per_class(true: np.ndarray, ok: np.ndarray, names: Sequence[str]) -> dict:
        return {
            name: {"n": int(np.sum(true == i)), "recall": rate(ok[true == i])}
            for i, name in enumerate(names)
        }

    pairs = {}
    for i, d in enumerate(DIRECTIONS):
        for j, s in enumerate(SPEEDS):
            mask = (true_dir == i) & (true_speed == j)
            if mask.any():
                pairs[f"{d} / {s}"] = {"n": int(mask.sum()), "agreement": rate(both[mask])}
    return {
        "n": n,
        "agreement": rate(both),
        "direction": rate(ok_dir),
        "speed": rate(ok_speed),
        "confusion": {
            "direction": confusion(true_dir, pred_dir, DIRECTIONS),
            "speed": confusion(true_speed, pred_speed, SPEEDS),
        },
        "per_class": {
            "direction": per_class(true_dir, ok_dir, DIRECTIONS),
            "speed": per_class(true_speed, ok_speed, SPEEDS),
            "pair": pairs,
        },
    }


def _shifted(images: torch.Tensor, rng: np.random.Generator, shift: int) -> torch.Tensor:
    """Each image moved by a random (dy, dx) in [-shift, shift], edge pixels repeated."""
    if shift == 0:
        return images
    padded = torch.nn.functional.pad(images, (shift, shift, shift, shift), mode="replicate")
    h, w = images.shape[2], images.shape[3]
    offsets = rng.integers(0, 2 * shift + 1, size=(len(images), 2))
    return torch.stack(
        [padded[i, :, dy : dy + h, dx : dx + w] for i, (dy, dx) in enumerate(offsets)]
    )


def train(
    dataset_dir: str | Path | Sequence[str | Path],
    out_path: str | Path,
    config: TrainConfig | None = None,
    overwrite: bool = False,
    progress: Callable[[str], None] | None = None,
    val_dirs: Sequence[str | Path] = (),
) -> dict[str, Any]:
    """Fit the student on the labelled samples of one dataset folder or several and write
    `out_path`; the report (see the module docstring). The folders `val_dirs` only validate:
    their scenarios join `config.val_scenarios` (held out whole, wherever they occur).
    ValueError (one line naming out_path) when it exists and not `overwrite`; the dataset's
    InputErrors pass through."""
    from vlm_social_nav.distill.dataset import load_image, read_manifest

    config = config or TrainConfig()
    out_path = Path(out_path)
    if out_path.exists() and not overwrite:
        raise ValueError(f"{out_path} exists: not overwritten (pass overwrite / --force)")
    say = progress or (lambda line: None)
    started = time.perf_counter()
    dirs = [dataset_dir] if isinstance(dataset_dir, str | Path) else list(dataset_dir)
    first_val = len(dirs)  # folders from here on only validate
    dirs += list(val_dirs)
    named = ", ".join(str(d) for d in dirs)
    folders = [(i, d, s) for i, d in enumerate(dirs) for s in read_manifest(d) if s.labelled]
    if val_dirs:
        only_val = {s.scenario for i, _, s in folders if i >= first_val}
        held_out = sorted(set(config.val_scenarios) | only_val)
        config = config.model_copy(update={"val_scenarios": held_out})
    samples = [s for _, _, s in folders]
    if not samples:
        raise ValueError(f"dataset {named}: no labelled samples to train on")
    inputs = config.net.inputs
    images = np.stack([image_input(load_image(d, s), inputs) for _, d, s in folders])
    prompts = np.stack([prompt_input(s.prompt, inputs, s.track_array()) for s in samples])
    y_dir = np.array([DIRECTIONS.index(s.direction) for s in samples])  # type: ignore[arg-type]
    y_speed = np.array([SPEEDS.index(s.speed) for s in samples])  # type: ignore[arg-type]
    scenarios = [s.scenario for s in samples]
    episodes = [f"{i}/{s.episode}" for i, _, s in folders]  # one episode, one folder
    fit, val = split_episodes(scenarios, episodes, config)
    if len(fit) == 0:
        raise ValueError(f"dataset {named}: no training samples left after the split")
    say(f"{len(samples)} labelled samples: {len(fit)} train, {len(val)} val")

    old_threads, old_deterministic = (
        torch.get_num_threads(),
        torch.are_deterministic_algorithms_enabled(),
    )
    torch.set_num_threads(config.threads)
    torch.use_deterministic_algorithms(True)
    try:
        net = _fit(images, prompts, y_dir, y_speed, fit, config, say)
    finally:
        torch.set_num_threads(old_threads)
        torch.use_deterministic_algorithms(old_deterministic)

    pred_dir, pred_speed = _predict(net, images, prompts)

    def report_of(idx: np.ndarray) -> dict[str, Any]:
        return agreement_report(y_dir[idx], y_speed[idx], pred_dir[idx], pred_speed[idx])

    held = set(config.val_scenarios)
    val_scen = np.array([i for i in val if scenarios[i] in held], dtype=int)
    val_seeds = np.array([i for i in val if scenarios[i] not in held], dtype=int)
    report: dict[str, Any] = {
        "dataset": named,
        "samples": {"labelled": len(samples), "train": len(fit), "val": len(val)},
        "episodes": {
            "train": len({episodes[i] for i in fit}),
            "val": len({episodes[i] for i in val}),
        },
        "val_scenarios": sorted(held),
        "train": report_of(fit),
        "val": report_of(val),
        "val_held_out_scenarios": report_of(val_scen),
        "val_held_out_seeds": report_of(val_seeds),
        "per_val_scenario": {  # the headline numbers only: hundreds of generated scenes
            name: _headline(report_of(np.array([i for i in val if scenarios[i] == name], int)))
            for name in sorted({scenarios[i] for i in val})
        },
        "train_time_s": round(time.perf_counter() - started, 1),
        "config": config.model_dump(mode="json"),
    }
    save_student(out_path, config.net, arrays_of(net), report)
    say(_summary(report))
    return report


def _headline(report: dict[str, Any]) -> dict[str, Any]:
    """n, agreement, direction and speed of an `agreement_report` (no confusion, no classes)."""
    return {key: report[key] for key in ("n", "agreement", "direction", "speed")}


def _fit(
    images: np.ndarray,
    prompts: np.ndarray,
    y_dir: np.ndarray,
    y_speed: np.ndarray,
    fit: np.ndarray,
    config: TrainConfig,
    say: Callable[[str], None],
) -> StudentNet:
    rng = np.random.default_rng(config.seed)
    torch.manual_seed(config.seed)
    net = StudentNet(config.net, dropout=config.dropout)
    opt = torch.optim.AdamW(net.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    steps = config.epochs * -(-len(fit) // config.batch_size)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=steps)
    w_dir = torch.from_numpy(class_weights(y_dir[fit], len(DIRECTIONS), config.class_weight_power))
    w_speed = torch.from_numpy(class_weights(y_speed[fit], len(SPEEDS), config.class_weight_power))
    X, P = torch.from_numpy(images), torch.from_numpy(prompts)
    D, S = torch.from_numpy(y_dir), torch.from_numpy(y_speed)
    ce = torch.nn.functional.cross_entropy
    for epoch in range(config.epochs):
        net.train()
        order = fit[rng.permutation(len(fit))]
        total = 0.0
        for start in range(0, len(order), config.batch_size):
            idx = torch.from_numpy(order[start : start + config.batch_size])
            x = _shifted(X[idx], rng, config.shift_px)
            if config.frame_dropout > 0:
                blank = torch.from_numpy(rng.random(len(idx)) < config.frame_dropout)
                x = torch.where(blank[:, None, None, None], torch.zeros_like(x), x)
            logits_dir, logits_speed = net(x, P[idx])
            loss = ce(logits_dir, D[idx], weight=w_dir) + ce(logits_speed, S[idx], weight=w_speed)
            opt.zero_grad()
            loss.backward()
            opt.step()
            schedule.step()
            total += float(loss.detach()) * len(idx)
        say(f"epoch {epoch + 1}/{config.epochs}: loss {total / len(fit):.4f}")
    net.eval()
    return net


def _predict(
    net: StudentNet, images: np.ndarray, prompts: np.ndarray, batch: int = 512
) -> tuple[np.ndarray, np.ndarray]:
    dirs, speeds = [], []
    with torch.no_grad():
        for start in range(0, len(images), batch):
            x = torch.from_numpy(images[start : start + batch])
            p = torch.from_numpy(prompts[start : start + batch])
            logits_dir, logits_speed = net(x, p)
            dirs.append(logits_dir.argmax(1).numpy())
            speeds.append(logits_speed.argmax(1).numpy())
    return np.concatenate(dirs), np.concatenate(speeds)


def _summary(report: dict[str, Any]) -> str:
    def pct(x: float | None) -> str:
        return "-" if x is None else f"{100 * x:.1f}%"

    lines = []
    for key in ("train", "val", "val_held_out_scenarios", "val_held_out_seeds"):
        r = report[key]
        lines.append(
            f"{key}: n={r['n']} agreement {pct(r['agreement'])} "
            f"(direction {pct(r['direction'])}, speed {pct(r['speed'])})"
        )
    for name, r in report["per_val_scenario"].items():
        lines.append(f"  {name}: n={r['n']} agreement {pct(r['agreement'])}")
    for name, r in report["val"]["per_class"]["pair"].items():
        lines.append(f"  val {name}: n={r['n']} agreement {pct(r['agreement'])}")
    return "\n".join(lines)
