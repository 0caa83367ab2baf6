"""Latency and wrong-answer sweep (`vsn sweep`): how vlm_social_nav fares with a slow or
unreliable VLM, through the fault-injecting wrapper (`vlm/faults.py`, spec `faulty:...`).

For each VLM latency L and wrong-answer rate R, every scenario runs `runs` seeds with
`--vlm faulty:INNER?latency_s=L&<rate field>=R&seed=SEED`. In the simulator the latency is
simulated time (nothing sleeps), so the sweep is fast and reproducible. The rate field is the
wrapper's `wrong_rate` (a valid but wrong "Move ..." answer) when it has one, else its
`nonsense_rate` (an unparseable answer, which the advisor drops): the output names which.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from vlm_social_nav.eval import suite
from vlm_social_nav.eval.config import MetricsConfig
from vlm_social_nav.eval.stats import mean_ci
from vlm_social_nav.io import atomic_path, write_text_atomic


class SweepConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    scenarios: tuple[str, ...] = Field(suite.SCENARIOS, description="scenario names or paths")
    latencies: tuple[float, ...] = Field((0.0, 1.0, 2.0, 3.0, 5.0), description="VLM latency [s]")
    wrong_rates: tuple[float, ...] = Field((0.0, 0.1, 0.3), description="wrong answers per query")
    runs: int = Field(10, ge=1, description="seeds 0..runs-1 per cell and scenario")
    inner: str = Field("oracle", description="the VLM spec the faults wrap")
    jobs: int = Field(0, ge=0, description="worker processes; 0 = one per CPU core")
    metrics: MetricsConfig = Field(default_factory=MetricsConfig)
    executor: str = Field(
        "local", description="where episodes run: local (processes here) or ray (Ray tasks)"
    )
    ray_address: str | None = Field(
        None, description="HOST:PORT of a Ray head (executor ray); None: a local head"
    )


def rate_field() -> str:
    """The FaultConfig field used for wrong answers: wrong_rate if it exists, else nonsense."""
    from vlm_social_nav.vlm.faults import FaultConfig

    return "wrong_rate" if "wrong_rate" in FaultConfig.model_fields else "nonsense_rate"


def faulty_spec(inner: str, latency: float, rate: float, seed: int, field: str) -> str:
    return f"faulty:{inner}?latency_s={latency:g}&{field}={rate:g}&seed={seed}"


def run_sweep(
    config: SweepConfig,
    out: str | Path,
    progress: Callable[[int, int, dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Run the sweep; writes sweep.json, sweep.csv, sweep.md and sweep.png into `out`."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    field = rate_field()
    tasks = []
    for lat in config.latencies:
        for rate in config.wrong_rates:
            for sc in config.scenarios:
                for seed in range(config.runs):
                    tasks.append(
                        {
                            "scenario": sc,
                            "policy": "vlm_social_nav",
                            "seed": seed,
                            "options": {"vlm": faulty_spec(config.inner, lat, rate, seed, field)},
                            "metrics": config.metrics.model_dump(),
                            "latency_s": lat,
                            "wrong_rate": rate,
                        }
                    )
    wall = time.perf_counter()
    jobs = config.jobs or os.cpu_count() or 1
    done = suite.run_tasks(tasks, jobs, progress, config.executor, config.ray_address)
    rows = []
    for task, result in zip(tasks, done, strict=True):
        row = dict(result["row"])
        row["latency_s"], row["wrong_rate"] = task["latency_s"], task["wrong_rate"]
        rows.append(row)
    cells = []
    for lat in config.latencies:
        for rate in config.wrong_rates:
            sel = [r for r in rows if r["latency_s"] == lat and r["wrong_rate"] == rate]
            overall = {"latency_s": lat, "wrong_rate": rate, "scenario": "all"}
            overall.update(_rates(sel))
            cells.append(overall)
            for sc in sorted({r["scenario"] for r in sel}):
                cell = {"latency_s": lat, "wrong_rate": rate, "scenario": sc}
                cell.update(_rates([r for r in sel if r["scenario"] == sc]))
                cells.append(cell)
    result = {
        "cells": cells,
        "wrong_answer_kind": field,
        "inner": config.inner,
        "runs": config.runs,
        "latencies": list(config.latencies),
        "wrong_rates": list(config.wrong_rates),
        "scenarios": list(config.scenarios),
    }
    suite.write_json(result, out / "sweep.json")
    rows.sort(key=lambda r: (r["latency_s"], r["wrong_rate"], r["scenario"], r["seed"]))
    suite.write_csv(rows, out / "sweep.csv")
    write_text_atomic(out / "sweep.md", sweep_markdown(result))
    plot_sweep(result, out / "sweep.png")
    suite.write_json(
        {"wall_s": round(time.perf_counter() - wall, 2), "episodes": len(rows)},
        out / "sweep_timing.json",
    )
    return result


def _rates(rows: list[dict[str, Any]]) -> dict[str, Any]:
    n = len(rows)
    s = sum(int(r["success"]) for r in rows)
    c = sum(int(r["collision"]) for r in rows)
    return {
        "n": n,
        "success_rate": suite._clean(100 * s / n) if n else None,
        "collision_rate": suite._clean(100 * c / n) if n else None,
        "min_person_distance": suite._clean(mean_ci([r["min_person_distance"] for r in rows])[0]),
    }


def sweep_markdown(result: dict[str, Any]) -> str:
    kind = (
        "valid but wrong answers"
        if result["wrong_answer_kind"] == "wrong_rate"
        else "nonsense (unparseable) answers"
    )
    lines = [
        "# vlm_social_nav under VLM latency and wrong answers (simulation)",
        "",
        f"Fault injection around `{result['inner']}`: fixed latency (simulated time) and "
        f"{kind} at the given rate; {result['runs']} seeds per scenario and cell. "
        "Success / collision rate (%), all scenarios pooled, then per scenario.",
        "",
        "| latency [s] | wrong rate | scenario | n | success % | collision % |",
        "|---|---|---|---|---|---|",
    ]
    for c in result["cells"]:
        lines.append(
            f"| {c['latency_s']:g} | {c['wrong_rate']:g} | {c['scenario']} | {c['n']} "
            f"| {c['success_rate']} | {c['collision_rate']} |"
        )
    return "\n".join(lines) + "\n"


def plot_sweep(result: dict[str, Any], path: str | Path) -> None:
    """Success and collision rate versus latency, one line per wrong-answer rate."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), dpi=110)
    pooled = [c for c in result["cells"] if c["scenario"] == "all"]
    prefix = "wrong" if result["wrong_answer_kind"] == "wrong_rate" else "nonsense"
    for rate in result["wrong_rates"]:
        sel = sorted((c for c in pooled if c["wrong_rate"] == rate), key=lambda c: c["latency_s"])
        xs = [c["latency_s"] for c in sel]
        axes[0].plot(xs, [c["success_rate"] for c in sel], "o-", label=f"{prefix} {rate:.0%}")
        axes[1].plot(xs, [c["collision_rate"] for c in sel], "o-", label=f"{prefix} {rate:.0%}")
    for ax, name in zip(axes, ("success rate [%]", "collision rate [%]"), strict=True):
        ax.set_xlabel("VLM latency [s] (simulated)")
        ax.set_ylabel(name)
        ax.set_ylim(-5, 105)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("vlm_social_nav, all scenarios pooled (fault-injected oracle)", fontsize=10)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp)
    plt.close(fig)
