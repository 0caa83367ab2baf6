"""Ablation (`vsn ablate`): one bench per value of one parameter, and one table.

    for value in values:
        bench = the base bench with `--set PARAM=value`      # eval/overrides.assign
        run_bench(bench, OUT/<leaf>=<value>/)                 # the suite, unchanged
    OUT/ablation.json, OUT/ablation.md: rows = value (x policy), columns = each scenario's
    success % / collision % / mean minimum clearance [m], then all scenarios pooled

Each value's bench is a complete `vsn bench` output folder (results.json, episodes.csv,
table.md, trajectories), so any cell can be looked into. The pooled numbers count every
episode of the row's policy once (the scenarios have equal n), with a Wilson 95 % interval on
the success rate. Like the bench, the ablation is deterministic: ablation.json holds no
wall-clock value (the benches' timing.json do).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from pydantic import ConfigDict, Field

from vlm_social_nav.eval import suite
from vlm_social_nav.eval.overrides import assign
from vlm_social_nav.eval.stats import wilson_ci
from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.io import write_json_atomic, write_text_atomic


class AblationConfig(FiniteModel):
    """What `vsn ablate` runs: `bench` once per value of `param`."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    param: str = Field(
        description="the dotted --set key varied, e.g. vlm_social_nav.planner.gamma or world.dt"
    )
    values: tuple[Any, ...] = Field(min_length=1, description="the values it takes, in order")
    bench: suite.BenchConfig = Field(
        default_factory=lambda: suite.BenchConfig(video=False),
        description="the bench run for each value (its policy_options / world_config are the "
        "base the value is set into); default: the paper suite, 21 seeds, no video",
    )
    metric: str = Field(
        "min_person_distance",
        description="the social metric of the table: a results.json cell key (mean over "
        "episodes); default the minimum clearance to a person [m]",
    )


def folder_name(param: str, value: Any) -> str:
    """The value's bench folder: the parameter's last key and the value, e.g. `gamma=0.5`
    (a path separator in the value becomes `_`)."""
    return f"{param.rsplit('.', 1)[-1]}={value}".replace("/", "_")


def bench_for(config: AblationConfig, value: Any) -> suite.BenchConfig:
    """The base bench with `param` set to `value`; ValueError, one line, when it is unknown or
    the value invalid."""
    base = config.bench
    options, world = assign(
        base.policy_options,
        base.world_config,
        config.param.split("."),
        value,
        base.policies,
        f"--param {config.param}={value}",
    )
    return base.model_copy(update={"policy_options": options, "world_config": world})


def pooled(cells: Sequence[dict[str, Any]], metric: str) -> dict[str, Any]:
    """Success / collision rate [%] and the metric's mean over every episode of `cells`
    (results.json summaries), the success rate with its Wilson 95 % interval."""
    n = sum(c["n"] for c in cells)
    success = sum(round(c["success_rate"] * c["n"] / 100) for c in cells)
    collision = sum(round(c["collision_rate"] * c["n"] / 100) for c in cells)
    lo, hi = wilson_ci(success, n)
    weighted = [(c[metric], c["n"]) for c in cells if c.get(metric) is not None]
    mean = sum(v * k for v, k in weighted) / sum(k for _, k in weighted) if weighted else math.nan
    return {
        "n": n,
        "success_rate": suite._clean(100 * success / n),
        "success_rate_ci95": [suite._clean(100 * lo), suite._clean(100 * hi)],
        "collision_rate": suite._clean(100 * collision / n),
        metric: suite._clean(mean),
    }


def ablation_rows(
    config: AblationConfig, results: Sequence[dict[str, Any]]
) -> list[dict[str, Any]]:
    """One row per value and policy: each scenario's cell and the pooled numbers."""
    keep = ("n", "success_rate", "collision_rate", config.metric)
    rows = []
    for value, result in zip(config.values, results, strict=True):
        for policy in config.bench.policies:
            cells = {sc: cell[policy] for sc, cell in result["scenarios"].items()}
            rows.append(
                {
                    "value": value,
                    "policy": policy,
                    "scenarios": {sc: {k: c.get(k) for k in keep} for sc, c in cells.items()},
                    "pooled": pooled(list(cells.values()), config.metric),
                }
            )
    return rows


def _number(value: Any, digits: int) -> str:
    return "–" if value is None else f"{value:.{digits}f}"


def ablation_markdown(data: dict[str, Any]) -> str:
    """ablation.md: one table, a row per value (and policy)."""
    scenarios = list(data["rows"][0]["scenarios"]) if data["rows"] else []
    many = len(data["policies"]) > 1
    metric = data["metric"]
    head = ["`" + data["param"] + "`", *(["policy"] if many else [])]
    head += [f"{sc}" for sc in scenarios] + ["pooled", "pooled success 95 % CI"]
    lines = [
        f"# Ablation of `{data['param']}`",
        "",
        f"{data['runs']} seeds per scenario and value; each cell: success % / collision % / "
        f"mean `{metric}`; pooled: every scenario's episodes together (n = "
        f"{data['rows'][0]['pooled']['n'] if data['rows'] else 0} per row).",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    for row in data["rows"]:
        cells = [*row["scenarios"].values(), row["pooled"]]
        text = [
            f"{_number(c['success_rate'], 0)} / {_number(c['collision_rate'], 0)} / "
            f"{_number(c[metric], 2)}"
            for c in cells
        ]
        lo, hi = row["pooled"]["success_rate_ci95"]
        label = [str(row["value"]), *([row["policy"]] if many else [])]
        lines.append(
            "| " + " | ".join([*label, *text, f"{_number(lo, 0)}–{_number(hi, 0)}"]) + " |"
        )
    return "\n".join(lines) + "\n"


def run_ablation(
    config: AblationConfig,
    out: str | Path,
    progress: Callable[[Any, int, int, dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Run one bench per value into OUT/<leaf>=<value>/ and write OUT/ablation.json and
    OUT/ablation.md; returns ablation.json's data. `progress(value, done, total, result)`
    is called after each episode."""
    from vlm_social_nav.provenance import provenance

    out = Path(out)
    benches = [bench_for(config, value) for value in config.values]  # all checked up front
    results = []
    for value, bench in zip(config.values, benches, strict=True):

        def report(done: int, total: int, result: dict[str, Any], value: Any = value) -> None:
            if progress is not None:
                progress(value, done, total, result)

        results.append(suite.run_bench(bench, out / folder_name(config.param, value), report))
    data = {
        "param": config.param,
        "values": list(config.values),
        "policies": list(config.bench.policies),
        "scenarios": list(results[0]["scenarios"]),
        "runs": config.bench.runs,
        "metric": config.metric,
        "benches": [folder_name(config.param, v) for v in config.values],
        "rows": ablation_rows(config, results),
        "provenance": provenance(
            {
                "config": config.model_dump(mode="json", exclude={"bench": {"jobs"}}),
                "benches": [r["provenance"]["config_sha256"] for r in results],
            }
        ),
    }
    write_json_atomic(out / "ablation.json", data)
    write_text_atomic(out / "ablation.md", ablation_markdown(data))
    return data
