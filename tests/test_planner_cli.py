"""`vsn plan-demo` and `vsn bench-planner` (typer CliRunner, small settings)."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from vlm_social_nav.cli import app

runner = CliRunner()


def test_plan_demo_writes_the_png_and_the_summary(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    result = runner.invoke(app, ["plan-demo", "--out", str(out)])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["reached"] is True and summary["collided"] is False
    assert summary["steps"] > 0 and summary["median_ms_per_plan"] > 0
    png = (out / "plan_demo.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert sorted(p.name for p in out.iterdir()) == ["plan_demo.png", "summary.json"]


def test_plan_demo_takes_a_config_file(tmp_path: Path) -> None:
    config = tmp_path / "dwa.yaml"
    config.write_text("limits:\n  max_speed: 0.4\nv_samples: 11\n")
    result = runner.invoke(
        app, ["plan-demo", "--out", str(tmp_path / "o"), "--config", str(config)]
    )
    assert result.exit_code == 0, result.output
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["reached"] is True


def test_plan_demo_bad_config_names_the_file_and_field_and_writes_nothing(tmp_path: Path) -> None:
    config = tmp_path / "bad.json"
    config.write_text('{"v_samples": 21, "w_sample": 5}')
    out = tmp_path / "o"
    result = runner.invoke(app, ["plan-demo", "--out", str(out), "--config", str(config)])
    assert result.exit_code == 2
    assert "bad.json" in result.output and "w_sample" in result.output
    assert not out.exists()


FAKE_TEXTBOOK = """
import numpy as np
from vlm_social_nav.planner import textbook

class Config:
    def __init__(self):
        self.ob = textbook.TextbookProblem().obstacles
        self.dt = 0.1

config = Config()

def motion(x, u, dt):
    return np.array(textbook.step_state(list(x), u[0], u[1], dt))

def dwa_control(x, config, goal, ob):
    (v, w), _ = textbook.plan(list(x), textbook.TextbookProblem())
    return [v, w], np.array([x])
"""


def test_bench_planner_prints_one_json_object(tmp_path: Path) -> None:
    fake = tmp_path / "dynamic_window_approach.py"
    fake.write_text(FAKE_TEXTBOOK)
    result = runner.invoke(
        app,
        ["bench-planner", "--runs", "1", "--states", "2", "--repeats", "1",
         "--textbook", str(fake), "--out", str(tmp_path / "bench.json")],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert report == json.loads((tmp_path / "bench.json").read_text())
    default = report["default_360_points"]
    assert default["obstacle_points"] == 360 and default["candidates"] == 21 * 41
    assert default["median_ms"] > 0 and default["p90_ms"] >= default["median_ms"]
    book = report["textbook_problem"]
    assert book["textbook_loop"]["source"].startswith("our own")
    assert book["textbook_loop"]["candidates_median"] > 0
    assert "textbook_original" in book and book["speedup_per_candidate_vs_original"] > 0
    assert (
        report["distance_methods"]["grid_max_error_m"]
        <= (report["distance_methods"]["grid_error_bound_m"])
    )


def test_bench_planner_rejects_a_missing_textbook_file(tmp_path: Path) -> None:
    result = runner.invoke(
        app, ["bench-planner", "--runs", "1", "--states", "1", "--repeats", "1",
              "--textbook", str(tmp_path / "nope.py")],
    )  # fmt: skip
    assert result.exit_code == 2
    assert "nope.py" in result.output
