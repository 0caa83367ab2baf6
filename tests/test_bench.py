"""The benchmark on 2 runs: every output file with the documented keys, and a rerun (with a
different number of worker processes) gives an identical results.json."""

from __future__ import annotations

import csv
import json

import pytest

from vlm_social_nav.eval import metrics as m
from vlm_social_nav.eval.report import table_markdown
from vlm_social_nav.eval.results_schema import SCHEMA_FILE, Results, schema_text
from vlm_social_nav.eval.suite import (
    COLUMN_GROUPS,
    PROTOCOL_METRICS,
    RATE_METRICS,
    BenchConfig,
    csv_columns,
    make_tasks,
    run_bench,
    summarize,
)

pytestmark = pytest.mark.slow
SCENARIOS = ("frontal_approach",)
POLICIES = ("dwa", "bc", "vlm_social_nav")


def _has_jsonschema() -> bool:
    import importlib.util

    return importlib.util.find_spec("jsonschema") is not None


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
                if name in RATE_METRICS:
                    continue
                if name == "door_conflict_time":  # the frontal approach has no door
                    assert name not in cell
                else:
                    assert name in cell and f"{name}_ci95" in cell
            # the protocol check of the frontal approach (pass_right), in %, and no other
            assert cell["kept_right_n"] <= 2 and 0 <= (cell["kept_right_rate"] or 0) <= 100
            assert not {"passed_behind_rate", "yielded_at_door_rate"} & set(cell)
            assert "questionnaire_proxy" in cell
    Results.model_validate(results)  # the documented schema (eval/results_schema.py)
    if _has_jsonschema():  # the test extra installs it: the JSON Schema file itself holds
        import jsonschema

        jsonschema.validate(results, json.loads(SCHEMA_FILE.read_text()))
    with (out / "episodes.csv").open() as f:
        header = next(csv.reader(f))
        f.seek(0)
        rows = list(csv.DictReader(f))
    assert len(rows) == len(SCENARIOS) * len(POLICIES) * 2
    # grouped: identifiers, outcome, safety, ..., questionnaire items then the proxy
    assert header[:10] == [
        "scenario",
        "policy",
        "seed",
        "outcome",
        "success",
        "collision",
        "timeout",
        "termination",
        "steps",
        "min_person_distance",
    ]
    assert header[-6:] == ["q1", "q2", "q3", "q4", "q5", "questionnaire_proxy"]
    assert header.index("vlm_queries") < header.index("q1")
    assert all(r["passed_behind"] == "" and r["yielded_at_door"] == "" for r in rows)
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
    cell = {"yielded_at_door_rate": 100.0, "yielded_at_door_n": 1}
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


def _row(seed, **values):
    row = {"scenario": "s", "policy": "p", "seed": seed, "success": 1.0, "collision": 0.0}
    row["timeout"] = 0.0
    return {**row, **values}


def test_a_cell_by_hand():
    nan = float("nan")
    rows = [
        _row(0, kept_right=1.0, passed_behind=1.0, min_person_distance=0.5),
        _row(1, kept_right=0.0, passed_behind=1.0, min_person_distance=1.0, success=0.0),
        _row(2, kept_right=nan, passed_behind=None, min_person_distance=nan, timeout=1.0),
    ]
    cell = summarize(rows, expected="pass_right")
    assert cell["n"] == 3
    assert cell["success_rate"] == 66.6667  # 2 of 3, in %, 6 significant digits
    assert cell["timeout_rate"] == 33.3333
    # kept right: defined in 2 episodes, 1 of them; Wilson 95%: centre 0.5, half-width
    # 1.96 * sqrt(0.25 / 2 + 1.96^2 / 16) / (1 + 1.96^2 / 2) = 0.405468
    assert cell["kept_right_rate"] == 50.0 and cell["kept_right_n"] == 2
    assert cell["kept_right_rate_ci95"] == [9.45312, 90.5469]
    assert "passed_behind_rate" not in cell  # the frontal approach asks for no crossing
    assert cell["min_person_distance"] == 0.75  # mean of the defined values
    crossing = summarize(rows, expected="pass_behind_or_stop")
    assert crossing["passed_behind_rate"] == 100.0 and crossing["passed_behind_n"] == 2
    assert "kept_right_rate" not in crossing and "door_conflict_time" not in crossing


def test_every_metric_has_a_column_group_a_unit_and_a_place():
    from vlm_social_nav.eval.results_schema import UNITS

    grouped = {k for group in COLUMN_GROUPS.values() for k in group}
    assert set(m.METRICS) <= grouped
    assert set(m.NUMERIC_METRICS) | {"questionnaire_proxy"} == set(UNITS)
    assert set(PROTOCOL_METRICS) <= set(m.METRICS)
    rows = [{"q2": 1, "scenario": "s", "new_metric": 1, "seed": 0, "policy": "p", "q10": 2}]
    assert csv_columns(rows) == ["scenario", "policy", "seed", "q2", "q10", "new_metric"]
    assert csv_columns([{"seed": 0, "latency_s": 1}], ("latency_s",)) == ["latency_s", "seed"]


def test_the_checked_in_schema_is_current():
    assert SCHEMA_FILE.read_text() == schema_text()
    schema = json.loads(SCHEMA_FILE.read_text())
    cell = schema["$defs"]["Cell"]["properties"]
    assert cell["kept_right_rate"]["unit"] == "%" and cell["min_person_distance"]["unit"] == "m"


def test_bench_suite_selects_the_packaged_scenarios(tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from vlm_social_nav.cli import app
    from vlm_social_nav.sim import scenario as scenario_module

    runner = CliRunner()
    bad = runner.invoke(app, ["bench", "--out", str(tmp_path), "--suite", "mine"])
    assert bad.exit_code == 2
    assert "--suite: unknown suite 'mine'; allowed are paper, francis, all" in bad.output
    # the suite's list, cut to its first scenario so that the bench stays small
    asked = []
    whole = scenario_module.suite_scenarios

    def first_of(suite):
        asked.append(suite)
        return whole(suite)[:1]

    monkeypatch.setattr(scenario_module, "suite_scenarios", first_of)
    common = ["--policies", "dwa", "--runs", "1", "--jobs", "1", "--no-video", "--no-print"]
    done = runner.invoke(
        app, ["bench", "--out", str(tmp_path / "f"), "--suite", "francis", *common]
    )
    assert done.exit_code == 0, done.output
    results = json.loads((tmp_path / "f" / "results.json").read_text())
    first_francis = whole("francis")[0]
    assert asked == ["francis"] and results["config"]["scenarios"] == [first_francis]
    from vlm_social_nav.sim.scenario import load_scenario

    assert load_scenario(first_francis).suite == "francis"
    # an explicit list replaces the suite's
    done = runner.invoke(
        app,
        [
            "bench",
            "--out",
            str(tmp_path / "e"),
            "--suite",
            "all",
            "--scenarios",
            "pedestrian_obstruction",
            *common,
        ],
    )
    assert done.exit_code == 0, done.output
    results = json.loads((tmp_path / "e" / "results.json").read_text())
    assert list(results["scenarios"]) == ["pedestrian_obstruction"]
    assert results["scenarios"]["pedestrian_obstruction"]["dwa"]["n"] == 1


def test_the_default_bench_suite_is_the_papers_four():
    from vlm_social_nav.eval import suite
    from vlm_social_nav.sim.scenario import suite_scenarios

    assert tuple(suite_scenarios("paper")) == suite.SCENARIOS == BenchConfig().scenarios


def test_set_render_env_fills_only_what_the_user_left_unset(monkeypatch):
    """Offscreen rendering and no hubs by default; a value the user set (MUJOCO_GL=osmesa
    here) is kept."""
    import os

    from vlm_social_nav.eval.suite import set_render_env

    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    for key in ("PYOPENGL_PLATFORM", "HF_HUB_OFFLINE", "YOLO_OFFLINE"):
        monkeypatch.delenv(key, raising=False)
    set_render_env()
    assert os.environ["MUJOCO_GL"] == "osmesa"
    assert os.environ["PYOPENGL_PLATFORM"] == "egl"
    assert os.environ["HF_HUB_OFFLINE"] == "1" and os.environ["YOLO_OFFLINE"] == "1"


def test_the_video_films_a_counted_episode(tmp_path):
    """One task per episode, video or not: the seed-0 episode of the filmed policy in each
    scenario carries the MP4's path (and size); no task runs an episode a second time."""
    scenarios = ("frontal_approach", "intersection")
    config = BenchConfig(scenarios=scenarios, policies=POLICIES, runs=3, video_size=(320, 160))
    tasks = make_tasks(config, tmp_path)
    assert len(tasks) == 2 * 3 * 3
    assert len({t["key"] for t in tasks}) == len(tasks)
    filmed = [t for t in tasks if "video" in t]
    assert [(t["scenario"], t["policy"], t["seed"]) for t in filmed] == [
        (sc, "vlm_social_nav", 0) for sc in scenarios
    ]
    assert [t["video"] for t in filmed] == [str(tmp_path / f"video_{sc}.mp4") for sc in scenarios]
    assert all(t["video_size"] == [320, 160] for t in filmed)
    assert not any(
        "video" in t for t in make_tasks(config.model_copy(update={"video": False}), tmp_path)
    )
    # a policy not in the bench films nothing
    other = config.model_copy(update={"video_policy": "vlm_social_nav_student"})
    assert not any("video" in t for t in make_tasks(other, tmp_path))
