"""Latency and wrong-answer sweep (`vsn sweep`): how vlm_social_nav fares with a slow or
unreliable VLM, through the fault-injecting wrapper (`vlm/faults.py`, spec `faulty:...`).

For each VLM latency L, wrong-answer rate R (and reflexes setting X, when that axis is given),
every scenario runs `runs` seeds with `--vlm faulty:INNER?latency_s=L&<rate field>=R&seed=SEED`
(and the policy option `reflexes: X`). A latency is a number of seconds or a distribution the
wrapper draws each query's latency from, with its seeded generator (`vlm.faults.parse_latency`:
`lognormal:MEDIAN_S:SIGMA`, `uniform:LO_S:HI_S`); the outputs name it by its spec (column
`latency`) and place it at its median (column `latency_s`, the plot's x). In the simulator
the latency is simulated time (nothing sleeps), so the sweep is fast and reproducible. The
rate field is the wrapper's `wrong_rate` (a valid but wrong "Move ..." answer) when it has
one, else its `nonsense_rate` (an unparseable answer, which the advisor drops): the output
names which.

Episodes are kept in OUT/episodes/ as they finish (`--resume`, `eval/episodes.py`), named
latency_L__wrong_R__SCENARIO__vlm_social_nav__SEED (L the spec with ':' as '-'; with the reflexes
axis latency_L__wrong_R__reflexes_X__SCENARIO__...). With an inner VLM that is not
deterministic each episode's queries go to OUT/queries/NAME.jsonl; `--vlm replay:OUT` then
replays each episode's log as it is (the log holds the answers after the faults, with their
latencies, so nothing is injected again).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Annotated, Any

from pydantic import BeforeValidator, ConfigDict, Field, model_validator

from vlm_social_nav.eval import episodes, suite
from vlm_social_nav.eval.config import MetricsConfig
from vlm_social_nav.eval.stats import mean_ci
from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.io import atomic_path, write_text_atomic


def _canonical(value: Any) -> float | str:
    return canonical_latency(value)  # defined below, read when a config is validated


class SweepConfig(FiniteModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    scenarios: tuple[str, ...] = Field(suite.SCENARIOS, description="scenario names or paths")
    latencies: tuple[Annotated[float | str, BeforeValidator(_canonical)], ...] = Field(
        (0.0, 1.0, 2.0, 3.0, 5.0),
        description="VLM latencies: seconds in [0, 3600], or a distribution spec "
        "lognormal:MEDIAN_S:SIGMA or uniform:LO_S:HI_S (vlm.faults.parse_latency), drawn per "
        "query; a fixed one is kept as a number, a distribution as its canonical spec",
    )
    wrong_rates: tuple[Annotated[float, Field(ge=0.0, le=1.0)], ...] = Field(
        (0.0, 0.1, 0.3), description="wrong answers per query, each in [0, 1]"
    )
    reflexes: tuple[bool, ...] | None = Field(
        None,
        description="the reflexes axis: each setting runs every cell with the policy option "
        "`reflexes` (the advisor's fast layer) on (true) or off (false); default None: no "
        "axis, the option left to the policy's default (column reflexes: default)",
    )
    runs: int = Field(10, ge=1, description="seeds 0..runs-1 per cell and scenario")
    inner: str = Field("oracle", description="the VLM spec the faults wrap")
    jobs: int = Field(0, ge=0, description="worker processes; 0 = one per CPU core")
    metrics: MetricsConfig = Field(default_factory=MetricsConfig)
    policy_options: dict[str, dict[str, Any]] = Field(
        default_factory=dict,
        description="options of vlm_social_nav merged over the sweep's, as "
        "{vlm_social_nav: {...}} (--policy-config, --set; BenchConfig.policy_options); its "
        "`vlm` is replaced by each cell's faulty spec around `inner`; default {} (none)",
    )
    world_config: dict[str, Any] = Field(
        default_factory=dict,
        description="WorldConfig fields of every episode (--world-config, --set world.*); "
        "default {} (WorldConfig())",
    )
    executor: str = Field(
        "local", description="where episodes run: local (processes here) or ray (Ray tasks)"
    )
    ray_address: str | None = Field(
        None, description="HOST:PORT of a Ray head (executor ray); None: a local head"
    )

    @model_validator(mode="after")
    def _each_once(self) -> SweepConfig:
        for name in ("latencies", "wrong_rates", "reflexes"):
            values = getattr(self, name) or ()
            if len(set(values)) != len(values):
                raise ValueError(f"{name} {list(values)} names a value twice")
        return self


def canonical_latency(value: Any) -> float | str:
    """A latency as the sweep keeps it: seconds (a float) or a distribution's canonical spec;
    ValueError naming the value and the allowed forms otherwise."""
    from vlm_social_nav.vlm.faults import latency_label, parse_latency

    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise ValueError(f"latency {value!r} must be a number of seconds or a spec string")
    fields = parse_latency(value)
    return fields["latency_s"] if len(fields) == 1 else latency_label(fields)


def latency_median(latency: float | str) -> float:
    """Where a latency sits on the latency axis [s]: the seconds, or a distribution's median
    (lognormal: MEDIAN_S; uniform: (LO_S + HI_S) / 2)."""
    from vlm_social_nav.vlm.faults import parse_latency

    fields = parse_latency(latency)
    if fields.get("latency_distribution") == "uniform":
        return 0.5 * (fields["latency_s"] + fields["latency_high_s"])
    return float(fields["latency_s"])


def latency_name(latency: float | str) -> str:
    """The latency in the outputs: "3" for seconds, else its spec."""
    return f"{latency:g}" if isinstance(latency, float | int) else str(latency)


def reflexes_name(setting: bool | None) -> str:
    """on / off / default (no axis: the policy's own setting)."""
    return "default" if setting is None else ("on" if setting else "off")


def rate_field() -> str:
    """The FaultConfig field used for wrong answers: wrong_rate if it exists, else nonsense."""
    from vlm_social_nav.vlm.faults import FaultConfig

    return "wrong_rate" if "wrong_rate" in FaultConfig.model_fields else "nonsense_rate"


def faulty_spec(inner: str, latency: float | str, rate: float, seed: int, field: str) -> str:
    """The faulty VLM spec of one episode; a latency distribution adds its fields."""
    from vlm_social_nav.vlm.faults import parse_latency

    fields = parse_latency(latency)
    extra = "".join(
        f"&{key}={value:g}" if isinstance(value, float) else f"&{key}={value}"
        for key, value in fields.items()
        if key != "latency_s"
    )
    return f"faulty:{inner}?latency_s={fields['latency_s']:g}{extra}&{field}={rate:g}&seed={seed}"


def run_sweep(
    config: SweepConfig,
    out: str | Path,
    progress: Callable[[int, int, dict[str, Any]], None] | None = None,
    resume: bool = False,
) -> dict[str, Any]:
    """Run the sweep; writes sweep.json, sweep.csv, sweep.md and sweep.png into `out` (only
    at the end; each episode is kept in OUT/episodes/ as it finishes, `resume` skips those).
    Raises episodes.Interrupted, episodes.WorkerDied, ValueError (see suite.run_bench)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    tasks = make_tasks(config, out)
    session = episodes.EpisodeSession(tasks, out, SWEEP_OUTPUTS, resume=resume)
    wall = time.perf_counter()
    run = partial(suite.run_tasks, executor=config.executor, address=config.ray_address)
    session.run(run, config.jobs or os.cpu_count() or 1, progress)
    with session.finishing():
        return _write(config, out, tasks, session.all_results(), wall, session.resumed)


# a cell's columns in sweep.csv and sweep.json, in the csv's sort order: the latency's median
# [s], its spec ("3", "lognormal:2.5:0.4"), the wrong-answer rate, the reflexes setting
CELL_COLUMNS = ("latency_s", "latency", "wrong_rate", "reflexes")

SWEEP_OUTPUTS = ("sweep.json", "sweep.csv", "sweep.md", "sweep.png", "sweep_timing.json")


POLICY = "vlm_social_nav"  # the policy a sweep runs


def make_tasks(config: SweepConfig, out: Path) -> list[dict[str, Any]]:
    """One task per (latency, rate, reflexes, scenario, seed), keyed by its cell and episode:
    vlm_social_nav with the config's options (policy_options), the cell's faulty VLM spec and
    (with the reflexes axis) its `reflexes` option, in the config's world. ValueError, one
    line, for options or a world config their models reject."""
    from vlm_social_nav.eval.overrides import check_policy_options, check_world_config
    from vlm_social_nav.vlm.replay import resolve_replay_spec

    check_world_config(config.world_config, "world_config")
    unknown = sorted(set(config.policy_options) - {POLICY})
    if unknown:
        raise ValueError(f"policy_options: a sweep runs {POLICY} only, not {unknown}")
    base = dict(config.policy_options.get(POLICY, {}))
    check_policy_options(POLICY, base, f"policy_options of {POLICY}")

    field = rate_field()
    tasks = []
    settings: tuple[bool | None, ...] = config.reflexes or (None,)
    tasks = []
    for lat in config.latencies:
        for rate in config.wrong_rates:
            for reflexes in settings:
                cell = f"latency_{latency_name(lat).replace(':', '-')}__wrong_{rate:g}__"
                if reflexes is not None:
                    cell += f"reflexes_{reflexes_name(reflexes)}__"
                chosen = base if reflexes is None else {**base, "reflexes": reflexes}
                for sc in config.scenarios:
                    name = suite.scenario_name(sc)
                    for seed in range(config.runs):
                        key = f"{cell}{name}__{POLICY}__{seed}"
                        replayed = resolve_replay_spec(config.inner, key)
                        if replayed != config.inner:  # a sweep's own logs: replayed as they are
                            options, log = {**chosen, "vlm": replayed}, None
                        else:
                            spec = faulty_spec(config.inner, lat, rate, seed, field)
                            options, log = suite.episode_options({**chosen, "vlm": spec}, key, out)
                        tasks.append(
                            {
                                "key": key,
                                "scenario": sc,
                                "policy": POLICY,
                                "seed": seed,
                                "options": options,
                                "world": dict(config.world_config),
                                "metrics": config.metrics.model_dump(),
                                "latency": latency_name(lat),
                                "latency_s": latency_median(lat),
                                "wrong_rate": rate,
                                "reflexes": reflexes_name(reflexes),
                                "query_log": log,
                            }
                        )
    return tasks


def _write(
    config: SweepConfig,
    out: Path,
    tasks: list[dict[str, Any]],
    done: list[dict[str, Any]],
    wall: float,
    resumed: int,
) -> dict[str, Any]:
    """sweep.json, sweep.csv, sweep.md, sweep.png, sweep_timing.json from the episodes."""
    from vlm_social_nav.provenance import provenance

    field = rate_field()
    rows = []
    for task, result in zip(tasks, done, strict=True):
        row = dict(result["row"])
        for name in CELL_COLUMNS:
            row[name] = task[name]
        rows.append(row)
    cells = []
    for lat in config.latencies:
        for rate in config.wrong_rates:
            for reflexes in config.reflexes or (None,):
                where = {
                    "latency": latency_name(lat),
                    "latency_s": latency_median(lat),
                    "wrong_rate": rate,
                    "reflexes": reflexes_name(reflexes),
                }
                sel = [r for r in rows if all(r[k] == v for k, v in where.items())]
                cells.append({**where, "scenario": "all", **_rates(sel)})
                for sc in sorted({r["scenario"] for r in sel}):
                    in_scenario = [r for r in sel if r["scenario"] == sc]
                    cells.append({**where, "scenario": sc, **_rates(in_scenario)})
    result = {
        "cells": cells,
        "wrong_answer_kind": field,
        "inner": config.inner,
        "runs": config.runs,
        "latencies": list(config.latencies),
        "wrong_rates": list(config.wrong_rates),
        "reflexes": [reflexes_name(x) for x in config.reflexes or (None,)],
        "scenarios": list(config.scenarios),
        "policy_options": config.policy_options,
        "world_config": config.world_config,
        "provenance": provenance(
            {
                "config": config.model_dump(
                    mode="json", exclude={"jobs", "executor", "ray_address"}
                ),
                "rate_field": field,
            }
        ),
    }
    suite.write_csv(rows, out / "sweep.csv", identifiers=CELL_COLUMNS)
    write_text_atomic(out / "sweep.md", sweep_markdown(result))
    plot_sweep(result, out / "sweep.png")
    suite.write_json(
        {
            "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "wall_s": round(time.perf_counter() - wall, 2),
            "episodes": len(rows),
            "resumed": resumed,
        },
        out / "sweep_timing.json",
    )
    suite.write_json(result, out / "sweep.json")  # last: its presence means complete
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
        "Latency: seconds, or the distribution each query's latency is drawn from. "
        "Success / collision rate (%), all scenarios pooled, then per scenario.",
        "",
        "| latency [s] | wrong rate | reflexes | scenario | n | success % | collision % |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in result["cells"]:
        lines.append(
            f"| {_cell_latency(c)} | {c['wrong_rate']:g} | {c.get('reflexes', 'default')} "
            f"| {c['scenario']} | {c['n']} | {c['success_rate']} | {c['collision_rate']} |"
        )
    return "\n".join(lines) + "\n"


def _cell_latency(cell: dict[str, Any]) -> str:
    """A cell's latency spec (cells of older sweeps have only latency_s)."""
    return str(cell.get("latency", f"{cell['latency_s']:g}"))


SWEEP_PANEL_IN = (3.2, 2.6)  # [in] width, height of one scenario's panel
REFLEX_STYLES = {"default": "-", "on": "-", "off": "--"}  # line style per reflexes setting
SWEEP_DODGE = 0.03  # x offset between wrong-answer rates, as a fraction of the latency span


def _count(cell: dict[str, Any], key: str) -> int:
    """Episodes behind a cell's rate [%] (rates are rounded to 6 significant digits)."""
    return round(cell[key] * cell["n"] / 100) if cell["n"] and cell[key] is not None else 0


def sweep_figure(result: dict[str, Any]) -> Any:
    """sweep.png's figure: one column per scenario (then all pooled), success rate on top and
    collision rate below (its own axis, scaled to its values and intervals), against latency
    (a distribution at its median, ticked with its spec), one line per wrong-answer rate
    (colour) and reflexes setting (solid on or default, dashed off); error bars are 95 %
    Wilson intervals (bands of several lines over few latencies blur into one wash), n per
    point in each title. Returned unsaved,
    so tests can read its artists."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from vlm_social_nav.eval.stats import wilson_ci

    names = sorted({c["scenario"] for c in result["cells"]} - {"all"})
    columns = names + (["all"] if len(names) != 1 else [])
    cols = len(columns)
    fig, axes = plt.subplots(
        2,
        cols,
        figsize=(SWEEP_PANEL_IN[0] * cols + 0.6, SWEEP_PANEL_IN[1] * 2 + 1.1),
        dpi=110,
        sharex=True,
        sharey="row",
        squeeze=False,
        layout="constrained",
    )
    prefix = "wrong" if result["wrong_answer_kind"] == "wrong_rate" else "nonsense"
    ticks = sorted({(c["latency_s"], _cell_latency(c)) for c in result["cells"]})
    xs_all = [x for x, _ in ticks] or [0.0]
    span = (max(xs_all) - min(xs_all)) or 1.0
    rates = list(result["wrong_rates"])
    settings = list(result.get("reflexes", ["default"]))
    lines = [(rate, reflexes) for reflexes in settings for rate in rates]
    collision_top = 5.0  # [%] at least, so a row of zeros still has an axis
    for col, name in enumerate(columns):
        ns = set()
        for j, (rate, reflexes) in enumerate(lines):
            sel = sorted(
                (
                    c
                    for c in result["cells"]
                    if c["scenario"] == name
                    and c["wrong_rate"] == rate
                    and c.get("reflexes", "default") == reflexes
                ),
                key=lambda c: (c["latency_s"], _cell_latency(c)),
            )
            if not sel:
                continue
            ns |= {c["n"] for c in sel}
            dodge = (j - (len(lines) - 1) / 2) * SWEEP_DODGE * span
            xs = [c["latency_s"] + dodge for c in sel]
            color = f"C{rates.index(rate)}"
            style = REFLEX_STYLES.get(reflexes, "-")
            label = f"{prefix} answers: {rate:.0%}"
            gid = f"{rate:g}"
            if reflexes != "default":
                label += f", reflexes {reflexes}"
                gid += f":reflexes_{reflexes}"
            for row, key in enumerate(("success_rate", "collision_rate")):
                ax = axes[row, col]
                ys = [c[key] for c in sel]
                ci = [wilson_ci(_count(c, key), c["n"]) for c in sel]
                lo = [100 * a for a, _ in ci]
                hi = [100 * b for _, b in ci]
                ax.plot(xs, ys, "o", ls=style, color=color, ms=4, label=label, gid=f"{key}:{gid}")
                # max(0, ...): the interval holds its rate up to rounding
                err = [[max(0.0, y - a) for y, a in zip(ys, lo, strict=True)]]
                err.append([max(0.0, b - y) for y, b in zip(ys, hi, strict=True)])
                bars = ax.errorbar(xs, ys, yerr=err, fmt="none", ecolor=color, capsize=3, lw=1)
                bars.lines[2][0].set_gid(f"ci95:{key}:{gid}")
                if row == 1:
                    collision_top = max(collision_top, *hi)
        n_text = "/".join(str(n) for n in sorted(ns)) or "0"
        title = "all scenarios pooled" if name == "all" else name.replace("_", " ")
        axes[0, col].set_title(f"{title}\n(n = {n_text} per point)", fontsize=10)
    for ax in axes[0, :]:
        ax.set_ylim(-3, 103)
    for ax in axes[1, :]:
        ax.set_ylim(-0.04 * collision_top, collision_top * 1.08)  # a row of zeros stays visible
        ax.set_xlabel("VLM latency [s] (simulated; a distribution at its median)")
    axes[0, 0].set_ylabel("success rate [%]")
    axes[1, 0].set_ylabel("collision rate [%]")
    for ax in axes.flat:
        ax.grid(alpha=0.3)
        ax.set_xticks([x for x, _ in ticks], [label for _, label in ticks])
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=len(rates), fontsize=9)
    fig.suptitle(
        f"vlm_social_nav under a fault-injected `{result['inner']}`: rate and 95 % Wilson "
        f"interval, {result['runs']} seeds per scenario",
        fontsize=11,
    )
    return fig


def plot_sweep(result: dict[str, Any], path: str | Path) -> None:
    """sweep.png (see `sweep_figure`), atomically."""
    import matplotlib.pyplot as plt

    fig = sweep_figure(result)
    with atomic_path(path) as tmp:
        fig.savefig(tmp)
    plt.close(fig)
