"""What the benchmark shows: table.md (the paper's Table I layout, ours beside the paper's) and
the trajectory plots (like the paper's Fig. 1)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from vlm_social_nav.io import atomic_path, write_text_atomic
from vlm_social_nav.sim.scenario import Scenario, load_scenario

# The paper's Table I: real TurtleBot 2, 21 runs per method and scenario (Song et al. 2024).
# Data about the paper's four scenes, so keyed by their names: shown beside a results.json
# scenario only where the name matches one of them (a renamed copy gets no paper figures).
PAPER_TABLE_I: dict[str, dict[str, dict[str, Any]]] = {
    "frontal_approach": {
        "bc": {"success": 38.10, "collision": 42.86, "user_study": "2.80 ± 1.45"},
        "dwa": {"success": 100.0, "collision": 28.57, "user_study": "3.99 ± 0.80"},
        "vlm_social_nav": {"success": 100.0, "collision": 14.29, "user_study": "4.31 ± 0.72"},
    },
    "frontal_gesture": {
        "bc": {"success": 0.0, "collision": 66.67, "user_study": "2.23 ± 1.54"},
        "dwa": {"success": 0.0, "collision": 19.05, "user_study": "3.38 ± 0.64"},
        "vlm_social_nav": {"success": 100.0, "collision": 0.0, "user_study": "4.28 ± 0.56"},
    },
    "intersection": {
        "bc": {"success": 33.33, "collision": 28.57, "user_study": "2.80 ± 1.40"},
        "dwa": {"success": 90.48, "collision": 19.05, "user_study": "3.57 ± 0.62"},
        "vlm_social_nav": {"success": 100.0, "collision": 4.76, "user_study": "4.35 ± 0.70"},
    },
    "narrow_doorway": {
        "bc": {"success": 42.86, "collision": 38.10, "user_study": "2.60 ± 1.33"},
        "dwa": {"success": 100.0, "collision": 38.10, "user_study": "3.59 ± 0.83"},
        "vlm_social_nav": {"success": 100.0, "collision": 9.52, "user_study": "4.04 ± 0.74"},
    },
}
POLICY_LABELS = {"bc": "BC", "dwa": "DWA", "vlm_social_nav": "VLM-Social-Nav"}
POLICY_COLORS = {"bc": "#2ca02c", "dwa": "#1f77b4", "vlm_social_nav": "#d62728"}
# (results.json key, label, unit, digits) of the social metrics shown with their 95% CI
KEY_METRICS: tuple[tuple[str, str, str, int], ...] = (
    ("min_person_distance", "min. clearance to a person", "m", 2),
    ("personal_space_percent", "time in personal space (< 1.2 m)", "%", 1),
    ("intimate_space_percent", "time in intimate space (< 0.45 m)", "%", 1),
    ("min_time_to_collision", "min. time-to-collision", "s", 2),
    ("pedestrian_delay", "delay caused to the person", "s", 2),
    ("time_to_goal", "time to goal", "s", 1),
    ("path_length_ratio", "path length ratio", "", 2),
    ("questionnaire_proxy", "questionnaire PROXY score (1-5)", "", 2),
)
# (results.json key, label, unit, digits) of the protocol checks and VLM figures, shown where
# the cell has them (results.json holds a check only where the scenario's `expected` asks for
# it, suite.PROTOCOL_METRICS); rates are already percentages
PROTOCOL: tuple[tuple[str, str, str, int], ...] = (
    ("kept_right_rate", "kept right when passing", "%", 1),
    ("passed_behind_rate", "passed behind the crossing person", "%", 1),
    ("yielded_at_door_rate", "stayed out of the door zone while the person used it", "%", 1),
    ("door_conflict_time", "time in the door zone while the person used it", "s", 2),
    ("vlm_queries", "VLM queries per episode", "", 2),
    ("advice_latency", "advice latency", "s", 2),
)


def _fmt(value: float | None, digits: int = 1) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    return f"{value:.{digits}f}"


def _rate(cell: dict[str, Any] | None, key: str) -> str:
    return "–" if cell is None else _fmt(cell.get(f"{key}_rate"), 1)


def _policy_label(policy: str) -> str:
    return POLICY_LABELS.get(policy, policy)


def scenario_files(results: dict[str, Any]) -> dict[str, Scenario]:
    """The scenario behind each results.json name, loaded from the config's scenario specs
    (packaged names or YAML paths; the names themselves without a config); a spec that no
    longer loads is left out, and its scenario is shown under its name with every check."""
    found = {}
    for spec in results["config"].get("scenarios", list(results["scenarios"])):
        try:
            scenario = load_scenario(spec)
        except ValueError:
            continue
        found[scenario.name] = scenario
    return found


def scenario_label(name: str, scenario: Scenario | None) -> str:
    """The scenario file's `title`, else its name."""
    return scenario.title if scenario is not None and scenario.title else name


def table_markdown(results: dict[str, Any]) -> str:
    """The whole table.md text."""
    scenarios = results["scenarios"]
    files = scenario_files(results)
    labels = {sc: scenario_label(sc, files.get(sc)) for sc in scenarios}
    policies = list(results["config"]["policies"])
    runs = results["config"]["runs"]
    vlm = results["config"]["vlm"]
    lines = [
        "# Benchmark: the paper's Table I layout",
        "",
        f"Ours: simulation (MuJoCo + navground pedestrians), {runs} runs per method and "
        f"scenario (seeds 0..{runs - 1}), VLM-Social-Nav advised by `{vlm}`"
        + (
            " (simulator ground truth written as a VLM answer, not a VLM)"
            if vlm == "oracle"
            else ""
        )
        + ". "
        "Paper: real TurtleBot 2 with GPT-4V, 21 runs (Song et al. 2024, Table I). "
        "Success in the frontal approach with gesture = the robot stops for the gesture. "
        "Collision includes an intervention-distance near miss (docs/eval.md).",
        "",
        "## Success rate / collision rate (%)",
        "",
    ]
    header = (
        ["scenario"]
        + [f"{_policy_label(p)} (ours, sim)" for p in policies]
        + [f"{_policy_label(p)} (paper, real robot)" for p in policies]
    )
    lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for sc, cells in scenarios.items():
        ours = [
            f"{_rate(cells.get(p), 'success')} / {_rate(cells.get(p), 'collision')}"
            for p in policies
        ]
        paper = []
        for p in policies:
            ref = PAPER_TABLE_I.get(sc, {}).get(p)
            paper.append(
                "–" if ref is None else f"{_fmt(ref['success'], 2)} / {_fmt(ref['collision'], 2)}"
            )
        lines.append(f"| {labels[sc]} | " + " | ".join(ours + paper) + " |")
    lines += [
        "",
        "## Key social metrics: mean [95% CI] (ours, simulation)",
        "",
        "Clearances are net of both radii. The questionnaire score is a PROXY computed from "
        "the trajectories (Table II items mapped to measurements), not a user study; the "
        "paper's user study scores are given for reference only.",
        "",
    ]
    header = ["scenario", "metric"] + [_policy_label(p) for p in policies]
    for sc, cells in scenarios.items():
        lines += [
            f"### {labels[sc]}",
            "",
            "| " + " | ".join(header) + " |",
            "|" + "---|" * len(header),
        ]
        for key, label, unit, digits in KEY_METRICS:
            row = []
            for p in policies:
                cell = cells.get(p, {})
                lo, hi = cell.get(f"{key}_ci95", [None, None])
                row.append(
                    f"{_fmt(cell.get(key), digits)} [{_fmt(lo, digits)}, {_fmt(hi, digits)}]"
                )
            name = f"{label} [{unit}]" if unit else label
            lines.append(f"| {labels[sc]} | {name} | " + " | ".join(row) + " |")
        paper = [PAPER_TABLE_I.get(sc, {}).get(p, {}).get("user_study", "–") for p in policies]
        lines.append(
            f"| {labels[sc]} | paper's user study score (real robot) | " + " | ".join(paper) + " |"
        )
        for key, label, unit, digits in PROTOCOL:
            values = [cells.get(p, {}).get(key) for p in policies]
            if all(v is None for v in values):
                continue
            row = [_fmt(v, digits) for v in values]
            name = f"{label} [{unit}]" if unit else label
            lines.append(f"| {labels[sc]} | {name} | " + " | ".join(row) + " |")
        lines.append("")
    return "\n".join(lines) + "\n"


def write_table(results: dict[str, Any], path: str | Path) -> None:
    """table.md, atomically."""
    write_text_atomic(path, table_markdown(results))


def plot_trajectories(
    label: str, paths: dict[str, Sequence[dict[str, Any]]], out: str | Path
) -> None:
    """Every method's robot paths over the map (one colour per method), people in gray;
    `label` names the scenario in the title."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    first = next((p[0] for p in paths.values() if p), None)
    fig, ax = plt.subplots(figsize=(8, 5), dpi=110)
    if first is not None:
        for x1, y1, x2, y2 in first["walls"]:
            ax.plot([x1, x2], [y1, y2], color="black", lw=2, solid_capstyle="butt")
        for door in first["doors"]:
            outline = door.polygon()
            xs, ys = zip(*[*outline, outline[0]], strict=True)
            ax.fill(xs, ys, color="#ffbf00", alpha=0.15, lw=0)
    for policy, episodes in paths.items():
        color = POLICY_COLORS.get(policy)
        for k, ep in enumerate(episodes):
            for person in ep["people"]:
                xs, ys = zip(*person, strict=True)
                ax.plot(xs, ys, color="0.6", lw=0.6, alpha=0.35)
            if ep["robot"]:
                xs, ys = zip(*ep["robot"], strict=True)
                ax.plot(
                    xs,
                    ys,
                    color=color,
                    lw=1.0,
                    alpha=0.55,
                    label=_policy_label(policy) if k == 0 else None,
                )
                k = ep.get("collision_at")
                if k is not None and k < len(xs):
                    ax.plot(xs[k], ys[k], "x", color=color, ms=6, mew=1.5)
    if first is not None:
        ax.plot(*first["start"], "ko", ms=5)
        ax.plot(*first["goal"], "k*", ms=11)
    ax.plot([], [], color="0.6", lw=1, label="people")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{label}: robot paths (x: first collision), simulation")
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    with atomic_path(out) as tmp:
        fig.savefig(tmp)
    plt.close(fig)
