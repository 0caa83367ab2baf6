"""provenance.py: what produced a result, with no wall-clock value in it; `vsn --version`; the
block in results.json, sweep.json and episode.json."""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from vlm_social_nav import provenance as p
from vlm_social_nav.cli import app


def test_command_line_writes_the_output_folder_as_out():
    argv = ["/venv/bin/vsn", "bench", "--out", "/tmp/a b", "--runs", "2"]
    assert p.command_line(argv) == "vsn bench --out OUT --runs 2"
    assert p.command_line(["vsn", "run", "--out=/x/y", "--seed", "3"]) == (
        "vsn run --out=OUT --seed 3"
    )
    # any other argument is quoted as a shell would need it
    assert p.command_line(["vsn", "bench", "--set", "a.b=x y"]) == "vsn bench --set 'a.b=x y'"


def test_config_hash_is_sha256_of_sorted_compact_json():
    # {"b": 1, "a": [1.5, null]} -> '{"a":[1.5,null],"b":1}'
    expected = hashlib.sha256(b'{"a":[1.5,null],"b":1}').hexdigest()
    assert p.config_hash({"b": 1, "a": [1.5, None]}) == expected
    assert p.config_hash({"a": [1.5, None], "b": 1}) == expected  # key order does not matter
    assert p.config_hash({"a": [1.5, None], "b": 2}) != expected


def _git(folder, *args):
    subprocess.run(["git", *args], cwd=folder, check=True, capture_output=True)


def test_git_state_of_a_checkout_clean_dirty_and_untracked(tmp_path):
    pkg = tmp_path / "src" / "pkg"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("x = 1\n")
    _git(tmp_path, "init", "-q")
    _git(tmp_path, "add", ".")
    _git(tmp_path, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "first")
    head = subprocess.run(
        ["git", "rev-parse", "HEAD"], cwd=tmp_path, capture_output=True, text=True, check=True
    ).stdout.strip()
    p.git_state.cache_clear()
    assert p.git_state(str(pkg)) == {"commit": head, "dirty": False}
    (tmp_path / "results").mkdir()  # an untracked output folder does not make it dirty
    (tmp_path / "results" / "r.json").write_text("{}")
    p.git_state.cache_clear()
    assert p.git_state(str(pkg)) == {"commit": head, "dirty": False}
    (pkg / "__init__.py").write_text("x = 2\n")
    p.git_state.cache_clear()
    assert p.git_state(str(pkg)) == {"commit": head, "dirty": True}
    p.git_state.cache_clear()


def test_no_commit_outside_a_checkout_or_for_an_untracked_package(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    p.git_state.cache_clear()
    assert p.git_state(str(pkg)) is None  # no repository at all
    _git(tmp_path, "init", "-q")  # a repository that does not track the package
    p.git_state.cache_clear()
    assert p.git_state(str(pkg)) is None
    p.git_state.cache_clear()


def test_the_block_names_package_machine_and_config():
    block = p.provenance({"runs": 2}, argv=["vsn", "bench", "--out", "d"])
    assert block["package"] == "vlm-social-nav"
    assert block["version"] == p.package_version()
    assert block["command"] == "vsn bench --out OUT"
    assert block["config_sha256"] == hashlib.sha256(b'{"runs":2}').hexdigest()
    assert set(block["machine"]) == {"cpu", "cores", "os", "python", "numpy", "mujoco"}
    assert block["machine"]["numpy"] and block["machine"]["mujoco"]
    # the same inputs give the same block: nothing in it is a clock
    assert p.provenance({"runs": 2}, argv=["vsn", "bench", "--out", "e"]) == block


def test_version_option_prints_version_and_platform():
    result = CliRunner().invoke(app, ["--version"])
    assert result.exit_code == 0
    first, second = result.output.splitlines()[:2]
    assert first.startswith(f"vlm-social-nav {p.package_version()}")
    assert second.startswith("Python ")
    git = p.git_state()
    if git is not None:
        assert git["commit"][:12] in first


def test_results_json_carries_provenance_of_its_config():
    from vlm_social_nav.eval.suite import BenchConfig, aggregate, config_identity

    config = BenchConfig(scenarios=("frontal_approach",), policies=("dwa",), runs=1)
    results = aggregate([], config)
    assert results["provenance"]["config_sha256"] == p.config_hash(config_identity(config))
    # jobs changes only the speed: the same hash; a policy option changes it
    faster = config.model_copy(update={"jobs": 7})
    assert p.config_hash(config_identity(faster)) == p.config_hash(config_identity(config))
    other = config.model_copy(update={"policy_options": {"dwa": {"planner": {"dt": 0.1}}}})
    assert p.config_hash(config_identity(other)) != p.config_hash(config_identity(config))


def test_episode_record_keeps_its_provenance_through_json(tmp_path):
    from vlm_social_nav.eval.record import EpisodeRecord

    record = EpisodeRecord(
        scenario="s",
        seed=0,
        policy="dwa",
        termination="goal",
        dt=0.1,
        robot_radius=0.2,
        start=(0.0, 0.0),
        goal=(1.0, 0.0),
        goal_tolerance=0.3,
        timeout=10.0,
        expected="none",
        provenance={"version": "0.1.0", "git": None},
    )
    record.save(tmp_path / "episode.json")
    assert EpisodeRecord.load(tmp_path / "episode.json").provenance == record.provenance
    old = record.to_dict()
    del old["provenance"]  # an episode.json written before provenance was kept
    assert EpisodeRecord.from_dict(old).provenance == {}


@pytest.mark.slow
def test_vsn_run_writes_the_same_episode_json_into_two_folders(tmp_path):
    # the real command (its argv is what provenance records), run twice into two folders
    vsn = Path(sys.executable).with_name("vsn")
    args = [str(vsn), "run", "--scenario", "frontal_gesture", "--policy", "dwa", "--seed", "0"]
    for name in ("a", "b"):
        subprocess.run([*args, "--out", str(tmp_path / name)], check=True, capture_output=True)
    first = (tmp_path / "a" / "episode.json").read_bytes()
    assert first == (tmp_path / "b" / "episode.json").read_bytes()
    block = json.loads(first)["provenance"]
    assert block["command"] == (
        "vsn run --scenario frontal_gesture --policy dwa --seed 0 --out OUT"
    )
    assert block["config_sha256"] and block["machine"]["cpu"]
