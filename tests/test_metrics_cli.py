"""`vsn metrics EPISODE.json`: the judged outcome and every metric of one episode, the same as
the bench's episodes.csv row for that (scenario, policy, seed)."""

from __future__ import annotations

import csv
import json

import pytest
from typer.testing import CliRunner

from vlm_social_nav.cli import app
from vlm_social_nav.eval.suite import BenchConfig, make_tasks, run_bench
from vlm_social_nav.sim.world import WorldConfig

runner = CliRunner()


def _csv_text(value):
    """A value as episodes.csv writes it (6 significant digits, NaN/None empty)."""
    if value is None:
        return ""
    if isinstance(value, float):
        return str(float(f"{value:.6g}"))
    return str(value)


@pytest.mark.slow
def test_metrics_agrees_with_the_bench_for_every_episode(tmp_path):
    # frontal_gesture: dwa drives on (a gesture miss), vlm_social_nav stops -- both verdicts
    config = BenchConfig(
        scenarios=("frontal_gesture",),
        policies=("dwa", "vlm_social_nav"),
        runs=1,
        jobs=1,
        video=False,
    )
    run_bench(config, tmp_path / "bench")
    with (tmp_path / "bench" / "episodes.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2
    from vlm_social_nav.eval.runner import EpisodeRunner
    from vlm_social_nav.policies.base import make_policy

    # the bench writes no episode.json: run each of its tasks again (an episode is a pure
    # function of scenario, policy options and seed) and save the record as vsn run does
    for task in make_tasks(config, tmp_path):
        policy = make_policy(task["policy"], **task["options"])
        record = EpisodeRunner(task["scenario"], policy, WorldConfig(**task["world"])).run(
            task["seed"]
        )
        policy.close()
        path = tmp_path / f"{task['policy']}.json"
        record.save(path)
        result = runner.invoke(app, ["metrics", str(path), "--json"])
        assert result.exit_code == 0, result.output
        report = json.loads(result.output)
        row = next(r for r in rows if r["policy"] == task["policy"])
        assert list(report["metrics"]) == list(row)  # every column, in the CSV's order
        for key, value in report["metrics"].items():
            assert _csv_text(value) == row[key], key
        assert report["verdict"]["outcome"] == row["outcome"]
        assert report["verdict"]["reason"].startswith(row["outcome"])
        table = runner.invoke(app, ["metrics", str(path)])
        assert table.exit_code == 0
        assert f"judged: {report['verdict']['reason']}" in " ".join(table.output.split())
    outcomes = {r["policy"]: r["outcome"] for r in rows}
    assert outcomes["vlm_social_nav"] == "success"  # it stops for the gesture


def test_metrics_of_a_hand_built_episode():
    # a robot driving 0.5 m/s along x for 2 s to a goal 1 m ahead, nobody around
    from vlm_social_nav.cli.metrics import episode_report
    from vlm_social_nav.eval.record import EpisodeRecord, StepRecord

    steps = [
        StepRecord(t=0.1 * k, x=0.05 * k, y=0.0, theta=0.0, v=0.5, w=0.0, cmd_v=0.5, cmd_w=0.0)
        for k in range(21)
    ]
    record = EpisodeRecord(
        scenario="straight",
        seed=3,
        policy="dwa",
        termination="goal",
        dt=0.1,
        robot_radius=0.2,
        start=(0.0, 0.0),
        goal=(1.0, 0.0),
        goal_tolerance=0.05,
        timeout=10.0,
        expected="none",
        steps=steps,
    )
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "episode.json"
        record.save(path)
        report = episode_report(path)
    m = report["metrics"]
    assert report["verdict"]["outcome"] == "success"
    assert (m["scenario"], m["policy"], m["seed"], m["steps"]) == ("straight", "dwa", 3, 21)
    assert m["success"] == 1.0 and m["collision"] == 0.0
    assert m["path_length"] == pytest.approx(1.0)  # 20 steps of 0.05 m
    assert m["min_person_distance"] is None  # nobody: undefined, null in JSON


def test_metrics_errors_are_one_line(tmp_path):
    missing = runner.invoke(app, ["metrics", str(tmp_path / "nope.json")])
    assert missing.exit_code == 2 and "no such file" in missing.output
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    result = runner.invoke(app, ["metrics", str(bad)])
    assert result.exit_code == 2 and "not valid JSON" in result.output
    other = tmp_path / "other.json"
    other.write_text('{"scenarios": {}}')
    result = runner.invoke(app, ["metrics", str(other)])
    assert result.exit_code == 2 and "not an episode record" in result.output
    assert "Traceback" not in result.output
