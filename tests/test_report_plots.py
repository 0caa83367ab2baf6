"""The trajectory and sweep figures, on hand-built data whose counts are known by construction:
panels, titles, markers on top, axes, and the PNG's size."""

from __future__ import annotations

import struct
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
import pytest

from vlm_social_nav.eval import report, sweep
from vlm_social_nav.eval.record import EpisodeRecord, PedestrianStep, StepRecord
from vlm_social_nav.eval.suite import trajectory
from vlm_social_nav.types import DoorZone

matplotlib.use("Agg")
import matplotlib.pyplot as plt

# a corridor 20 m x 3 m: walls y = +-1.5 from x = 0 to 20
CORRIDOR = [[0.0, -1.5, 20.0, -1.5], [0.0, 1.5, 20.0, 1.5]]
# a 20 m x 20 m room
ROOM = [[0.0, 0.0, 20.0, 0.0], [20.0, 0.0, 20.0, 20.0], [20.0, 20.0, 0.0, 20.0], [0, 20, 0, 0]]


def episode(
    walls: list[list[float]],
    y: float = 0.0,
    collision_at: int | None = None,
    kind: str | None = None,
    outcome: str = "success",
) -> dict[str, Any]:
    """A trajectory dict (suite.trajectory's fields): the robot drives x = 1..19 at height y
    in 10 steps of 2 m, one person walks the other way at y = 1."""
    robot = [[1.0 + 2 * k, y] for k in range(10)]
    return {
        "robot": robot,
        "people": [[[19.0 - 2 * k, 1.0] for k in range(10)]],
        "walls": walls,
        "doors": [],
        "start": [1.0, y],
        "goal": [19.0, 0.0],
        "outcome": outcome,
        "collision_at": collision_at,
        "collision_kind": kind,
    }


def corridor_paths() -> dict[str, list[dict[str, Any]]]:
    """DWA: 3 episodes, one contact at step 4 and one near miss at step 6; BC: 2 clean
    episodes; vlm_social_nav: 1 episode with a wall contact at step 9."""
    return {
        "dwa": [
            episode(CORRIDOR, 0.2, 4, "person", "collision"),
            episode(CORRIDOR, -0.2, 6, "near_miss", "collision"),
            episode(CORRIDOR, 0.0),
        ],
        "bc": [episode(CORRIDOR, 0.5), episode(CORRIDOR, -0.5)],
        "vlm_social_nav": [episode(CORRIDOR, 0.0, 9, "wall", "collision")],
    }


def png_size(path: Path) -> tuple[int, int]:
    width, height = struct.unpack(">II", path.read_bytes()[16:24])
    return width, height


def by_gid(ax: Any, prefix: str) -> list[Any]:
    return [a for a in ax.get_lines() if (a.get_gid() or "").startswith(prefix)]


def test_corridor_panels_stack_one_per_policy_with_counts_in_titles() -> None:
    fig = report.trajectory_figure("Corridor", corridor_paths())
    axes = fig.get_axes()
    assert len(axes) == 3
    # stacked: same x position, going down
    x0s = [ax.get_position().x0 for ax in axes]
    y0s = [ax.get_position().y0 for ax in axes]
    assert x0s == pytest.approx([x0s[0]] * 3)
    assert y0s[0] > y0s[1] > y0s[2]
    titles = [ax.get_title(loc="left") for ax in axes]
    assert titles == [
        "DWA: 2 collisions / 3 (1 near miss), 1 success",
        "BC: 0 collisions / 2, 2 successes",
        "VLM-Social-Nav: 1 collision / 1, 0 successes",
    ]
    # shared axes: the map with 0.3 m margins (people and robot stay inside the walls)
    for ax in axes:
        assert ax.get_xlim() == pytest.approx((-0.3, 20.3))
        assert ax.get_ylim() == pytest.approx((-1.8, 1.8))
    plt.close(fig)


def test_collision_markers_sit_on_the_path_above_everything() -> None:
    fig = report.trajectory_figure("Corridor", corridor_paths())
    dwa, bc, vsn = fig.get_axes()
    contacts = by_gid(dwa, "collision:person")
    near = by_gid(dwa, "collision:near_miss")
    assert len(contacts) == 1 and len(near) == 1
    # step 4 of the y = 0.2 path: x = 1 + 2*4; step 6 of the y = -0.2 path: x = 13
    assert (contacts[0].get_xdata()[0], contacts[0].get_ydata()[0]) == (9.0, 0.2)
    assert (near[0].get_xdata()[0], near[0].get_ydata()[0]) == (13.0, -0.2)
    assert contacts[0].get_marker() == "X" and near[0].get_marker() == "^"
    assert by_gid(bc, "collision") == []
    wall = by_gid(vsn, "collision:wall")
    assert len(wall) == 1 and (wall[0].get_xdata()[0], wall[0].get_ydata()[0]) == (19.0, 0.0)
    for ax in (dwa, bc, vsn):
        below = [a.get_zorder() for a in ax.get_lines() if not (a.get_gid() or "").startswith("c")]
        for marker in by_gid(ax, "collision"):
            assert marker.get_zorder() > max(below)
        robot = by_gid(ax, "robot:")
        people = by_gid(ax, "person")
        assert robot and people
        assert all(p.get_alpha() <= 0.3 and p.get_zorder() < robot[0].get_zorder() for p in people)
    plt.close(fig)


def test_legend_is_outside_the_map_and_names_the_collision_kinds() -> None:
    fig = report.trajectory_figure("Corridor", corridor_paths())
    assert all(ax.get_legend() is None for ax in fig.get_axes())
    (legend,) = fig.legends
    labels = [t.get_text() for t in legend.get_texts()]
    assert labels[:3] == ["DWA", "BC", "VLM-Social-Nav"]
    assert "collision: touched a person" in labels
    assert "collision: touched a wall" in labels
    assert "collision: near miss" in labels
    fig.canvas.draw()
    box = legend.get_window_extent()
    for ax in fig.get_axes():
        assert box.y1 <= ax.get_window_extent().y0  # below every panel, overlapping none
    assert box.x0 >= 0 and box.x1 <= fig.bbox.width  # and not clipped at the sides
    plt.close(fig)


def test_corridor_png_follows_the_map_aspect(tmp_path: Path) -> None:
    out = tmp_path / "trajectories_corridor.png"
    report.plot_trajectories("Corridor", corridor_paths(), out)
    width, height = png_size(out)
    # 10 in x 110 dpi; height: 3 panels of (9.55 in * 3.6 / 20.6 = 1.669 in + 0.35 in title),
    # plus 0.45 in axis labels, 0.45 in suptitle, 0.55 in legend = 7.507 in
    assert width == 1100
    assert abs(height - 826) <= 1


def test_square_map_panels_side_by_side(tmp_path: Path) -> None:
    paths = {
        "dwa": [episode(ROOM, 5.0)],
        "vlm_social_nav": [episode(ROOM, 15.0)],
    }
    fig = report.trajectory_figure("Room", paths)
    a, b = fig.get_axes()
    assert a.get_position().y0 == pytest.approx(b.get_position().y0)
    assert a.get_position().x0 < b.get_position().x0
    plt.close(fig)
    out = tmp_path / "room.png"
    report.plot_trajectories("Room", paths, out)
    width, height = png_size(out)
    # panel: 9.55 / 2 = 4.775 in square (map 20.6 m x 20.6 m); height 4.775 + 0.35 + 1.45
    assert width == 1100 and abs(height - round(6.575 * 110)) <= 1


def test_door_zone_is_drawn_and_in_the_legend() -> None:
    ep = episode(CORRIDOR)
    ep["doors"] = [DoorZone(0, (10.0, 0.0), 1.0, np.pi / 2, 0.5)]
    fig = report.trajectory_figure("Door", {"dwa": [ep]})
    (ax,) = fig.get_axes()
    assert len(ax.patches) == 1
    assert "door zone" in [t.get_text() for t in fig.legends[0].get_texts()]
    plt.close(fig)


# -- suite.trajectory's judge fields ---------------------------------------------------------


def record_driving_into(person_x: float, n: int = 30) -> EpisodeRecord:
    """Robot (radius 0.2 m) drives +x at 0.5 m/s from x = 0, 0.1 s per step; a person
    (radius 0.25 m) stands at (person_x, 0): clearance at step k is person_x - 0.05 k - 0.45."""
    steps = [
        StepRecord(
            round(0.1 * k, 10),
            0.05 * k,
            0.0,
            0.0,
            0.5,
            0.0,
            0.5,
            0.0,
            [PedestrianStep(1, person_x, 0.0, 0.0, 0.0, 0.25)],
        )
        for k in range(n)
    ]
    return EpisodeRecord(
        scenario="hand_built",
        seed=0,
        policy="test",
        termination="timeout",
        dt=0.1,
        robot_radius=0.2,
        start=(0.0, 0.0),
        goal=(5.0, 0.0),
        goal_tolerance=0.3,
        timeout=60.0,
        expected="pass_right",
        steps=steps,
    )


def test_trajectory_carries_the_first_collision_and_the_outcome() -> None:
    # person at x = 1.52: clearance 1.07 - 0.05 k < 0.10 first at k = 20 (0.07 m), while the
    # robot drives at the person: a near miss (touching, <= 0, only from k = 22)
    path = trajectory(record_driving_into(1.52))
    assert path["collision_at"] == 20
    assert path["collision_kind"] == "near_miss"
    assert path["outcome"] == "collision"
    assert len(path["robot"]) == 30 and path["people"][0][0] == [1.52, 0.0]
    clear = trajectory(record_driving_into(9.0))
    assert clear["collision_at"] is None and clear["collision_kind"] is None
    assert clear["outcome"] == "timeout"


# -- the sweep plot --------------------------------------------------------------------------


def sweep_result() -> dict[str, Any]:
    """2 scenarios x latencies 0, 2 x wrong rates 0, 0.3, n = 3 per scenario cell: success
    3/3 everywhere except latency 2 (2/3), collisions 0/3 except scenario b at latency 2,
    rate 0.3 (1/3)."""
    cells = []
    for lat in (0.0, 2.0):
        for rate in (0.0, 0.3):
            pooled = {"s": 0, "c": 0}
            per = []
            for sc in ("a", "b"):
                s = 2 if lat == 2.0 else 3
                c = 1 if (sc, lat, rate) == ("b", 2.0, 0.3) else 0
                pooled["s"] += s
                pooled["c"] += c
                per.append(
                    {
                        "latency_s": lat,
                        "wrong_rate": rate,
                        "scenario": sc,
                        "n": 3,
                        "success_rate": 100 * s / 3,
                        "collision_rate": 100 * c / 3,
                    }
                )
            cells.append(
                {
                    "latency_s": lat,
                    "wrong_rate": rate,
                    "scenario": "all",
                    "n": 6,
                    "success_rate": 100 * pooled["s"] / 6,
                    "collision_rate": 100 * pooled["c"] / 6,
                }
            )
            cells += per
    return {
        "cells": cells,
        "wrong_answer_kind": "wrong_rate",
        "inner": "oracle",
        "runs": 3,
        "latencies": [0.0, 2.0],
        "wrong_rates": [0.0, 0.3],
        "scenarios": ["a", "b"],
    }


def test_sweep_has_a_panel_per_scenario_and_collisions_on_their_own_axis() -> None:
    fig = sweep.sweep_figure(sweep_result())
    axes = np.array(fig.get_axes()).reshape(2, 3)
    assert [ax.get_title() for ax in axes[0]] == [
        "a\n(n = 3 per point)",
        "b\n(n = 3 per point)",
        "all scenarios pooled\n(n = 6 per point)",
    ]
    # Wilson 95 % for 0/3: upper z^2 / (n + z^2) = 3.8415 / 6.8415 = 56.15 %; for 1/3 the
    # upper bound is 79.2 %; the collision row is scaled to the largest upper bound + 8 %
    bottom, top = axes[1, 0].get_ylim()
    assert top == pytest.approx(79.23 * 1.08, abs=0.05)
    assert bottom == pytest.approx(-0.04 * 79.23, abs=0.01)
    assert axes[0, 0].get_ylim() == pytest.approx((-3, 103))
    # one line per wrong rate in every panel, success values by construction
    lines = by_gid(axes[0, 0], "success_rate:")
    assert [ln.get_gid() for ln in lines] == ["success_rate:0", "success_rate:0.3"]
    assert list(lines[0].get_ydata()) == pytest.approx([100.0, 200 / 3])
    # the 95 % error bars: 3/3 gives Wilson n / (n + z^2) = 3 / 6.8415 = 43.85 % to 100 %;
    # 2/3: centre (2/3 + z^2/6) / (1 + z^2/3) = 57.31 %, half-width
    # z sqrt(2/27 + z^2/36) / (1 + z^2/3) = 36.54 %: 20.77 % to 93.85 %
    bars = next(c for c in axes[0, 0].collections if c.get_gid() == "ci95:success_rate:0")
    spans = [(seg[0][1], seg[1][1]) for seg in bars.get_segments()]
    assert spans == [
        pytest.approx((43.85, 100.0), abs=0.01),
        pytest.approx((20.77, 93.85), abs=0.01),
    ]
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["wrong answers: 0%", "wrong answers: 30%"]
    plt.close(fig)


def test_sweep_png_is_written(tmp_path: Path) -> None:
    out = tmp_path / "sweep.png"
    sweep.plot_sweep(sweep_result(), out)
    width, height = png_size(out)
    assert width == round((3.2 * 3 + 0.6) * 110) and height == round((2.6 * 2 + 1.1) * 110)
