"""The benchmark on 2 runs: every output file with the documented keys, and a rerun (with a
different number of worker processes) gives an identical results.json."""

from __future__ import annotations

import csv
import json

import pytest

from vlm_social_nav.eval import metrics as m
from vlm_social_nav.eval.report import table_markdown
from vlm_social_nav.eval.suite import BenchConfig, run_bench

pytestmark = pytest.mark.slow
SCENARIOS = ("frontal_approach",)
POLICIES = ("dwa", "bc", "vlm_social_nav")


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    config = BenchConfig(scenarios=SCENARIOS, policies=POLICIES, runs=2, jobs=2, video=True)
    run_bench(config, out)
    return out


def test_every_file_with_its_keys(first_run):
    out = first_run
    results = json.loads((out / "results.json").read_text())
    assert set(results["scenarios"]) == set(SCENARIOS)
    for sc in SCENARIOS:
        assert set(results["scenarios"][sc]) == set(POLICIES)
        for pol in POLICIES:
            cell = results["scenarios"][sc][pol]
            assert cell["n"] == 2
            for key in ("success_rate", "collision_rate", "timeout_rate"):
                assert cell[key] in (0.0, 50.0, 100.0)
            for name in m.NUMERIC_METRICS:
                if name not in ("success", "collision", "timeout"):
                    assert name in cell and f"{name}_ci95" in cell
            assert "questionnaire_proxy" in cell
    with (out / "episodes.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(SCENARIOS) * len(POLICIES) * 2
    assert {
        "scenario",
        "policy",
        "seed",
        "termination",
        "outcome",
        "questionnaire_proxy",
        *m.NUMERIC_METRICS,
    } <= set(rows[0])
    table = (out / "table.md").read_text()
    assert "paper, real robot" in table and "PROXY" in table
    assert "38.10 / 42.86" in (
        table_markdown(
            {
                "scenarios": {"frontal_approach": {}},
                "config": {"policies": ["bc"], "runs": 2, "vlm": "oracle"},
            }
        )
    )
    for sc in SCENARIOS:
        assert (out / f"trajectories_{sc}.png").stat().st_size > 1000
        assert (out / f"video_{sc}.mp4").stat().st_size > 1000
    timing = json.loads((out / "timing.json").read_text())
    assert timing["episodes"] == 6 and timing["videos"] == 1
    assert not list(out.glob(".*partial*"))


def test_rerun_gives_identical_results(first_run, tmp_path):
    config = BenchConfig(scenarios=SCENARIOS, policies=POLICIES, runs=2, jobs=1, video=False)
    run_bench(config, tmp_path)
    assert (tmp_path / "results.json").read_bytes() == (first_run / "results.json").read_bytes()
    assert (tmp_path / "episodes.csv").read_bytes() == (first_run / "episodes.csv").read_bytes()


def test_sweep_writes_its_files(tmp_path):
    from vlm_social_nav.eval.sweep import SweepConfig, faulty_spec, run_sweep

    config = SweepConfig(
        scenarios=("frontal_gesture",), latencies=(0.0, 5.0), wrong_rates=(0.0, 0.3), runs=1, jobs=2
    )
    result = run_sweep(config, tmp_path)
    pooled = [c for c in result["cells"] if c["scenario"] == "all"]
    assert len(pooled) == 4 and all(c["n"] == 1 for c in pooled)
    for name in ("sweep.json", "sweep.csv", "sweep.md", "sweep.png"):
        assert (tmp_path / name).stat().st_size > 100
    assert result["wrong_answer_kind"] in ("wrong_rate", "nonsense_rate")
    assert (
        faulty_spec("oracle", 2.0, 0.1, 7, "nonsense_rate")
        == "faulty:oracle?latency_s=2&nonsense_rate=0.1&seed=7"
    )


def test_cli_rejects_bad_input(tmp_path):
    from typer.testing import CliRunner

    from vlm_social_nav.cli import app

    runner = CliRunner()
    bad = runner.invoke(app, ["bench", "--out", str(tmp_path), "--policies", "dwa,nope"])
    assert bad.exit_code == 2 and "unknown policy 'nope'" in bad.output
    bad = runner.invoke(app, ["sweep", "--out", str(tmp_path), "--wrong-rates", "0,2"])
    assert bad.exit_code == 2 and "[0, 1]" in bad.output
    bad = runner.invoke(app, ["bc", "train", str(tmp_path), "--out", str(tmp_path / "m.txt")])
    assert bad.exit_code == 2 and ".pt or .npz" in bad.output


def test_a_scenario_file_is_reported_under_its_name(tmp_path):
    from vlm_social_nav.eval.suite import scenario_name
    from vlm_social_nav.sim.scenario import SCENARIO_DIR

    copy = tmp_path / "my_copy.yaml"
    copy.write_text((SCENARIO_DIR / "frontal_approach.yaml").read_text())
    assert scenario_name(str(copy)) == "frontal_approach"


def test_policy_options_follow_each_policys_options_model():
    from vlm_social_nav.eval.suite import policy_options

    assert policy_options("vlm_social_nav", "oracle", "w.npz") == {"vlm": "oracle"}
    assert policy_options("dwa", "oracle", "w.npz") == {}  # no vlm, no bc_weights field
    assert policy_options("bc", "oracle", "w.npz") == {"bc_weights": "w.npz"}
    assert policy_options("bc", "oracle", None) == {}  # the packaged default model


def test_table_labels_and_checks_come_from_the_scenario_file(tmp_path):
    from vlm_social_nav.sim.scenario import SCENARIO_DIR

    # a copy of the doorway scene under another name: its title and its expected behaviour
    # (yield_at_door) decide the label and the check shown; the paper's figures, keyed by the
    # paper's scene names, are not shown for it
    text = (SCENARIO_DIR / "narrow_doorway.yaml").read_text()
    copy = tmp_path / "my_door.yaml"
    copy.write_text(
        text.replace("name: narrow_doorway", "name: my_door").replace(
            "title: Narrow doorway", "title: My door"
        )
    )
    cell = {"kept_right": 1.0, "passed_behind": 0.0, "yielded_at_door": 1.0}
    table = table_markdown(
        {
            "scenarios": {"my_door": {"dwa": cell}},
            "config": {"scenarios": [str(copy)], "policies": ["dwa"], "runs": 1, "vlm": "oracle"},
        }
    )
    assert "### My door" in table
    assert "stayed out of the door zone" in table
    assert "kept right" not in table and "passed behind" not in table
    assert "| My door | – / – | – |" in table
