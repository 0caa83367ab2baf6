"""`vsn run` and `vsn scenarios`: files written, clean one-line errors."""

from __future__ import annotations

import json

import imageio.v2 as imageio
import pytest
import yaml
from typer.testing import CliRunner

from vlm_social_nav.cli import app
from vlm_social_nav.eval.record import EpisodeRecord
from vlm_social_nav.sim.scenario import load_scenario

runner = CliRunner()


@pytest.fixture
def short_scenario(tmp_path):
    """frontal_approach cut to 1.5 s, as a user's YAML file."""
    data = load_scenario("frontal_approach").model_dump(mode="json", exclude_none=True)
    data.update(name="short_approach", timeout=1.5)
    path = tmp_path / "short.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_run_writes_episode_json_and_timing(tmp_path):
    out = tmp_path / "run"
    result = runner.invoke(
        app,
        [
            "run",
            "--scenario",
            "frontal_approach",
            "--policy",
            "dwa",
            "--seed",
            "3",
            "--out",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output
    record = EpisodeRecord.load(out / "episode.json")
    assert (record.scenario, record.policy, record.seed) == ("frontal_approach", "dwa", 3)
    assert record.termination in result.output
    assert json.loads((out / "timing.json").read_text())["steps"] == len(record.steps)
    assert not (out / "episode.mp4").exists()


def test_run_with_video_on_a_short_user_scenario(tmp_path, short_scenario):
    out = tmp_path / "video"
    result = runner.invoke(
        app,
        [
            "run",
            "--scenario",
            str(short_scenario),
            "--policy",
            "vlm_social_nav",
            "--vlm",
            "oracle",
            "--seed",
            "0",
            "--out",
            str(out),
            "--video",
        ],
    )
    assert result.exit_code == 0, result.output
    record = EpisodeRecord.load(out / "episode.json")
    assert record.scenario == "short_approach" and record.termination == "timeout"
    assert "timeout: goal not reached in 1.5 s" in result.output
    frames = list(imageio.get_reader(out / "episode.mp4").iter_data())
    assert len(frames) == len(record.steps)
    assert sorted(p.name for p in out.iterdir()) == ["episode.json", "episode.mp4", "timing.json"]


def test_run_prints_the_judged_outcome_not_the_worlds_termination(tmp_path):
    # plain DWA drives past the gesturing person to the goal: the world ends the episode at
    # the goal, the judge calls it a failure (as Table I counts it)
    out = tmp_path / "gesture"
    args = ["run", "--scenario", "frontal_gesture", "--policy", "dwa", "--seed", "0"]
    result = runner.invoke(app, [*args, "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "failure: did not stop for the gesture" in result.output
    assert "episode ended by goal" in result.output
    assert EpisodeRecord.load(out / "episode.json").termination == "goal"


def test_same_command_same_episode_json(tmp_path, short_scenario):
    args = ["run", "--scenario", str(short_scenario), "--policy", "vlm_social_nav", "--seed", "4"]
    for name in ("a", "b"):
        assert runner.invoke(app, [*args, "--out", str(tmp_path / name)]).exit_code == 0
    assert (tmp_path / "a" / "episode.json").read_bytes() == (
        tmp_path / "b" / "episode.json"
    ).read_bytes()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--scenario", "no_such_place"], "unknown scenario"),
        (["--scenario", "frontal_approach", "--policy", "teleport"], "--policy"),
        (["--scenario", "frontal_approach", "--vlm", "oracle"], "--vlm applies"),
        (["--scenario", "frontal_approach", "--rules", "left-hand"], "--rules applies"),
        (
            ["--scenario", "frontal_approach", "--policy", "vlm_social_nav", "--vlm", "gpt:4"],
            "unknown VLM spec",
        ),
    ],
)
def test_errors_are_one_line_without_traceback(tmp_path, args, message):
    result = runner.invoke(app, ["run", *args, "--out", str(tmp_path / "x")])
    assert result.exit_code == 2
    assert message in result.output
    assert "Traceback" not in result.output
    assert not (tmp_path / "x").exists()


def test_bad_scenario_file_names_the_field(tmp_path):
    bad = tmp_path / "bad.yaml"
    data = load_scenario("frontal_approach").model_dump(mode="json", exclude_none=True)
    data["timeout"] = -3
    bad.write_text(yaml.safe_dump(data))
    result = runner.invoke(app, ["run", "--scenario", str(bad), "--out", str(tmp_path / "x")])
    assert result.exit_code == 2
    assert "timeout" in result.output and "Traceback" not in result.output


def test_scenarios_lists_the_four_of_the_paper():
    result = runner.invoke(app, ["scenarios", "--json"])
    assert result.exit_code == 0
    rows = {r["name"]: r for r in json.loads(result.output)}
    for name in ("frontal_approach", "frontal_gesture", "intersection", "narrow_doorway"):
        assert rows[name]["expected"] and rows[name]["timeout"] > 0
    table = runner.invoke(app, ["scenarios"])
    assert table.exit_code == 0 and "frontal_gesture" in table.output


def test_rules_policy_and_world_config_files(tmp_path, short_scenario):
    (tmp_path / "policy.yaml").write_text("planner: {dt: 0.2}\nadvisor: {min_interval_s: 0.5}\n")
    (tmp_path / "world.yaml").write_text("dt: 0.2\ncamera: {fovy: 94}\n")
    out = tmp_path / "configured"
    result = runner.invoke(
        app,
        [
            "run",
            "--scenario",
            "frontal_approach",
            "--policy",
            "vlm_social_nav",
            "--rules",
            "left-hand",
            "--reflexes",
            "off",  # the oracle's own answers (the approach reflex would keep left first)
            "--policy-config",
            str(tmp_path / "policy.yaml"),
            "--world-config",
            str(tmp_path / "world.yaml"),
            "--out",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output
    record = EpisodeRecord.load(out / "episode.json")
    assert record.dt == 0.2 and record.steps[1].t == pytest.approx(0.2)
    answers = {e.answer for s in record.steps for e in s.queries}
    assert "Move left with slow down" in answers  # the oracle keeps left too


@pytest.mark.parametrize(
    ("content", "option", "message"),
    [
        ("advisor: {bogus: 1}\n", "--policy-config", "bogus"),
        ("- a list\n", "--policy-config", "expected a mapping"),
        ("camera: {fovy: 500}\n", "--world-config", "camera.fovy"),
        ("key: [unclosed\n", "--world-config", "not valid YAML"),
    ],
)
def test_bad_config_files_name_the_file_and_field(tmp_path, content, option, message):
    path = tmp_path / "config.yaml"
    path.write_text(content)
    result = runner.invoke(
        app,
        [
            "run",
            "--scenario",
            "frontal_approach",
            "--policy",
            "vlm_social_nav",
            option,
            str(path),
            "--out",
            str(tmp_path / "x"),
        ],
    )
    assert result.exit_code == 2
    assert message in result.output and "config.yaml" in result.output
    assert "Traceback" not in result.output


def test_world_and_planner_periods_must_agree(tmp_path):
    (tmp_path / "world.yaml").write_text("dt: 0.2\n")
    result = runner.invoke(
        app,
        [
            "run",
            "--scenario",
            "frontal_approach",
            "--world-config",
            str(tmp_path / "world.yaml"),
            "--out",
            str(tmp_path / "x"),
        ],
    )
    assert result.exit_code == 2 and "dt" in result.output
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize(
    ("policy", "flag", "value", "owners"),
    [
        ("dwa", "--vlm", "oracle", "vlm_social_nav"),
        ("bc", "--rules", "left-hand", "vlm_social_nav or vlm_social_nav_student"),
    ],
)
def test_a_flag_the_policy_has_no_option_for_is_refused(tmp_path, policy, flag, value, owners):
    """--vlm sets the `vlm` option (vlm_social_nav's; the student policy has `student`
    instead), --rules the `prompt` (both VLM-Social-Nav policies have it)."""
    args = ["run", "--scenario", "frontal_approach", "--policy", policy, flag, value]
    result = runner.invoke(app, [*args, "--out", str(tmp_path / "x")])
    assert result.exit_code == 2
    expected = f"error: {flag} applies to --policy {owners} only, not {policy!r}"
    assert result.output.strip().splitlines() == [expected]  # one line, no traceback
    assert not (tmp_path / "x").exists()


def test_scenarios_show_their_suite_and_filter_by_it():
    rows = json.loads(runner.invoke(app, ["scenarios", "--json"]).output)
    suites = {r["name"]: r["suite"] for r in rows}
    assert suites["frontal_approach"] == "paper" and suites["open_crowd"] == "other"
    assert suites["group_walking_pair"] == "francis"
    group = next(r for r in rows if r["name"] == "group_standing_three")
    assert group["pedestrians"] == 3  # its group's members count as people
    francis = json.loads(runner.invoke(app, ["scenarios", "--suite", "francis", "--json"]).output)
    assert francis and {r["suite"] for r in francis} == {"francis"}
    assert len(francis) == sum(s == "francis" for s in suites.values())
    table = runner.invoke(app, ["scenarios", "--suite", "paper"])
    assert table.exit_code == 0 and "suite" in table.output and "open_crowd" not in table.output
    bad = runner.invoke(app, ["scenarios", "--suite", "nope"])
    assert bad.exit_code == 2 and "allowed are paper, francis, all" in bad.output
