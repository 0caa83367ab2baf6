"""`vsn distill collect / eval / train` (cli/distill.py): the commands run the library, print
one JSON line or report, and every bad input is one line on stderr with exit 2, before
anything is written."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
from typer.testing import CliRunner

from vlm_social_nav.cli import app
from vlm_social_nav.cli.distill import parse_names, parse_seeds
from vlm_social_nav.distill.dataset import read_manifest

runner = CliRunner()
# a short episode that still asks (see test_distill_collect.py): narrow_doorway, 3 s
TINY = ["--scenarios", "narrow_doorway", "--seeds", "0", "--timeout", "3"]


def one_error_line(result, *needles: str) -> None:
    """Exit 2 and a single line on stderr starting with 'error:' and naming each needle."""
    assert result.exit_code == 2, result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error:")
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


def test_parse_seeds() -> None:
    """A..B includes both ends; lists and single seeds; anything else is one error naming
    --seeds."""
    assert parse_seeds("0..5") == [0, 1, 2, 3, 4, 5]
    assert parse_seeds("3..3") == [3]
    assert parse_seeds("7") == [7]
    assert parse_seeds("1,4, 2") == [1, 4, 2]
    for bad in ("5..3", "a..b", "1.5", "", ",", "1..", "x"):
        with pytest.raises(ValueError, match="--seeds"):
            parse_seeds(bad)
    with pytest.raises(ValueError, match=r"--random-scenes 'x': give A\.\.B"):
        parse_seeds("x", "--random-scenes")
    assert parse_names(" a, b ,", "--x") == ["a", "b"]
    with pytest.raises(ValueError, match="--x ' , ': no name given"):
        parse_names(" , ", "--x")


@pytest.fixture(scope="module")
def collected(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("cli") / "ds"
    result = runner.invoke(app, ["distill", "collect", "--out", str(out), *TINY])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    samples = read_manifest(out)
    assert summary["out"] == str(out) and summary["episodes"] == 1
    assert summary["samples"] == summary["labelled"] == len(samples) > 0
    return out


def test_collect_refuses_existing_output_unless_force(collected: Path) -> None:
    """A second collect into the same folder: one line naming it; --force replaces it."""
    before = (collected / "manifest.jsonl").read_bytes()
    result = runner.invoke(app, ["distill", "collect", "--out", str(collected), *TINY])
    one_error_line(result, str(collected), "--force")
    forced = runner.invoke(app, ["distill", "collect", "--out", str(collected), *TINY, "--force"])
    assert forced.exit_code == 0, forced.output
    assert (collected / "manifest.jsonl").read_bytes() == before  # deterministic


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["--seeds", "9..1"], ["--seeds '9..1'"]),
        (["--scenarios", "no_such_place"], ["no_such_place"]),
        (["--scenarios", ","], ["--scenarios"]),
        (
            ["--timeout", "-1", "--scenarios", "narrow_doorway"],
            ["--timeout -1.0: must be a positive"],
        ),
        (["--timeout", "nan", "--scenarios", "narrow_doorway"], ["--timeout nan"]),
        (["--teacher", "nonsense:x", *TINY], ["nonsense:x"]),
        (["--bag", "some.bag"], ["--bag some.bag does not exist"]),
        (["--bag", ".", "--teacher", "replay:x.jsonl"], ["--weights"]),
        (["--bag", ".", "--pose-weights", "p.pt"], ["--teacher oracle"]),
        (["--bag", ".", "--scenarios", "crowd"], ["--scenarios and --bag: give one source"]),
        (["--random-scenes", "4..2"], ["--random-scenes '4..2'"]),
        (["--random-scenes", "-3"], ["--random-scenes '-3': indices must be >= 0"]),
        (["--random-scenes", ","], ["--random-scenes ',': none given"]),
    ],
)
def test_collect_bad_input_one_line(tmp_path: Path, args: list[str], needles: list[str]) -> None:
    """Bad options: one line naming them, exit 2, no output folder (nor temp folder)."""
    result = runner.invoke(app, ["distill", "collect", "--out", str(tmp_path / "ds"), *args])
    one_error_line(result, *needles)
    assert list(tmp_path.iterdir()) == []


def test_collect_policy_config_errors(tmp_path: Path) -> None:
    """--policy-config: a field the policy rejects, or 'vlm', is one line naming the file."""
    config = tmp_path / "p.yaml"
    config.write_text("advisor: {min_interval_s: -1}\n")
    out = ["distill", "collect", "--out", str(tmp_path / "ds"), *TINY]
    one_error_line(
        runner.invoke(app, [*out, "--policy-config", str(config)]), "p.yaml", "min_interval_s"
    )
    config.write_text("vlm: openai:gpt-4o\n")
    one_error_line(
        runner.invoke(app, [*out, "--policy-config", str(config)]), "p.yaml", "--teacher"
    )
    assert not (tmp_path / "ds").exists()


def test_collect_policy_config_applies(tmp_path: Path, collected: Path) -> None:
    """--policy-config reaches the advisor: with min_interval_s 2.5 s and no refresh, fewer
    queries are asked than with the defaults (min 1 s) in the same 3 s episode, and the
    config is kept in dataset.json."""
    config = tmp_path / "p.yaml"
    config.write_text("advisor: {min_interval_s: 2.5, refresh_after_s: null}\n")
    out = tmp_path / "ds"
    result = runner.invoke(
        app, ["distill", "collect", "--out", str(out), *TINY, "--policy-config", str(config)]
    )
    assert result.exit_code == 0, result.output
    spaced = read_manifest(out)
    assert 0 < len(spaced) < len(read_manifest(collected))
    times = [s.t for s in spaced]
    assert all(b - a >= 2.5 - 1e-9 for a, b in itertools.pairwise(times))
    data = json.loads((out / "dataset.json").read_text())
    assert data["config"]["policy_options"]["advisor"]["min_interval_s"] == 2.5


def test_collect_out_is_a_file(tmp_path: Path) -> None:
    (tmp_path / "f").write_text("x")
    result = runner.invoke(app, ["distill", "collect", "--out", str(tmp_path / "f"), *TINY])
    one_error_line(result, "is a file")


def test_collect_from_query_log(tmp_path: Path) -> None:
    """--query-log: a log with one answered, logged frame -> a one-sample dataset; with
    --scenarios as well: one line (one source)."""
    (tmp_path / "q.images").mkdir()
    iio.imwrite(tmp_path / "q.images" / "a.png", np.zeros((4, 6, 3), np.uint8), extension=".png")
    record = {
        "t": 1.0,
        "prompt": "- linear velocity: 0.20",
        "answer": "Move right with slow down",
        "image_file": "q.images/a.png",
        "backend": "openai:gpt-4o",
    }
    (tmp_path / "q.jsonl").write_text(json.dumps(record) + "\n")
    out = tmp_path / "ds"
    result = runner.invoke(
        app, ["distill", "collect", "--out", str(out), "--query-log", str(tmp_path / "q.jsonl")]
    )
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout.strip().splitlines()[-1])["labelled"] == 1
    (sample,) = read_manifest(out)
    assert (sample.direction, sample.speed, sample.v) == ("right", "slow down", 0.2)
    both = runner.invoke(
        app,
        ["distill", "collect", "--out", str(tmp_path / "ds2"), "--query-log",
         str(tmp_path / "q.jsonl"), "--scenarios", "crowd"],
    )  # fmt: skip
    one_error_line(both, "--scenarios and --query-log: give one source")
    missing = runner.invoke(
        app, ["distill", "collect", "--out", str(tmp_path / "ds3"), "--query-log", "nope.jsonl"]
    )
    one_error_line(missing, "nope.jsonl")
    assert not (tmp_path / "ds3").exists()


def test_eval_oracle_on_its_own_dataset(collected: Path, tmp_path: Path) -> None:
    """`vsn distill eval DIR --vlm oracle`: agreement 1.0 as JSON on stdout, the same report
    in --out."""
    out = tmp_path / "report.json"
    result = runner.invoke(
        app, ["distill", "eval", str(collected), "--vlm", "oracle", "--out", str(out)]
    )
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert report["agreement"] == report["direction"] == report["speed"] == 1.0
    assert report["n"] == len(read_manifest(collected))
    assert json.loads(out.read_text()) == report


def test_eval_bad_dataset_one_line(tmp_path: Path, collected: Path) -> None:
    """A folder without a manifest, a bad JSON line, a corrupt frame, a bad spec: one line
    naming the file (and line), exit 2."""
    result = runner.invoke(app, ["distill", "eval", str(tmp_path), "--vlm", "oracle"])
    one_error_line(result, str(tmp_path / "manifest.jsonl"))
    bad = tmp_path / "bad"
    bad.mkdir()
    lines = (collected / "manifest.jsonl").read_text().splitlines()
    (bad / "manifest.jsonl").write_text(lines[0] + "\n{oops\n")
    one_error_line(
        runner.invoke(app, ["distill", "eval", str(bad), "--vlm", "oracle"]),
        f"{bad / 'manifest.jsonl'}:2: not JSON",
    )
    (bad / "manifest.jsonl").write_text(lines[0] + "\n")
    first = read_manifest(bad)[0]
    (bad / first.image).parent.mkdir()
    (bad / first.image).write_bytes(b"not a png")
    one_error_line(
        runner.invoke(app, ["distill", "eval", str(bad), "--vlm", "oracle"]),
        str(bad / first.image),
    )
    one_error_line(
        runner.invoke(app, ["distill", "eval", str(collected), "--vlm", "nonsense:x"]),
        "nonsense:x",
    )


def test_train_without_dataset_one_line(tmp_path: Path) -> None:
    """`vsn distill train` on a folder that is not there: one line, before training starts."""
    result = runner.invoke(
        app, ["distill", "train", str(tmp_path / "nope"), "--out", str(tmp_path / "s.pt")]
    )
    one_error_line(result, str(tmp_path / "nope"))
    assert not (tmp_path / "s.pt").exists()


def test_collect_bag_command(tmp_path: Path, tiny_yolo_weights: dict[str, str]) -> None:
    """`--bag` runs the replay-bag path with the --policy-config options (a `replay:`
    teacher answering in file order, every person box a cue, the detector's conf as in
    test_replay_bag): exit 0, one JSON line whose
    counts are those of the dataset written; missing weights: one line naming them, no
    folder."""
    from test_replay_bag import write_bag
    from vlm_social_nav.data.bags import TopicMap

    write_bag(tmp_path / "b", "ros2", TopicMap(), compressed=False)
    log = tmp_path / "teacher.jsonl"
    log.write_text('{"key": "k", "answer": "Move right with slow down"}\n')
    config = tmp_path / "policy.yaml"
    config.write_text(
        "vlm_options: {match: order}\nadvisor: {min_person_height_px: 0.0, min_score: 0.0}\n"
        "detector_options: {conf: 0.0001}\n"
    )
    out = tmp_path / "ds"
    args = ["distill", "collect", "--out", str(out), "--bag", str(tmp_path / "b"),
            "--teacher", f"replay:{log}", "--imgsz", "320", "--device", "cpu",
            "--policy-config", str(config)]  # fmt: skip
    result = runner.invoke(app, [*args, "--pose-weights", tiny_yolo_weights["pose"]])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    data = json.loads((out / "dataset.json").read_text())
    samples = read_manifest(out)
    assert summary["bags"] == 1 and summary["samples"] == len(samples) == data["queries"] > 0
    assert summary["failed"] == 0
    assert {(s.direction, s.speed) for s in samples} == {("right", "slow down")}
    missing = runner.invoke(
        app, [*args[:3], str(tmp_path / "ds2"), *args[4:], "--weights", str(tmp_path / "y.pt")]
    )
    one_error_line(missing, "y.pt")
    assert not (tmp_path / "ds2").exists()


def test_collect_random_scenes_alone(tmp_path: Path) -> None:
    """--random-scenes alone plays the generated scenes only (no packaged scenario)."""
    out = tmp_path / "ds"
    args = ["--random-scenes", "2", "--seeds", "0", "--timeout", "3"]
    result = runner.invoke(app, ["distill", "collect", "--out", str(out), *args])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "dataset.json").read_text())
    assert summary["scenarios"] == ["random_0_2"]
    assert {s.scenario for s in read_manifest(out)} <= {"random_0_2"}
