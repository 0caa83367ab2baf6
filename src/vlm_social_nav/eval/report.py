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
POLICY_LABELS = {
    "bc": "BC",
    "dwa": "DWA",
    "vlm_social_nav": "VLM-Social-Nav",
    "vlm_social_nav_student": "VLM-Social-Nav (student)",
}
POLICY_COLORS = {
    "bc": "#2ca02c",
    "dwa": "#1f77b4",
    "vlm_social_nav": "#d62728",
    "vlm_social_nav_student": "#ff7f0e",
}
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
    # the paper's columns only for the methods the paper ran (not the student)
    in_paper = [p for p in policies if any(p in row for row in PAPER_TABLE_I.values())]
    header = (
        ["scenario"]
        + [f"{_policy_label(p)} (ours, sim)" for p in policies]
        + [f"{_policy_label(p)} (paper, real robot)" for p in in_paper]
    )
    lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for sc, cells in scenarios.items():
        ours = [
            f"{_rate(cells.get(p), 'success')} / {_rate(cells.get(p), 'collision')}"
            for p in policies
        ]
        paper = []
        for p in in_paper:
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


# -- the trajectory plots --------------------------------------------------------------------

FIGURE_WIDTH_IN = 10.0  # [in] every trajectory figure; its height follows the map's aspect
FIGURE_DPI = 110  # [dots per in]: 1100 px wide
PANEL_TITLE_IN = 0.35  # [in] above each panel for its title
LEGEND_IN = 0.55  # [in] below the panels for the figure's legend
LEGEND_COLUMNS = 6  # entries in one legend row; more entries take two rows
SUPTITLE_IN = 0.45  # [in] above the panels for the scenario's title
AXIS_LABELS_IN = 0.45  # [in] beside / below a panel for its tick and axis labels
WIDE_MAP = 1.6  # a map at least this much wider than deep stacks its panels (one per row)
MAP_MARGIN_M = 0.3  # [m] around walls, paths, start and goal
# the first collision of an episode (eval/judge.py first_collision), by kind: marker, label
COLLISION_MARKERS = {
    "person": ("X", "touched a person"),
    "wall": ("s", "touched a wall"),
    "simulator": ("X", "touched a person"),  # the simulator's contact report
    "near_miss": ("^", "near miss"),  # closer than the intervention distance, closing in
}
Z_MAP, Z_PEOPLE, Z_ROBOT, Z_ENDPOINTS, Z_COLLISIONS = 1, 2, 3, 4, 5  # draw order, bottom up


def map_bounds(paths: dict[str, Sequence[dict[str, Any]]]) -> tuple[float, float, float, float]:
    """(x_min, x_max, y_min, y_max) [m] of the walls, doors, start, goal and every path, with
    MAP_MARGIN_M around them."""
    points: list[Sequence[float]] = []
    for episodes in paths.values():
        for ep in episodes:
            for x1, y1, x2, y2 in ep["walls"]:
                points += [(x1, y1), (x2, y2)]
            for door in ep["doors"]:
                points += door.polygon()
            points += [ep["start"], ep["goal"], *ep["robot"]]
            for person in ep["people"]:
                points += person
    if not points:
        return -1.0, 1.0, -1.0, 1.0
    xs, ys = [p[0] for p in points], [p[1] for p in points]
    m = MAP_MARGIN_M
    return min(xs) - m, max(xs) + m, min(ys) - m, max(ys) + m


def collision_counts(episodes: Sequence[dict[str, Any]]) -> dict[str, int]:
    """Episodes with a collision (the Table I count: a contact or a counted near miss), and of
    those, how many were a near miss."""
    hits = [ep for ep in episodes if ep.get("collision_at") is not None]
    near = sum(1 for ep in hits if ep.get("collision_kind") == "near_miss")
    return {"episodes": len(episodes), "collisions": len(hits), "near_misses": near}


def panel_title(policy: str, episodes: Sequence[dict[str, Any]]) -> str:
    """E.g. "DWA: 5 collisions / 21 (2 near misses), 15 successes"."""
    c = collision_counts(episodes)
    plural = "" if c["collisions"] == 1 else "s"
    title = f"{_policy_label(policy)}: {c['collisions']} collision{plural} / {c['episodes']}"
    if c["near_misses"]:
        title += f" ({c['near_misses']} near miss{'' if c['near_misses'] == 1 else 'es'})"
    successes = sum(1 for ep in episodes if ep.get("outcome") == "success")
    return title + f", {successes} success{'' if successes == 1 else 'es'}"


def _draw_map(ax: Any, ep: dict[str, Any]) -> None:
    for x1, y1, x2, y2 in ep["walls"]:
        ax.plot([x1, x2], [y1, y2], color="black", lw=2.5, solid_capstyle="butt", zorder=Z_MAP)
    for door in ep["doors"]:
        outline = door.polygon()
        xs, ys = zip(*[*outline, outline[0]], strict=True)
        ax.fill(xs, ys, color="#ffbf00", alpha=0.25, lw=0, zorder=Z_MAP, label="door zone")


def _draw_policy(ax: Any, policy: str, episodes: Sequence[dict[str, Any]]) -> None:
    """One policy's panel: people faint, robot paths, then collisions on top."""
    color = POLICY_COLORS.get(policy, "#7f7f7f")
    for ep in episodes:
        for person in ep["people"]:
            xs, ys = zip(*person, strict=True)
            ax.plot(xs, ys, color="0.55", lw=0.7, alpha=0.3, zorder=Z_PEOPLE, gid="person")
            ax.plot(xs[0], ys[0], ".", color="0.55", alpha=0.6, zorder=Z_PEOPLE)
    for ep in episodes:
        if ep["robot"]:
            xs, ys = zip(*ep["robot"], strict=True)
            ax.plot(xs, ys, color=color, lw=1.2, alpha=0.6, zorder=Z_ROBOT, gid=f"robot:{policy}")
    for ep in episodes:
        k, kind = ep.get("collision_at"), ep.get("collision_kind") or "person"
        if k is None or not ep["robot"]:
            continue
        x, y = ep["robot"][min(k, len(ep["robot"]) - 1)]
        marker, _ = COLLISION_MARKERS.get(kind, COLLISION_MARKERS["person"])
        ax.plot(
            x,
            y,
            marker,
            ms=9,
            mfc="black" if kind != "near_miss" else "white",
            mec="black",
            mew=1.4,
            zorder=Z_COLLISIONS,
            gid=f"collision:{kind}",
        )
    if episodes:
        ax.plot(*episodes[0]["start"], "o", color="black", ms=6, zorder=Z_ENDPOINTS, gid="start")
        ax.plot(*episodes[0]["goal"], "*", color="black", ms=13, zorder=Z_ENDPOINTS, gid="goal")


def _legend_handles(paths: dict[str, Sequence[dict[str, Any]]]) -> list[Any]:
    """The figure legend: each policy's colour, people, start, goal, the collision kinds that
    occur and the door zone when there is one."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles: list[Any] = [
        Line2D([], [], color=POLICY_COLORS.get(p, "#7f7f7f"), lw=2, label=_policy_label(p))
        for p in paths
    ]
    handles.append(
        Line2D([], [], color="0.55", lw=1, marker=".", alpha=0.6, label="people (dot: start)")
    )
    handles.append(Line2D([], [], ls="", marker="o", color="black", label="start"))
    handles.append(Line2D([], [], ls="", marker="*", ms=11, color="black", label="goal"))
    kinds = {
        ep.get("collision_kind") or "person"
        for episodes in paths.values()
        for ep in episodes
        if ep.get("collision_at") is not None
    }
    shown = set()
    for kind, (marker, text) in COLLISION_MARKERS.items():
        if kind in kinds and text not in shown:
            shown.add(text)
            face = "white" if kind == "near_miss" else "black"
            handles.append(
                Line2D(
                    [],
                    [],
                    ls="",
                    marker=marker,
                    ms=9,
                    mfc=face,
                    mec="black",
                    label=f"collision: {text}",
                )
            )
    if any(ep["doors"] for episodes in paths.values() for ep in episodes[:1]):
        handles.append(Patch(color="#ffbf00", alpha=0.25, label="door zone"))
    return handles


def trajectory_figure(label: str, paths: dict[str, Sequence[dict[str, Any]]]) -> Any:
    """The trajectory figure: one panel per policy (their paths share start and goal, so
    overlaid they hide each other), sharing axes; the figure's aspect follows the map's (a
    corridor's panels are stacked, a square map's side by side); people faint, each episode's
    first collision on top of the paths and counted in the panel's title; the legend below
    the map. Returned unsaved, so tests can read its artists."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    policies = list(paths) or ["none"]
    x0, x1, y0, y1 = map_bounds(paths)
    aspect = (x1 - x0) / (y1 - y0)
    stacked = aspect >= WIDE_MAP
    rows, cols = (len(policies), 1) if stacked else (1, len(policies))
    panel_w = (FIGURE_WIDTH_IN - AXIS_LABELS_IN) / cols
    panel_h = panel_w / aspect
    height = rows * (panel_h + PANEL_TITLE_IN) + AXIS_LABELS_IN + SUPTITLE_IN + LEGEND_IN
    fig, axes = plt.subplots(
        rows,
        cols,
        figsize=(FIGURE_WIDTH_IN, height),
        dpi=FIGURE_DPI,
        sharex=True,
        sharey=True,
        squeeze=False,
        layout="constrained",
    )
    for ax, policy in zip(axes.flat, policies, strict=True):
        episodes = paths.get(policy, [])
        if episodes:
            _draw_map(ax, episodes[0])
        _draw_policy(ax, policy, episodes)
        ax.set_title(panel_title(policy, episodes), fontsize=10, loc="left")
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_aspect("equal")
        ax.grid(alpha=0.2, lw=0.5)
    for ax in axes[-1, :]:
        ax.set_xlabel("x [m]")
    for ax in axes[:, 0]:
        ax.set_ylabel("y [m]")
    fig.suptitle(f"{label}: robot paths per policy (simulation)", fontsize=11)
    handles = _legend_handles(paths)
    fig.legend(
        handles=handles,
        loc="outside lower center",
        ncol=len(handles) if len(handles) <= LEGEND_COLUMNS else math.ceil(len(handles) / 2),
        fontsize=9,
        frameon=False,
    )
    return fig


def plot_trajectories(
    label: str, paths: dict[str, Sequence[dict[str, Any]]], out: str | Path
) -> None:
    """trajectories_<scenario>.png (see `trajectory_figure`), atomically."""
    import matplotlib.pyplot as plt

    fig = trajectory_figure(label, paths)
    with atomic_path(out) as tmp:
        fig.savefig(tmp)
    plt.close(fig)
