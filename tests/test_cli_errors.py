"""One error policy for every entry point (vlm_social_nav.errors, docs/errors.md).

Hostile probes of every `vsn` command (bad files, an --out that is a file, unknown names, bad
numbers) each end in ONE line on stderr and exit code 2, before any episode runs; a bug ends in
one line naming a traceback file (exit 1); Ctrl-C in exit 130; `--debug` shows the traceback.
`vsn run` says how many VLM queries failed. The ROS nodes print their help without ROS.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
from pydantic import BaseModel, ValidationError

from test_vlm_openai_faults import FaultServer
from vlm_social_nav import errors, gl
from vlm_social_nav.io import InputError
from vlm_social_nav.vlm.base import VLMHTTPError, VLMTimeout

ROOT = Path(__file__).resolve().parents[1]
VSN = str(Path(sys.executable).with_name("vsn"))
PROBE_S = 60.0  # bound on one failing probe (imports included, on a loaded machine) [s]
SECRET = "sk-test-secret-value-123456"  # an API key that must never be printed


def env(tmp: Path, **extra: str) -> dict[str, str]:
    """The environment of a `vsn` subprocess: this checkout's sources, a private cache, a
    secret key in the environment (every line is checked not to show it)."""
    out = {k: v for k, v in os.environ.items() if k not in ("OPENAI_BASE_URL", "VSN_DEBUG")}
    out.update(
        PYTHONPATH=os.pathsep.join(p for p in (str(ROOT / "src"), out.get("PYTHONPATH")) if p),
        XDG_CACHE_HOME=str(tmp / "cache"),
        VSN_CACHE_DIR=str(tmp / "vsn-cache"),  # a new ultralytics settings file: no noise
        VSN_TEST_API_KEY=SECRET,
        COLUMNS="200",
    )
    out.pop("OPENAI_API_KEY", None)
    out.update(extra)
    return out


def lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.strip()]


@pytest.fixture(scope="module")
def bad(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder of hostile inputs."""
    d = tmp_path_factory.mktemp("bad")
    (d / "afile").write_text("hello\n")
    (d / "adir").mkdir()
    (d / "bad.yaml").write_text("a: [1,\n")
    (d / "list.yaml").write_text("- 1\n- 2\n")
    (d / "binary.yaml").write_bytes(b"\xff\xfe\x00bad")
    (d / "bad.json").write_text('{"x":')
    (d / "empty.json").write_text("{}")
    (d / "img.png").write_text("not an image")
    iio.imwrite(d / "ok.png", np.zeros((8, 8, 3), dtype=np.uint8))
    (d / "model.bin").write_bytes(b"\x00" * 64)  # no YOLO file: ultralytics failed at predict
    (d / "badbag").mkdir()
    (d / "badbag" / "metadata.yaml").write_text("garbage: [")
    (d / "bc_missing.yaml").write_text(f"bc_weights: {d / 'missing.npz'}\n")
    (d / "bc_corrupt.yaml").write_text(f"bc_weights: {d / 'afile'}\n")
    (d / "unknown_key.yaml").write_text("planner: {alpah: 1}\n")
    (d / "nan_world.yaml").write_text("dt: .nan\n")
    return d


RUN = "run --scenario frontal_approach --out {d}/o"
# (id, arguments with {d} for the folder of hostile inputs); each must fail fast, before an
# episode runs. Marked "traceback" where `vsn` printed a traceback before this policy.
PROBES = [
    ("unknown-option", "--bogus"),
    ("unknown-command", "nope"),
    ("run-scenario-missing", "run --scenario {d}/missing.yaml --out {d}/o"),
    ("run-scenario-dir", "run --scenario {d}/adir --out {d}/o"),
    ("run-scenario-corrupt", "run --scenario {d}/bad.yaml --out {d}/o"),
    ("run-scenario-binary", "run --scenario {d}/binary.yaml --out {d}/o"),
    ("run-scenario-list", "run --scenario {d}/list.yaml --out {d}/o"),
    ("run-scenario-unknown", "run --scenario nope --out {d}/o"),
    ("run-out-is-file (traceback)", "run --scenario frontal_approach --out {d}/afile"),
    ("run-out-below-file (traceback)", "run --scenario frontal_approach --out {d}/afile/sub"),
    ("run-seed-negative (traceback)", RUN + " --seed -1"),
    ("run-seed-not-int (usage box)", RUN + " --seed abc"),
    ("run-policy-unknown", RUN + " --policy nope"),
    ("run-vlm-unknown", RUN + " --policy vlm_social_nav --vlm nope:x"),
    ("run-vlm-no-key", RUN + " --policy vlm_social_nav --vlm openai:gpt-4o"),
    ("run-replay-missing", RUN + " --policy vlm_social_nav --vlm replay:{d}/missing.jsonl"),
    ("run-rules-corrupt", RUN + " --policy vlm_social_nav --rules {d}/bad.yaml"),
    ("run-reflexes-not-on-off", RUN + " --policy vlm_social_nav --reflexes maybe"),
    ("run-reflexes-dwa", RUN + " --reflexes off"),
    ("run-policy-config-dir", RUN + " --policy-config {d}/adir"),
    ("run-policy-config-list", RUN + " --policy-config {d}/list.yaml"),
    ("run-policy-config-unknown-key", RUN + " --policy-config {d}/unknown_key.yaml"),
    ("run-bc-weights-missing", RUN + " --policy bc --policy-config {d}/bc_missing.yaml"),
    ("run-bc-weights-corrupt", RUN + " --policy bc --policy-config {d}/bc_corrupt.yaml"),
    ("run-world-config-corrupt", RUN + " --world-config {d}/bad.yaml"),
    ("run-world-config-missing", RUN + " --world-config {d}/missing.yaml"),
    ("run-bag-exists", RUN + " --bag {d}/adir"),
    ("run-bag-format", RUN + " --bag-format zip --bag {d}/newbag"),
    ("run-rerun-dir", RUN + " --rerun {d}/adir"),
    ("run-rerun-below-file", RUN + " --rerun {d}/afile/run.rrd"),
    ("run-bag-below-file", RUN + " --bag {d}/afile/bag"),
    ("bench-out-is-file (traceback)", "bench --out {d}/afile --scenarios frontal_approach"),
    ("bench-runs-zero (usage box)", "bench --out {d}/o --runs 0"),
    ("bench-jobs-negative (usage box)", "bench --out {d}/o --jobs -1"),
    ("bench-scenario-unknown", "bench --out {d}/o --scenarios nope"),
    ("bench-policy-unknown", "bench --out {d}/o --scenarios frontal_approach --policies nope"),
    ("bench-set-unknown-key", "bench --out {d}/o --policies dwa --set dwa.planner.alpah=1"),
    ("bench-bc-weights-missing", "bench --out {d}/o --bc-weights {d}/missing.npz"),
    ("bench-executor-unknown", "bench --out {d}/o --executor nope"),
    ("sweep-out-is-file (traceback)", "sweep --out {d}/afile --scenarios frontal_approach"),
    ("sweep-latencies-not-numbers", "sweep --out {d}/o --latencies a,b"),
    ("sweep-wrong-rate-above-1", "sweep --out {d}/o --wrong-rates 2"),
    (
        "ablate-out-is-file (traceback)",
        "ablate --param dwa.planner.alpha --values 1 --out {d}/afile",
    ),
    ("ablate-value-not-number", "ablate --param dwa.planner.alpha --values a --out {d}/o"),
    ("metrics-missing", "metrics {d}/missing.json"),
    ("metrics-dir", "metrics {d}/adir"),
    ("metrics-corrupt", "metrics {d}/bad.json"),
    ("metrics-not-a-record", "metrics {d}/empty.json"),
    ("detect-missing", "detect {d}/missing.png"),
    ("detect-weights-missing", "detect {d}/img.png --weights {d}/missing.pt"),
    ("detect-weights-not-a-model-internal-error", "detect {d}/ok.png --weights {d}/model.bin"),
    ("ask-no-vlm", "ask {d}/img.png"),
    ("ask-not-an-image", "ask {d}/img.png --vlm oracle"),
    ("ask-replay-missing", "ask {d}/img.png --vlm replay:{d}/missing.jsonl"),
    ("replay-bag-missing", "replay-bag {d}/missing"),
    ("replay-bag-corrupt", "replay-bag {d}/badbag --list"),
    ("replay-bag-dt-nan", "replay-bag {d}/badbag --vlm oracle --weights {d}/afile --dt nan"),
    ("replay-bag-start-inf", "replay-bag {d}/badbag --vlm oracle --weights {d}/afile --start inf"),
    ("bc-collect-out-is-file (traceback)", "bc collect --out {d}/afile --episodes 1"),
    ("bc-collect-episodes-zero (usage box)", "bc collect --out {d}/o --episodes 0"),
    ("bc-train-corrupt-bag", "bc train {d}/badbag --out {d}/w.npz"),
    ("bc-train-out-below-file", "bc train {d}/badbag --out {d}/afile/w.npz"),
    ("bc-topics-not-a-bag", "bc topics {d}/afile"),
    ("scenarios-suite-unknown", "scenarios --suite nope"),
]


@pytest.mark.parametrize("args", [pytest.param(a, id=i) for i, a in PROBES])
def test_a_hostile_probe_ends_in_one_line_and_exit_code_2(
    args: str, bad: Path, tmp_path: Path
) -> None:
    argv = [VSN, *(a.format(d=bad) for a in args.split())]
    done = subprocess.run(argv, env=env(tmp_path), capture_output=True, text=True, timeout=PROBE_S)
    err = lines(done.stderr)
    assert done.returncode == 2, done.stderr[-3000:]
    assert len(err) == 1 and err[0].startswith("error: "), done.stderr[-3000:]
    assert "Traceback" not in done.stderr and SECRET not in done.stderr + done.stdout
    assert not (bad / "o").exists() or not any((bad / "o").iterdir())  # nothing ran


def test_an_out_that_is_a_file_is_named_in_the_message(bad: Path, tmp_path: Path) -> None:
    done = subprocess.run(
        [VSN, *RUN.format(d=bad).split()[:-2], "--out", str(bad / "afile")],
        env=env(tmp_path),
        capture_output=True,
        text=True,
        timeout=PROBE_S,
    )
    assert done.returncode == 2
    assert f"--out '{bad / 'afile'}' is a file, not a directory" in done.stderr
    assert (bad / "afile").read_text() == "hello\n"  # left as it was


# -- the policy itself, in process -----------------------------------------------------------
class _Model(BaseModel):
    x: int


def _validation_error() -> ValidationError:
    try:
        _Model(x="not a number")  # type: ignore[arg-type]
    except ValidationError as exc:
        return exc
    raise AssertionError("no ValidationError")


@pytest.mark.parametrize(
    "error, expected_line",
    [
        (InputError("scenario.yaml: field 'x': bad"), "error: scenario.yaml: field 'x': bad"),
        (ValueError("two\nlines"), "error: two; lines"),
        (
            FileNotFoundError(2, "No such file or directory", "/x/y"),
            "error: /x/y: No such file or directory",
        ),
        (IsADirectoryError(21, "Is a directory", "/x"), "error: /x: Is a directory"),
        (PermissionError(13, "Permission denied", "/root/x"), "error: /root/x: Permission denied"),
        (
            VLMHTTPError("HTTP 401 unauthorized: check OPENAI_API_KEY"),
            "error: HTTP 401 unauthorized: check OPENAI_API_KEY",
        ),
        (VLMTimeout(f"no answer in 5 s (key {SECRET})"), "error: no answer in 5 s (key ***)"),
        (
            errors.ExpectedError("no ROS master at http://127.0.0.1:1"),
            "error: no ROS master at http://127.0.0.1:1",
        ),
        (ModuleNotFoundError("No module named 'torch'"), "error: No module named 'torch'"),
    ],
)
def test_an_expected_failure_is_one_redacted_line_and_exit_code_2(
    error: BaseException,
    expected_line: str,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
) -> None:
    monkeypatch.setenv("VSN_TEST_API_KEY", SECRET)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.delenv("VSN_DEBUG", raising=False)
    assert errors.report(error, "test") == 2
    assert capsys.readouterr().err == expected_line + "\n"
    assert not (tmp_path / "vlm-social-nav").exists()  # no traceback file for bad input


def test_a_validation_error_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert errors.report(_validation_error(), "test") == 2
    err = capsys.readouterr().err
    assert len(lines(err)) == 1 and err.startswith("error: 1 validation error for _Model; x;")
    assert "For further information" not in err


def test_a_long_message_is_clipped(capsys: pytest.CaptureFixture[str]) -> None:
    errors.report(InputError("x" * 10_000), "test")
    err = capsys.readouterr().err
    assert err == "error: " + "x" * (errors.MAX_LINE_CHARS - 7) + "... (8007 more characters)\n"


# -- bugs, --debug and Ctrl-C through the real `vsn` group ----------------------------------
def _vsn_with(raise_code: str, *vsn_args: str) -> list[str]:
    """`vsn run` in a subprocess whose scenario loader raises (a stand-in for a bug)."""
    code = (
        "import sys, vlm_social_nav.sim.scenario as s\n"
        "def boom(*a, **k):\n"
        f"    {raise_code}\n"
        "s.load_scenario = boom\n"
        f"sys.argv = ['vsn', *{list(vsn_args)!r}, 'run', '--scenario', 'x', '--out', 'o']\n"
        "from vlm_social_nav.cli import main\n"
        "main()\n"
    )
    return [sys.executable, "-c", code]


def test_a_bug_prints_one_line_and_writes_the_redacted_traceback(tmp_path: Path) -> None:
    bug = f"raise RuntimeError('the planner fell over, key {SECRET}')"
    done = subprocess.run(
        _vsn_with(bug),
        env=env(tmp_path),
        capture_output=True,
        text=True,
        timeout=PROBE_S,
        cwd=tmp_path,
    )
    err = lines(done.stderr)
    assert done.returncode == 1 and len(err) == 1, done.stderr
    head, _, where = err[0].partition("; full traceback in ")
    assert head == "internal error: RuntimeError: the planner fell over, key ***"
    path = Path(where)
    assert path.parent == tmp_path / "cache" / "vlm-social-nav" / "tracebacks"
    text = path.read_text()
    assert "Traceback (most recent call last)" in text and "in boom" in text
    assert "the planner fell over, key ***" in text and SECRET not in text
    assert [p.name for p in path.parent.iterdir()] == [path.name]  # no temp file left


@pytest.mark.parametrize("how", ["--debug", "VSN_DEBUG=1"])
def test_debug_shows_the_traceback_inline(how: str, tmp_path: Path) -> None:
    bug = "raise RuntimeError('the planner fell over')"
    flags = [how] if how.startswith("--") else []
    extra = {} if flags else {"VSN_DEBUG": "1"}
    done = subprocess.run(
        _vsn_with(bug, *flags),
        env=env(tmp_path, **extra),
        capture_output=True,
        text=True,
        timeout=PROBE_S,
        cwd=tmp_path,
    )
    assert done.returncode == 1
    assert "Traceback (most recent call last)" in done.stderr and "in boom" in done.stderr
    assert lines(done.stderr)[-1] == "internal error: RuntimeError: the planner fell over"
    assert not (tmp_path / "cache").exists()  # inline instead of a file


def test_debug_shows_the_traceback_of_an_expected_failure_too(tmp_path: Path) -> None:
    done = subprocess.run(
        _vsn_with("raise OSError('disk on fire')", "--debug"),
        env=env(tmp_path),
        capture_output=True,
        text=True,
        timeout=PROBE_S,
        cwd=tmp_path,
    )
    assert done.returncode == 2 and "Traceback" in done.stderr
    assert lines(done.stderr)[-1] == "error: disk on fire"


def test_ctrl_c_prints_one_line_and_exits_130(tmp_path: Path) -> None:
    done = subprocess.run(
        _vsn_with("raise KeyboardInterrupt"),
        env=env(tmp_path),
        capture_output=True,
        text=True,
        timeout=PROBE_S,
        cwd=tmp_path,
    )
    assert done.returncode == 130 and lines(done.stderr) == ["interrupted"], done.stderr


def test_the_per_command_fail_redacts_secrets(bad: Path, tmp_path: Path) -> None:
    """fail() (the commands' own one-line errors) redacts too: a scenario path holding the
    secret is printed as ***."""
    path = bad / f"{SECRET}.yaml"
    done = subprocess.run(
        [VSN, "run", "--scenario", str(path), "--out", str(bad / "o")],
        env=env(tmp_path),
        capture_output=True,
        text=True,
        timeout=PROBE_S,
    )
    assert done.returncode == 2 and SECRET not in done.stderr
    assert lines(done.stderr) == [f"error: {bad}/***.yaml: scenario file not found"]


# -- vsn run and the VLM: failed queries are reported -----------------------------------------
SHORT_SCENARIO = """\
name: short_meeting
suite: paper
expected: pass_right
timeout: 4.0
map:
  walls:
    - {segment: [-3.0, 1.4, 16.0, 1.4]}
    - {segment: [-3.0, -1.4, 16.0, -1.4]}
robot:
  start: [0.0, 0.0, 0.0]
  goal: [12.0, 0.0]
pedestrians:
  - start: [4.0, 0.0]
    waypoints: [[-2.0, 0.0]]
    speed: 1.0
"""
EPISODE_S = 180.0  # bound on the short episode with rendering (a loaded machine) [s]


@pytest.fixture(scope="module")
def fault_server():
    server = FaultServer()
    try:
        yield server
    finally:
        server.close()


def test_vsn_run_says_every_vlm_query_failed_without_mujoco_gl(
    fault_server: FaultServer, tmp_path: Path
) -> None:
    """A server that answers 401 to every query: the outcome line, then `vlm: N of N queries
    failed (http_error: ... 401 ... check OPENAI_API_KEY)` and a warning; exit 0. MUJOCO_GL and
    PYOPENGL_PLATFORM unset: the camera renders through EGL (or OSMesa) all the same."""
    scenario = tmp_path / "short.yaml"
    scenario.write_text(SHORT_SCENARIO)
    config = tmp_path / "policy.yaml"
    config.write_text(json.dumps({"vlm_options": {"base_url": fault_server.url("e401")}}))
    run_env = env(tmp_path, OPENAI_API_KEY=SECRET)
    for key in ("MUJOCO_GL", "PYOPENGL_PLATFORM"):
        run_env.pop(key, None)
    done = subprocess.run(
        [
            VSN,
            "run",
            "--scenario",
            str(scenario),
            "--policy",
            "vlm_social_nav",
            "--vlm",
            "openai:fake",
            "--policy-config",
            str(config),
            "--out",
            str(tmp_path / "o"),
        ],
        env=run_env,
        capture_output=True,
        text=True,
        timeout=EPISODE_S,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    record = json.loads((tmp_path / "o" / "episode.json").read_text())
    stats = record["info"]["policy"]
    n = stats["failures"]["http_error"]
    assert n >= 1 and stats["answered"] == 0 and fault_server.hits["e401"] >= n
    out = lines(done.stdout)
    assert out[-1].startswith(f"vlm: {n} of {n} queries failed (http_error: "), done.stdout
    assert "401" in out[-1] and "check OPENAI_API_KEY" in out[-1]
    assert lines(done.stderr)[-1].startswith("warning: every VLM query failed")
    assert SECRET not in done.stdout + done.stderr


def test_no_usable_opengl_is_one_line_naming_what_to_install(tmp_path: Path) -> None:
    """MUJOCO_GL=glfw without a display: the first camera frame fails, in one line. (The
    student reads the frame; the oracle asks without one, so it would render nothing.)"""
    scenario = tmp_path / "short.yaml"
    scenario.write_text(SHORT_SCENARIO)
    run_env = env(tmp_path, MUJOCO_GL="glfw")
    for key in ("DISPLAY", "WAYLAND_DISPLAY", "PYOPENGL_PLATFORM"):
        run_env.pop(key, None)
    done = subprocess.run(
        [VSN, "run", "--scenario", str(scenario), "--policy", "vlm_social_nav",
         "--vlm", "student", "--out", str(tmp_path / "o")],
        env=run_env, capture_output=True, text=True, timeout=EPISODE_S,
    )  # fmt: skip
    err = lines(done.stderr)
    assert done.returncode == 2 and len(err) == 1, done.stderr[-3000:]
    assert err[0].startswith("error: offscreen rendering failed (MUJOCO_GL=glfw: ")
    assert "apt-get install libegl1" in err[0] and "libosmesa6" in err[0]
    assert not (tmp_path / "o" / "episode.json").exists()


def test_vsn_run_without_a_vlm_prints_no_vlm_line(tmp_path: Path) -> None:
    scenario = tmp_path / "short.yaml"
    scenario.write_text(SHORT_SCENARIO)
    done = subprocess.run(
        [VSN, "run", "--scenario", str(scenario), "--out", str(tmp_path / "o")],
        env=env(tmp_path),
        capture_output=True,
        text=True,
        timeout=EPISODE_S,
    )
    assert done.returncode == 0, done.stderr
    assert not any(line.startswith("vlm:") for line in done.stdout.splitlines())


# -- the ROS nodes: --help without ROS, no master --------------------------------------------
@pytest.mark.parametrize(
    "module, program, example, ros_module",
    [
        ("vlm_social_nav.ros.ros1_node", "vsn-ros1", "_planner/dt:=0.1", "rospy"),
        ("vlm_social_nav.ros.ros2_node", "vsn-ros2", "-p planner.dt:=0.1", "rclpy"),
    ],
)
def test_a_ros_node_prints_its_help_without_importing_ros(
    module: str, program: str, example: str, ros_module: str, tmp_path: Path
) -> None:
    code = (
        f"import sys; sys.argv = [{program!r}, '--help']\n"
        f"from {module} import main\n"
        "try:\n    main()\nexcept SystemExit as e:\n    code = e.code\n"
        f"print('imported:', {ros_module!r} in sys.modules, 'code:', code)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code],
        env=env(tmp_path),
        capture_output=True,
        text=True,
        timeout=PROBE_S,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith(f"usage: {program} ")
    assert example in done.stdout  # the parameter with its default (PlannerConfig.dt = 0.1 s)
    assert lines(done.stdout)[-1] == "imported: False code: 0"
    assert done.stderr == ""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_vsn_ros1_without_a_master_is_one_line_within_seconds(tmp_path: Path) -> None:
    uri = f"http://127.0.0.1:{_free_port()}"
    script = Path(sys.executable).with_name("vsn-ros1")
    start = time.monotonic()
    done = subprocess.run(
        [str(script)],
        env=env(tmp_path, ROS_MASTER_URI=uri, ROS_HOME=str(tmp_path), ROS_LOG_DIR=str(tmp_path)),
        capture_output=True,
        text=True,
        timeout=PROBE_S,
    )
    assert time.monotonic() - start < PROBE_S
    assert done.returncode == 2, done.stderr
    assert lines(done.stderr) == [
        f"error: no ROS master at {uri} (ROS_MASTER_URI): start `roscore`, or set "
        "ROS_MASTER_URI to a running master"
    ]


def test_a_traceback_goes_to_the_temp_dir_when_the_cache_is_not_writable(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    blocker = tmp_path / "cache-is-a-file"
    blocker.write_text("")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "tmp"))
    monkeypatch.delenv("VSN_DEBUG", raising=False)
    try:
        raise KeyError("lost")
    except KeyError as exc:
        assert errors.report(exc, "vsn") == 1
    line = capsys.readouterr().err
    where = Path(line.rstrip("\n").partition("; full traceback in ")[2])
    assert line.startswith("internal error: KeyError: 'lost'; full traceback in ")
    assert where.parent == tmp_path / "tmp" / "vlm-social-nav" / "tracebacks"
    assert "raise KeyError" in where.read_text()


def test_run_main_exits_with_the_entry_points_code_and_passes_system_exit() -> None:
    with pytest.raises(SystemExit) as done:
        errors.run_main(lambda: None, "test")
    assert done.value.code == 0
    with pytest.raises(SystemExit) as done:
        errors.run_main(lambda: 3, "test")
    assert done.value.code == 3

    def exits() -> int:
        raise SystemExit(7)

    with pytest.raises(SystemExit) as done:
        errors.run_main(exits, "test")
    assert done.value.code == 7


# -- the rendering backend -------------------------------------------------------------------
@pytest.mark.parametrize(
    "given, egl, osmesa, chosen, platform",
    [
        (None, True, True, "egl", "egl"),
        (None, False, True, "osmesa", "osmesa"),
        (None, False, False, "egl", "egl"),  # nothing works: the first frame says what to install
        ("osmesa", True, True, "osmesa", "osmesa"),  # the user's choice is kept
        ("glfw", True, True, "glfw", None),
    ],
)
def test_the_backend_is_egl_then_osmesa_unless_chosen(
    given: str | None, egl: bool, osmesa: bool, chosen: str, platform: str | None,
    monkeypatch: pytest.MonkeyPatch,
) -> None:  # fmt: skip
    for key in ("MUJOCO_GL", "PYOPENGL_PLATFORM"):
        monkeypatch.delenv(key, raising=False)
    if given is not None:
        monkeypatch.setenv("MUJOCO_GL", given)
    monkeypatch.setattr(gl, "egl_available", lambda: egl)
    monkeypatch.setattr(gl, "osmesa_available", lambda: osmesa)
    assert gl.choose_backend() == chosen
    assert os.environ["MUJOCO_GL"] == chosen
    assert os.environ.get("PYOPENGL_PLATFORM") == platform


def test_this_machine_has_an_egl_device() -> None:
    """The tests render through EGL (Mesa's llvmpipe without a GPU): the probe finds it."""
    assert gl.egl_available()
