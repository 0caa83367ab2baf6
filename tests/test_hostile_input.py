"""Hostile input where outside numbers enter: files, logs, bags, ROS messages, VLM answers and
the public API. Each bad input gets one line naming the source and the field (exit code 2 on
the command line, no traceback, nothing half-written), or a correct result; never NaN."""

from __future__ import annotations

import copy
import dataclasses
import inspect
import json
import math
import pkgutil
import time
from importlib import import_module
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from pydantic import BaseModel
from typer.testing import CliRunner

import vlm_social_nav
from vlm_social_nav.cli import app
from vlm_social_nav.data.bags import BagWriter, read_streams
from vlm_social_nav.io import InputError, load_yaml, validate_model
from vlm_social_nav.sim.scenario import SCENARIO_DIR, load_scenario
from vlm_social_nav.types import (
    Advice,
    Command,
    LaserScan,
    RobotLimits,
    RobotState,
    TrackedPerson,
)

NAN, INF = math.nan, math.inf
BASE_SCENARIO = SCENARIO_DIR / "frontal_approach.yaml"


def _one_line_naming(message: str, *fragments: str) -> None:
    assert "\n" not in message.strip(), message
    assert "Traceback" not in message
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"


def _set(data: Any, path: str, value: Any) -> Any:
    data = copy.deepcopy(data)
    here = data
    parts = path.split(".")
    for part in parts[:-1]:
        here = here[int(part)] if part.isdigit() else here[part]
    last = parts[-1]
    here[int(last) if last.isdigit() else last] = value
    return data


def _cli(args: list[str]) -> Any:
    return CliRunner().invoke(app, args)


def _assert_one_error_line(result: Any, *fragments: str) -> None:
    assert result.exit_code == 2, result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert result.exception is None or isinstance(result.exception, SystemExit)
    _one_line_naming(lines[0], *fragments)


# -- scenario files ----------------------------------------------------------------------------
# Every number the physics reads, at one place per kind of field (positions, angles, speeds,
# radii, times, wall ends, goals, jitter).
SCENARIO_NUMBERS = [
    "robot.start.0",
    "robot.start.2",
    "robot.goal.1",
    "robot.goal_tolerance",
    "timeout",
    "map.walls.0.segment.2",
    "map.walls.1.thickness",
    "pedestrians.0.start.0",
    "pedestrians.0.waypoints.0.1",
    "pedestrians.0.speed.1",
    "pedestrians.0.radius",
    "pedestrians.0.start_delay.0",
    "randomization.robot_start_jitter.0",
    "randomization.pedestrian_start_jitter.1",
]


@pytest.mark.parametrize("value", [NAN, INF, -INF], ids=["nan", "inf", "-inf"])
@pytest.mark.parametrize("field", SCENARIO_NUMBERS)
def test_scenario_numbers_must_be_finite(tmp_path: Path, field: str, value: float) -> None:
    file = tmp_path / "bad.yaml"
    file.write_text(yaml.safe_dump(_set(load_yaml(BASE_SCENARIO), field, value)))
    with pytest.raises(InputError) as info:
        load_scenario(file)
    # the field path as written in the file (a [low, high] range is reported as the range)
    reported = field.rsplit(".", 1)[0] if field.endswith((".speed.1", ".start_delay.0")) else field
    _one_line_naming(str(info.value), str(file), f"field '{reported}")


DEGENERATE = [
    ("zero-length wall", "map.walls.0.segment", [1.0, 1.0, 1.0, 1.0], "map.walls.0.segment"),
    ("negative radius", "pedestrians.0.radius", -0.25, "pedestrians.0.radius"),
    ("pedestrian in a wall", "pedestrians.0.start", [13.5, 1.4], "pedestrians.0.start"),
    ("no waypoints", "pedestrians.0.waypoints", [], "pedestrians.0.waypoints"),
    ("huge coordinate", "robot.goal.0", 1e300, "robot.goal.0"),
    ("huge wall end", "map.walls.0.segment.2", -1e300, "map.walls.0.segment.2"),
    ("huge jitter", "randomization.pedestrian_start_jitter.0", 1e300, "randomization."),
]


@pytest.mark.parametrize(("what", "field", "value", "reported"), DEGENERATE,
                         ids=[d[0] for d in DEGENERATE])  # fmt: skip
def test_degenerate_scenarios_are_one_line_errors(tmp_path, what, field, value, reported) -> None:
    file = tmp_path / "bad.yaml"
    file.write_text(yaml.safe_dump(_set(load_yaml(BASE_SCENARIO), field, value)))
    with pytest.raises(InputError) as info:
        load_scenario(file)
    _one_line_naming(str(info.value), str(file), f"field '{reported}")


@pytest.mark.parametrize(
    ("what", "field", "value", "end"),
    [
        ("goal at the start", "robot.goal", [0.0, 0.0], "goal"),
        ("pedestrian on the robot", "pedestrians.0.start", [0.1, 0.0], "collision"),
        ("waypoint at the start", "pedestrians.0.waypoints", [[13.5, 0.0]], None),
    ],
)
def test_degenerate_but_meaningful_scenarios_run_correctly(tmp_path, what, field, value, end):
    """An episode that is over at once is a correct run: the record has only finite numbers."""
    file = tmp_path / "odd.yaml"
    data = _set(load_yaml(BASE_SCENARIO), field, value)
    data["timeout"] = 3.0
    file.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    result = _cli(["run", "--scenario", str(file), "--out", str(out)])
    assert result.exit_code == 0, result.output
    text = (out / "episode.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    record = json.loads(text)
    if end is not None:
        assert record["termination"] == end, record["termination"]


def test_two_pedestrians_on_one_spot_are_an_error(tmp_path: Path) -> None:
    data = load_yaml(BASE_SCENARIO)
    data["pedestrians"].append(copy.deepcopy(data["pedestrians"][0]))
    file = tmp_path / "twins.yaml"
    file.write_text(yaml.safe_dump(data))
    with pytest.raises(InputError) as info:
        load_scenario(file)
    _one_line_naming(str(info.value), str(file), "field 'pedestrians.1.start'", "pedestrians.0")


@pytest.mark.parametrize(
    ("field", "value"),
    [("robot.start.0", NAN), ("pedestrians.0.start.0", NAN), ("map.walls.0.segment.2", INF)],
)
def test_vsn_run_on_a_non_finite_scenario_exits_2(tmp_path: Path, field: str, value: float):
    file = tmp_path / "bad.yaml"
    file.write_text(yaml.safe_dump(_set(load_yaml(BASE_SCENARIO), field, value)))
    out = tmp_path / "out"
    result = _cli(["run", "--scenario", str(file), "--out", str(out)])
    _assert_one_error_line(result, str(file), f"field '{field}'", "finite")
    assert not out.exists()


def test_a_yaml_alias_bomb_is_refused_at_once(tmp_path: Path) -> None:
    """Nine levels of nine aliases: 387 million values once expanded, a few lines on disk."""
    lines = ["a0: &a0 [" + ", ".join(["1.0"] * 9) + "]"]
    lines += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 9)]
    file = tmp_path / "bomb.yaml"
    file.write_text("\n".join(lines) + "\n")
    start = time.monotonic()
    with pytest.raises(InputError) as info:
        load_scenario(file)
    assert time.monotonic() - start < 10.0  # a hang guard, not a timing test
    _one_line_naming(str(info.value), str(file), "more than 1000000 values")


# -- config files and --set ------------------------------------------------------------------
def _config_models() -> list[type[BaseModel]]:
    """Every pydantic model the package defines (all its modules imported)."""
    skip = ("ros1_node", "ros2_node", "cli")  # need ROS or start nothing new
    for info in pkgutil.walk_packages(vlm_social_nav.__path__, "vlm_social_nav."):
        if not any(part in info.name for part in skip):
            try:
                import_module(info.name)
            except ImportError:  # an optional dependency
                continue
    models = set()
    stack = [BaseModel]
    while stack:
        for sub in stack.pop().__subclasses__():
            stack.append(sub)
            if sub.__module__.startswith("vlm_social_nav.") and inspect.isclass(sub):
                models.add(sub)
    return sorted(models, key=lambda m: f"{m.__module__}.{m.__qualname__}")


# Models whose floats are not physics inputs: results.json may hold NaN (an undefined metric).
NOT_FINITE_MODELS = {"Results", "Cell"}


def test_every_config_model_rejects_nan_and_inf() -> None:
    from vlm_social_nav.finite import FiniteModel

    models = [m for m in _config_models() if m.__name__ not in NOT_FINITE_MODELS]
    assert len(models) > 30  # the scan found the package's models
    lax = [
        f"{m.__module__}.{m.__name__}" for m in models if m.model_config.get("allow_inf_nan", True)
    ]
    assert not lax, f"models that accept NaN/inf (derive them from FiniteModel): {lax}"
    assert all(issubclass(m, FiniteModel) for m in models)


CONFIG_FIELDS = [
    ("vlm_social_nav.sim.world:WorldConfig", {"dt": NAN}, "dt"),
    ("vlm_social_nav.sim.world:WorldConfig", {"lidar": {"range_max": INF}}, "lidar.range_max"),
    ("vlm_social_nav.sim.world:WorldConfig", {"limits": {"max_accel": INF}}, "limits.max_accel"),
    ("vlm_social_nav.sim.world:WorldConfig", {"pedestrians": {"wall_repulsion": NAN}},
     "pedestrians.wall_repulsion"),
    ("vlm_social_nav.planner.config:DWAConfig", {"dt": -INF}, "dt"),
    ("vlm_social_nav.planner.config:DWAConfig", {"safety_margin": NAN}, "safety_margin"),
    ("vlm_social_nav.planner.config:DWAConfig",
     {"critics": {"goal": {"weight": INF}}}, "critics.goal.weight"),
    ("vlm_social_nav.social.advisor:AdvisorConfig", {"half_life_s": NAN}, "half_life_s"),
    ("vlm_social_nav.eval.config:MetricsConfig", {"personal_space": INF}, "personal_space"),
]  # fmt: skip


@pytest.mark.parametrize(("model", "data", "field"), CONFIG_FIELDS,
                         ids=[f"{c[0].rsplit(':')[1]}.{c[2]}" for c in CONFIG_FIELDS])  # fmt: skip
def test_config_numbers_must_be_finite(model: str, data: dict, field: str) -> None:
    module, name = model.split(":")
    cls = getattr(import_module(module), name)
    with pytest.raises(InputError) as info:
        validate_model(cls, data, "conf.yaml")
    _one_line_naming(str(info.value), "conf.yaml", f"field '{field}'", "finite")


@pytest.mark.parametrize("text", [".nan", ".inf", "-.inf", "nan", "1e400"])
def test_world_config_file_with_non_finite_dt_exits_2(tmp_path: Path, text: str) -> None:
    config = tmp_path / "world.yaml"
    config.write_text(f"dt: {text}\n")
    out = tmp_path / "out"
    result = _cli(["run", "--scenario", "frontal_approach", "--world-config", str(config),
                   "--out", str(out)])  # fmt: skip
    _assert_one_error_line(result, str(config), "field 'dt'", "finite")
    assert not out.exists()


@pytest.mark.parametrize(
    ("assignment", "field"),
    [
        ("world.dt=nan", "field 'dt'"),
        ("world.lidar.range_max=.inf", "field 'lidar.range_max'"),
        ("dwa.planner.safety_margin=-.inf", "field 'planner.safety_margin'"),
        ("dwa.planner.critics.goal.weight=1e400", "field 'planner.critics.goal.weight'"),
    ],
)
def test_set_overrides_must_be_finite(tmp_path: Path, assignment: str, field: str) -> None:
    out = tmp_path / "bench"
    result = _cli(["bench", "--scenarios", "frontal_approach", "--policies", "dwa", "--runs", "1",
                   "--set", assignment, "--out", str(out)])  # fmt: skip
    _assert_one_error_line(result, assignment, field, "finite")
    assert not out.exists()


@pytest.mark.parametrize(
    ("option", "value"),
    [("--latencies", "nan"), ("--latencies", "inf"), ("--wrong-rates", "nan")],
)
def test_sweep_numbers_must_be_finite(tmp_path: Path, option: str, value: str) -> None:
    out = tmp_path / "sweep"
    result = _cli(["sweep", "--scenarios", "frontal_approach", "--runs", "1", option, value,
                   "--out", str(out)])  # fmt: skip
    _assert_one_error_line(result, option)
    assert not out.exists()


def test_sweep_config_numbers_are_bounded() -> None:
    from vlm_social_nav.eval.sweep import SweepConfig

    for data, field in (({"latencies": [1.0, -1.0]}, "latencies.1"),
                        ({"wrong_rates": [2.0]}, "wrong_rates.0")):  # fmt: skip
        with pytest.raises(InputError) as info:
            validate_model(SweepConfig, data, "sweep.yaml")
        _one_line_naming(str(info.value), "sweep.yaml", f"field '{field}'")


@pytest.mark.parametrize(
    ("option", "value"),
    [("--velocity", "nan"), ("--angular", "inf"), ("--timeout", "nan"), ("--timeout", "-1")],
)
def test_vsn_ask_numbers_must_be_finite(tmp_path: Path, option: str, value: str) -> None:
    result = _cli(["ask", str(tmp_path / "frame.png"), "--vlm", "openai:gpt-4o", option, value])
    _assert_one_error_line(result, option)


# -- episode records (vsn metrics, the bench's --resume) -------------------------------------
def _episode_dict() -> dict[str, Any]:
    from vlm_social_nav.eval.record import EpisodeRecord, PedestrianStep, StepRecord

    steps = [
        StepRecord(
            t=0.1 * k, x=0.05 * k, y=0.0, theta=0.0, v=0.5, w=0.0, cmd_v=0.5, cmd_w=0.0,
            pedestrians=[PedestrianStep(id=1, x=3.0, y=1.0, vx=0.0, vy=0.0, radius=0.3)],
        )
        for k in range(5)
    ]  # fmt: skip
    record = EpisodeRecord(
        scenario="straight", seed=0, policy="dwa", termination="goal", dt=0.1,
        robot_radius=0.2, start=(0.0, 0.0), goal=(0.2, 0.0), goal_tolerance=0.05,
        timeout=10.0, expected="none", walls=[(0.0, 1.0, 4.0, 1.0)], steps=steps,
    )  # fmt: skip
    return record.to_dict()


# (field path in the JSON, bad value, how the error must name the field)
RECORD_NUMBERS = [
    ("dt", NAN, "dt"), ("dt", 0.0, "dt"), ("robot_radius", -0.2, "robot_radius"),
    ("goal_tolerance", INF, "goal_tolerance"), ("timeout", NAN, "timeout"),
    ("start.0", NAN, "start"), ("goal.1", INF, "goal"), ("walls.0.2", NAN, "walls[0]"),
    ("steps.2.x", NAN, "steps[2].x"), ("steps.2.theta", INF, "steps[2].theta"),
    ("steps.3.cmd_w", NAN, "steps[3].cmd_w"), ("steps.1.t", "abc", "steps[1].t"),
    ("steps.4.t", 0.05, "steps[4].t"),  # time going back
    ("steps.2.pedestrians.0.vy", INF, "steps[2].pedestrians[0].vy"),
    ("steps.2.pedestrians.0.radius", 0.0, "steps[2].pedestrians[0].radius"),
]  # fmt: skip


@pytest.mark.parametrize(("field", "value", "named"), RECORD_NUMBERS)
def test_an_episode_record_with_a_bad_number_names_file_and_field(
    tmp_path: Path, field: str, value: Any, named: str
) -> None:
    from vlm_social_nav.eval.record import EpisodeRecord

    good = tmp_path / "good.json"
    good.write_text(json.dumps(_episode_dict()))
    EpisodeRecord.load(good)  # the unmodified record loads
    path = tmp_path / "episode.json"
    path.write_text(json.dumps(_set(_episode_dict(), field, value)))
    with pytest.raises(InputError) as err:
        EpisodeRecord.load(path)
    _one_line_naming(str(err.value), f"{path}: {named} must be")
    _assert_one_error_line(_cli(["metrics", str(path)]), f"{path}: {named} must be")


# -- replay logs -----------------------------------------------------------------------------
GOOD_RECORD = {"t": 0.0, "key": "k", "answer": "Move right with slow down", "latency_s": 1.0}
BAD_LINES = [
    ("nan latency", '{"key": "k", "answer": "a", "latency_s": NaN}', "field 'latency_s'"),
    ("inf latency", '{"key": "k", "answer": "a", "latency_s": Infinity}', "field 'latency_s'"),
    ("negative latency", '{"key": "k", "answer": "a", "latency_s": -1}', "field 'latency_s'"),
    ("text latency", '{"key": "k", "answer": "a", "latency_s": "slow"}', "field 'latency_s'"),
    ("number answer", '{"key": "k", "answer": 5}', "field 'answer'"),
    ("list key", '{"key": [1], "answer": "a"}', "field 'key'"),
    ("missing answer", '{"key": "k"}', "field 'answer'"),
    ("missing key", '{"answer": "a"}', "field 'key'"),
    ("corrupt line", '{"key": "k", "ans', "not valid JSON"),
    ("not an object", "[1, 2]", "JSON object"),
    ("deep nesting", "[" * 100_000 + "]" * 100_000, "not valid JSON"),
]


@pytest.mark.parametrize(("what", "line", "fragment"), BAD_LINES, ids=[b[0] for b in BAD_LINES])
def test_bad_replay_log_lines_name_file_line_and_field(tmp_path, what, line, fragment) -> None:
    from vlm_social_nav.vlm.replay import read_log

    log = tmp_path / "queries.jsonl"
    good = json.dumps(GOOD_RECORD)
    log.write_text(f"{good}\n{line}\n{good}\n")
    with pytest.raises(InputError) as info:
        read_log(log)
    _one_line_naming(str(info.value), str(log), "line 2", fragment)


def test_non_utf8_replay_log_names_the_line(tmp_path: Path) -> None:
    from vlm_social_nav.vlm.replay import read_log

    log = tmp_path / "queries.jsonl"
    log.write_bytes(json.dumps(GOOD_RECORD).encode() + b"\n\xff\xfe{}\n")
    with pytest.raises(InputError) as info:
        read_log(log)
    _one_line_naming(str(info.value), str(log), "line 2", "UTF-8")


def test_vsn_run_with_a_nan_replay_log_exits_2(tmp_path: Path) -> None:
    log = tmp_path / "queries.jsonl"
    log.write_text('{"key": "k", "answer": "Move left with stop", "latency_s": NaN}\n{}\n')
    out = tmp_path / "out"
    result = _cli(["run", "--scenario", "frontal_approach", "--policy", "vlm_social_nav",
                   "--vlm", f"replay:{log}", "--out", str(out)])  # fmt: skip
    _assert_one_error_line(result, str(log), "line 1", "latency_s")
    assert not (out / "episode.json").exists()


# -- bags ------------------------------------------------------------------------------------
def _scan() -> LaserScan:
    return LaserScan(ranges=np.full(36, 3.0), angle_min=-math.pi,
                     angle_increment=2 * math.pi / 36, range_max=10.0)  # fmt: skip


def _raw(writer: BagWriter, topic: str, msgtype: str, t: float, data: bytes) -> None:
    """Write `data` as the payload of one message (no serialisation: corrupt on purpose)."""
    if topic not in writer._connections:
        writer._connections[topic] = writer._writer.add_connection(
            topic, msgtype, typestore=writer._build.store
        )
    writer._writer.write(writer._connections[topic], round(t * 1e9), data)


def _odom_bytes(writer: BagWriter, t: float) -> bytes:
    msg = writer._build.odom(t, RobotState(0.0, 0.0, 0.0), "odom", "base_link")
    return writer._build.serialize(msg, "nav_msgs/msg/Odometry")


def _wrong_size_image(writer: BagWriter, t: float) -> None:
    msg = writer._build.image(t, np.zeros((4, 6, 3), np.uint8), "camera")
    msg = dataclasses.replace(msg, width=7, step=21)  # 4 rows of 21 bytes; the data has 72
    _raw(writer, "/camera/image_raw", "sensor_msgs/msg/Image", t,
         writer._build.serialize(msg, "sensor_msgs/msg/Image"))  # fmt: skip


# (what, topic of the bad message, how message 3 of that topic is written, ROS version)
BAD_MESSAGES = {
    "garbage odom": ("/odom", lambda w, t: _raw(w, "/odom", "nav_msgs/msg/Odometry", t,
                                                b"\x00\x01\x00\x00garbage")),
    "truncated odom": ("/odom", lambda w, t: _raw(w, "/odom", "nav_msgs/msg/Odometry", t,
                                                  _odom_bytes(w, t)[:40])),
    "nan odom x": ("/odom", lambda w, t: w.write_odom(t, RobotState(NAN, 0.0, 0.0))),
    "inf odom twist": ("/odom", lambda w, t: w.write_odom(t, RobotState(0.0, 0.0, 0.0, v=INF))),
    "nan cmd_vel": ("/cmd_vel", lambda w, t: w.write_cmd(t, Command(NAN, 0.0))),
    "inf cmd_vel": ("/cmd_vel", lambda w, t: w.write_cmd(t, Command(0.1, -INF))),
    "inf goal": ("/goal", lambda w, t: w.write_goal(t, (INF, 0.0))),
    "wrong-size image": ("/camera/image_raw", _wrong_size_image),
}  # fmt: skip
FIELD_OF = {
    "nan odom x": "pose.pose.position.x",
    "inf odom twist": "twist.twist.linear.x",
    "nan cmd_vel": "linear.x",
    "inf cmd_vel": "angular.z",
    "inf goal": "pose.position.x",
    "wrong-size image": "height",
}


def _bag(folder: Path, what: str | None, version: str = "ros2") -> Path:
    """12 ticks at 10 Hz of a robot driving to (4, 0); message 3 of one topic is `what`."""
    path = folder / ("demo.bag" if version == "ros1" else "demo")
    topic, bad = BAD_MESSAGES[what] if what else (None, None)
    with BagWriter(path, version=version, storage="mcap") as w:
        w.write_goal(0.0, (4.0, 0.0))
        for k in range(12):
            t = 0.1 * k
            hit = bad is not None and k == 3
            w.write_scan(t, _scan())
            if hit and topic == "/goal":
                bad(w, t)
            if hit and topic == "/odom":
                bad(w, t)
            else:
                w.write_odom(t, RobotState(0.025 * k, 0.0, 0.0, v=0.25))
            if hit and topic == "/cmd_vel":
                bad(w, t)
            else:
                w.write_cmd(t, Command(0.25, 0.0))
            if hit and topic == "/camera/image_raw":
                bad(w, t)
            else:
                w.write_image(t, np.zeros((4, 6, 3), np.uint8))
    return path


@pytest.mark.parametrize("version", ["ros2", "ros1"])
@pytest.mark.parametrize("what", list(BAD_MESSAGES))
def test_bad_bag_messages_name_bag_topic_and_index(tmp_path, what, version) -> None:
    path = _bag(tmp_path, what, version)
    topic = BAD_MESSAGES[what][0]
    index = 1 if topic == "/goal" else 3  # the goal's first message is at t = 0
    with pytest.raises(InputError) as info:
        read_streams(path)
    fragments = [str(path), f"topic {topic} message {index}"]
    if what in FIELD_OF:
        fragments.append(FIELD_OF[what])
    _one_line_naming(str(info.value), *fragments)


def _not_a_bag(folder: Path) -> Path:
    path = folder / "notes.bag"
    path.write_text("these are my notes, not a bag\n")
    return path


def _cut_short(folder: Path) -> Path:
    path = _bag(folder, None)
    (mcap,) = path.glob("*.mcap")
    mcap.write_bytes(mcap.read_bytes()[:2000])
    return path


BAD_FILES = {"not a bag": _not_a_bag, "cut short": _cut_short}
BC_CASES = [*BAD_MESSAGES, *BAD_FILES]


def _make(folder: Path, what: str) -> Path:
    return BAD_FILES[what](folder) if what in BAD_FILES else _bag(folder, what)


@pytest.mark.parametrize("what", BC_CASES)
def test_vsn_bc_train_on_a_bad_bag_exits_2(tmp_path: Path, what: str) -> None:
    bag = _make(tmp_path, what)
    out = tmp_path / "out" / "bc.npz"
    result = _cli(["bc", "train", str(bag), "--out", str(out), "--epochs", "1"])
    if what == "wrong-size image":  # bc train reads no image: a correct run
        assert result.exit_code == 0, result.output
        return
    _assert_one_error_line(result, str(bag))
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("what", ["garbage odom", "nan odom x", "nan cmd_vel",
                                  "wrong-size image", "not a bag", "cut short"])  # fmt: skip
def test_vsn_replay_bag_on_a_bad_bag_exits_2(tmp_path, tiny_yolo_weights, what) -> None:
    bag = _make(tmp_path, what)
    log = tmp_path / "queries.jsonl"
    log.write_text(json.dumps(GOOD_RECORD) + "\n")
    out = tmp_path / "out"
    result = _cli(["replay-bag", str(bag), "--vlm", f"replay:{log}",
                   "--pose-weights", str(tiny_yolo_weights["pose"]), "--imgsz", "64",
                   "--device", "cpu", "--out", str(out)])  # fmt: skip
    fragments = [str(bag)]
    if what in BAD_MESSAGES:
        fragments.append(f"topic {BAD_MESSAGES[what][0]} message 3")
    _assert_one_error_line(result, *fragments)
    assert not out.exists()


# -- ROS messages, live ----------------------------------------------------------------------
class _Stop:
    name = "stop"
    planner_config = None

    def reset(self, seed: int | None = None) -> None:
        pass

    def act(self, obs: Any) -> Command:
        return Command(0.3, 0.0)

    def step_info(self) -> Any:
        from vlm_social_nav.types import StepInfo

        return StepInfo()

    def stats(self) -> dict[str, Any]:
        return {}

    def close(self) -> None:
        pass


def _live_node() -> Any:
    from vlm_social_nav.ros.adapter import PolicyAdapter
    from vlm_social_nav.ros.callbacks import SensorCallbacks
    from vlm_social_nav.ros.params import RosNodeConfig

    class Node(SensorCallbacks):
        def __init__(self) -> None:
            self.config = RosNodeConfig()
            self.adapter = PolicyAdapter(_Stop(), self.config)
            self.warnings: list[tuple[str, float | None]] = []
            self.clock = 1.0

        def _now(self) -> float:
            return self.clock

        def _warn(self, text: str, throttle_s: float | None = None) -> None:
            self.warnings.append((text, throttle_s))

    return Node()


def _ros2(name: str) -> Any:
    from ros_messages import ros2

    return ros2(name)


def _odom(x: float = 0.0, v: float = 0.0, qw: float = 1.0) -> Any:
    msg = _ros2("nav_msgs/msg/Odometry")
    msg.pose.pose.position.x = x
    msg.pose.pose.orientation.w = qw
    msg.twist.twist.linear.x = v
    return msg


def _scan_msg(ranges: list[float], angle_increment: float = 0.1) -> Any:
    msg = _ros2("sensor_msgs/msg/LaserScan")
    msg.ranges = np.asarray(ranges, dtype=np.float32)
    msg.angle_increment, msg.range_min, msg.range_max = angle_increment, 0.1, 10.0
    return msg


def _goal(x: float) -> Any:
    msg = _ros2("geometry_msgs/msg/PoseStamped")
    msg.pose.position.x, msg.pose.orientation.w = x, 1.0
    return msg


def _image(width: int, height: int, size: int) -> Any:
    msg = _ros2("sensor_msgs/msg/Image")
    msg.width, msg.height, msg.step, msg.encoding = width, height, 3 * width, "rgb8"
    msg.data = np.zeros(size, dtype=np.uint8)
    return msg


LIVE_BAD = [
    ("odom nan x", "_on_odom", lambda: _odom(x=NAN), "odom", "pose.pose.position.x"),
    ("odom inf v", "_on_odom", lambda: _odom(v=INF), "odom", "twist.twist.linear.x"),
    ("odom nan quaternion", "_on_odom", lambda: _odom(qw=NAN), "odom", "orientation.w"),
    ("goal inf", "_on_goal", lambda: _goal(INF), "goal", "pose.position.x"),
    ("empty scan", "_on_scan", lambda: _scan_msg([]), "scan", "ranges"),
    ("scan nan increment", "_on_scan", lambda: _scan_msg([1.0], NAN), "scan", "angle_increment"),
    ("image too short", "_on_image", lambda: _image(4, 2, 20), "image", "data"),
    ("image too long", "_on_image", lambda: _image(4, 2, 30), "image", "data"),
]


@pytest.mark.parametrize(("what", "callback", "make", "topic", "field"), LIVE_BAD,
                         ids=[b[0] for b in LIVE_BAD])  # fmt: skip
def test_live_bad_messages_are_dropped_with_a_throttled_warning(what, callback, make, topic,
                                                               field) -> None:  # fmt: skip
    node = _live_node()
    getattr(node, callback)(make())  # must not raise: the node keeps running
    ((text, throttle),) = node.warnings
    _one_line_naming(text, getattr(node.config.topics, topic), field)
    assert throttle is not None and throttle > 0
    adapter = node.adapter
    assert adapter._odom is None and adapter._scan is None and adapter._image is None
    assert adapter.goal is None


def test_a_dropped_odometry_stops_the_robot() -> None:
    node = _live_node()
    node._on_goal(_goal(5.0))
    node._on_scan(_scan_msg([1.0, 2.0]))
    node._on_odom(_odom(x=0.0))
    assert node.adapter.tick(1.0).reason == "policy"  # all fresh: the policy drives
    node.clock = 1.0 + 2 * node.config.sensor_timeout_s
    node._on_scan(_scan_msg([1.0, 2.0]))
    node._on_odom(_odom(x=NAN))  # dropped: the last good odometry ages
    result = node.adapter.tick(node.clock)
    assert result.reason == "stale_odom" and (result.command.v, result.command.w) == (0.0, 0.0)


def test_live_scan_nan_and_inf_ranges_are_legal() -> None:
    node = _live_node()
    node._on_scan(_scan_msg([NAN, INF, -INF, 2.0]))
    assert node.warnings == []
    ranges = node.adapter._scan.value.ranges
    assert np.isinf(ranges[:3]).all() and ranges[3] == pytest.approx(2.0)


def test_live_bad_truth_json_is_dropped() -> None:
    node = _live_node()
    msg = _ros2("std_msgs/msg/String")
    for text in ("{not json", '{"scene": {"people": [{"x": NaN}]}}', '{"detections": [{}]}'):
        msg.data = text
        node._on_truth(msg)
    assert len(node.warnings) == 3 and node.adapter._truth is None


# -- VLM answers -----------------------------------------------------------------------------
HOSTILE_ANSWERS = {
    "long letters": "a" * 1_000_000,
    "repeated format": "move left with " * 70_000,
    "both directions": "left right " * 100_000,
    "nul bytes": "\x00" * 100_000 + "Move left with slow down",
    "control characters": "".join(chr(i) for i in range(32)) * 30_000,
    "lone surrogates": "\ud800\udfff" * 100_000,
    "nested json": "[" * 100_000 + '"Move left with slow down"' + "]" * 100_000,
    "negations": "dont slow down " * 50_000,
    "bytes": b"Move left with slow down",
    "none": None,
}


@pytest.mark.parametrize("what", list(HOSTILE_ANSWERS))
def test_parse_answer_on_hostile_text_returns_within_a_deadline(what: str) -> None:
    from vlm_social_nav.social.answer import parse_answer
    from vlm_social_nav.types import Behavior

    start = time.monotonic()
    result = parse_answer(HOSTILE_ANSWERS[what])
    assert time.monotonic() - start < 5.0  # a hang guard, not a timing test
    assert result is None or isinstance(result, Behavior)


def test_parse_answer_reads_through_control_characters_and_json() -> None:
    from vlm_social_nav.social.answer import parse_answer
    from vlm_social_nav.types import Behavior

    assert parse_answer("Move\x00 left\x07 with slow\x7f down") == Behavior("left", "slow down")
    nested = json.dumps({"answer": {"text": "Move right with stop"}})
    assert parse_answer(nested) == Behavior("right", "stop")


# -- the public API --------------------------------------------------------------------------
def test_planner_takes_numpy_scalars_as_numbers() -> None:
    from vlm_social_nav.planner.dwa import DWAPlanner

    obstacles = np.array([[1.5, 0.4], [1.5, -0.4]])
    plain = DWAPlanner().plan(RobotState(0.0, 0.0, 0.1, 0.2, 0.0), (3.0, 1.0), obstacles,
                              Advice(0.3, 0.1, 0.5))  # fmt: skip
    numpy = DWAPlanner().plan(
        RobotState(np.float32(0.0), np.int64(0), np.array(0.1), np.float64(0.2), np.float32(0)),
        np.array([np.float32(3.0), np.int64(1)]),
        obstacles.astype(np.float32),
        Advice(np.float32(0.3), np.array(0.1), np.float32(0.5)),
    )
    assert numpy.command.v == pytest.approx(plain.command.v, abs=1e-6)
    assert numpy.command.w == pytest.approx(plain.command.w, abs=1e-6)


PLAN_BAD = [
    ("state x nan", {"state": RobotState(NAN, 0, 0)}, "state.x"),
    ("state w inf", {"state": RobotState(0, 0, 0, w=INF)}, "state.w"),
    ("state theta text", {"state": RobotState(0, 0, "north")}, "state.theta"),  # type: ignore[arg-type]
    ("state x huge", {"state": RobotState(1e300, 0, 0)}, "state.x"),
    ("state a tuple", {"state": (0.0, 0.0, 0.0)}, "state"),
    ("goal nan", {"goal": (1.0, NAN)}, "goal[1]"),
    ("goal huge", {"goal": (1e300, 0.0)}, "goal[0]"),
    ("goal 3 numbers", {"goal": (1.0, 2.0, 3.0)}, "goal"),
    ("goal 0-d", {"goal": np.array(1.0)}, "goal"),
    ("obstacles huge", {"obstacles": np.array([[1e300, 0.0]])}, "obstacles"),
    ("obstacles 3 columns", {"obstacles": np.zeros((2, 3))}, "obstacles"),
    ("advice v_h nan", {"advice": Advice(NAN, 0.0)}, "advice.v_h"),
    ("advice weight inf", {"advice": Advice(0.0, 0.0, INF)}, "advice.weight"),
    ("advice a dict", {"advice": {"v_h": 0.1}}, "advice"),
    ("person vx nan", {"people": [TrackedPerson(4, 2.0, 0.0, NAN, 0.0)]}, "person 4: vx"),
    ("person velocity_std inf",
     {"people": [TrackedPerson(5, 2.0, 0.0, 0.0, 0.0, velocity_std=INF)]}, "velocity_std"),
]  # fmt: skip


@pytest.mark.parametrize(("what", "override", "field"), PLAN_BAD, ids=[p[0] for p in PLAN_BAD])
def test_planner_names_the_bad_argument_and_field(what, override, field) -> None:
    from vlm_social_nav.planner.dwa import DWAPlanner

    args = {"state": RobotState(0.0, 0.0, 0.0), "goal": (2.0, 0.0), **override}
    with pytest.raises(ValueError) as info:
        DWAPlanner().plan(**args)
    _one_line_naming(str(info.value), "DWAPlanner.plan", field)


def _observation(**fields: Any) -> Any:
    from vlm_social_nav.types import Observation

    values = {"t": 0.0, "state": RobotState(0.0, 0.0, 0.0), "goal": (2.0, 0.0), **fields}
    return Observation(**values)


OBS_BAD = [
    ("t nan", {"t": NAN}, "obs.t"),
    ("state y inf", {"state": RobotState(0.0, INF, 0.0)}, "obs.state.y"),
    ("goal nan", {"goal": (NAN, 0.0)}, "obs.goal[0]"),
    ("goal one number", {"goal": (1.0,)}, "obs.goal"),
    ("obstacles nan", {"obstacles": np.array([[0.0, NAN]])}, "obs.obstacles[0, 1]"),
    ("obstacles flat", {"obstacles": np.zeros(3)}, "obs.obstacles"),
    ("scan nan angle", {"scan": LaserScan(np.ones(4), NAN, 0.1, 5.0)}, "obs.scan.angle_min"),
]


@pytest.mark.parametrize("policy", ["dwa", "bc"])
@pytest.mark.parametrize(("what", "fields", "field"), OBS_BAD, ids=[o[0] for o in OBS_BAD])
def test_policies_name_the_bad_observation_field(policy, what, fields, field) -> None:
    from vlm_social_nav.policies.base import make_policy

    agent = make_policy(policy)
    try:
        with pytest.raises(ValueError) as info:
            agent.act(_observation(**fields))
    finally:
        agent.close()
    _one_line_naming(str(info.value), ".act", field)


def test_dwa_policy_takes_numpy_scalars() -> None:
    from vlm_social_nav.policies.base import make_policy

    agent = make_policy("dwa")
    plain = agent.act(_observation())
    obs = _observation(t=np.float32(0.0), goal=(np.float32(2.0), np.int64(0)),
                       state=RobotState(np.float32(0), np.int64(0), np.array(0.0)))  # fmt: skip
    assert agent.act(obs) == plain
    assert obs.goal == (2.0, 0.0) and type(obs.state.x) is float


@pytest.fixture(scope="module")
def env() -> Any:
    from vlm_social_nav.sim.env import SocialNavEnv

    environment = SocialNavEnv("frontal_approach")
    environment.reset(seed=np.int64(3))
    yield environment
    environment.close()


@pytest.mark.parametrize(
    ("action", "field"),
    [((NAN, 0.0), "action (v, w)[0]"), ((0.0, INF), "action (v, w)[1]"), ((0.1,), "shape")],
)
def test_env_step_names_a_bad_action(env: Any, action: tuple, field: str) -> None:
    with pytest.raises(ValueError) as info:
        env.step(np.array(action))
    _one_line_naming(str(info.value), "SocialNavEnv.step", field)


def test_env_step_takes_numpy_scalars(env: Any) -> None:
    obs, reward, *_ = env.step([np.float32(0.1), np.int64(0)])
    assert np.isfinite(reward) and all(np.isfinite(v).all() for v in obs.values())


def test_env_constructor_names_a_bad_scenario() -> None:
    from vlm_social_nav.sim.env import SocialNavEnv

    with pytest.raises(ValueError) as info:
        SocialNavEnv(scenario=123)  # type: ignore[arg-type]
    _one_line_naming(str(info.value), "SocialNavEnv: scenario", "int")


@pytest.mark.parametrize(
    ("world_config", "field"),
    [({"dt": NAN}, "field 'dt'"), ({"lidar": {"beams": 0.5}}, "field 'lidar.beams'")],
)
def test_env_constructor_names_a_bad_world_config(world_config: dict, field: str) -> None:
    from vlm_social_nav.sim.env import SocialNavEnv

    with pytest.raises(ValueError) as info:
        SocialNavEnv("frontal_approach", world_config=world_config)
    _one_line_naming(str(info.value), "world_config", field)


@pytest.mark.parametrize(
    ("command", "field"),
    [
        (Command(NAN, 0.0), "command.v"),
        (Command(0.0, "fast"), "command.w"),
        ((0.1, 0.0), "Command"),
    ],  # type: ignore[arg-type]
)
def test_world_step_names_a_bad_command(env: Any, command: Any, field: str) -> None:
    with pytest.raises(ValueError) as info:
        env.world.step(command)
    _one_line_naming(str(info.value), "World.step", field)


@pytest.mark.parametrize(
    ("spec", "options", "field"),
    [
        ("faulty:oracle?latency_s=nan", {}, "field 'latency_s'"),
        ("faulty:oracle", {"error_rate": INF}, "field 'error_rate'"),
    ],
)
def test_vlm_backend_options_must_be_finite(spec: str, options: dict, field: str) -> None:
    from vlm_social_nav.policies.base import make_policy

    with pytest.raises(ValueError) as info:
        make_policy("vlm_social_nav", vlm=spec, vlm_options=options)
    _one_line_naming(str(info.value), spec.split("?")[0], field, "finite")


@pytest.mark.parametrize(
    ("field", "value"),
    [("max_speed", 1e300), ("max_accel", INF), ("radius", 1e300), ("min_speed", -1e300),
     ("max_yaw_rate", NAN), ("height", "tall")],
)  # fmt: skip
def test_robot_limits_stay_physical(field: str, value: Any) -> None:
    with pytest.raises(ValueError) as info:
        RobotLimits(**{field: value})
    _one_line_naming(str(info.value), f"RobotLimits.{field}", "allowed")


def test_robot_limits_take_numpy_scalars() -> None:
    limits = RobotLimits(max_speed=np.float32(0.5), radius=np.int64(1))
    assert (limits.max_speed, limits.radius) == (0.5, 1.0) and type(limits.radius) is float
