"""vlm_social_nav.ros.params: every node, planner and advisor setting as a ROS parameter."""

from __future__ import annotations

import json

import pytest
import yaml

from vlm_social_nav.planner import DWAConfig
from vlm_social_nav.ros import params
from vlm_social_nav.social.advisor import AdvisorConfig


def test_every_planner_and_advisor_field_is_a_parameter() -> None:
    names = set(params.parameter_defaults())
    for field in DWAConfig.model_fields:
        assert any(n == f"planner/{field}" or n.startswith(f"planner/{field}/") for n in names)
    for field in AdvisorConfig.model_fields:
        assert any(n == f"advisor/{field}" or n.startswith(f"advisor/{field}/") for n in names)
    assert {"topics/cmd_vel", "frames/world", "sensor_timeout_s", "planner/limits/max_speed"} <= (
        names
    )
    # each critic's settings in its own namespace (Nav2 DWB style), no alias parameters
    assert {
        "planner/critics/path/weight",
        "planner/critics/heading/fade",
        "planner/critics/obstacle/braking_check",
        "planner/critics/social/w_l",
    } <= names
    assert not {"planner/alpha", "planner/beta", "planner/gamma"} & names


def test_defaults_round_trip_to_the_package_defaults() -> None:
    config = params.config_from_lookup(lambda name, default: default)
    assert config == params.RosNodeConfig()
    assert config.planner == DWAConfig() and config.advisor == AdvisorConfig()


def test_lookup_overrides_nested_fields_ros1_style() -> None:
    given = {
        "planner/critics/path/weight": 2.5,
        "planner/limits/max_speed": 0.4,
        "advisor/prompt/rules": "left-hand",
        "topics/cmd_vel": "/mobile_base/commands/velocity",
        "vlm_options": {"base_url": "http://127.0.0.1:8000/v1"},
    }
    config = params.config_from_lookup(lambda name, default: given.get(name, default))
    assert config.planner.critics["path"].weight == 2.5
    assert config.planner.limits.max_speed == 0.4
    names = ["path", "heading", "speed", "obstacle", "social", "proxemics"]
    assert list(config.planner.critics) == names
    assert config.advisor.prompt.rules == "left-hand"
    assert config.topics.cmd_vel == "/mobile_base/commands/velocity"
    options = config.policy_options()
    assert options["mode"] == "thread"  # the VLM never runs on the control thread
    assert options["planner"].limits.max_speed == 0.4
    assert options["vlm_options"] == {"base_url": "http://127.0.0.1:8000/v1"}


def test_ros2_style_dotted_names_and_json_mappings() -> None:
    given = {
        "planner.critics.social.weight": 3.0,
        "detector_options": json.dumps({"weights": "/models/yolov8m.pt"}),
        "advisor.scoring.speed_delta": json.dumps(
            {"slow down": -0.2, "speed up": 0.1, "constant": 0.0}
        ),
    }
    config = params.config_from_lookup(lambda n, d: given.get(n, d), sep=".")
    assert config.planner == DWAConfig(gamma=3.0)
    assert config.detector_options == {"weights": "/models/yolov8m.pt"}
    assert config.advisor.scoring.speed_delta["slow down"] == -0.2


def test_bad_values_name_the_parameter() -> None:
    name = "planner/critics/path/weight"
    with pytest.raises(ValueError, match=name):
        params.config_from_lookup(lambda n, d: -1.0 if n == name else d)
    with pytest.raises(ValueError, match=r"rate_hz"):
        params.config_from_lookup(lambda n, d: 0.0 if n == "rate_hz" else d)
    with pytest.raises(ValueError, match=r"vlm_options.*JSON object"):
        params.config_from_lookup(lambda n, d: "[1, 2" if n == "vlm_options" else d)
    with pytest.raises(ValueError, match=r"unknown parameter.*planner/alpah"):
        params.config_from_flat({"planner/alpah": 1.0})
    with pytest.raises(ValueError, match=r"unknown parameter.*planner/critics/heading/wieght"):
        params.config_from_flat({"planner/critics/heading/wieght": 1.0})


def test_ros2_parameters_are_typed_and_the_shipped_yaml_is_current() -> None:
    defaults = params.ros2_parameter_defaults()
    for name, value in defaults.items():
        assert value is not None, name
        assert isinstance(value, bool | int | float | str | list), name
        if isinstance(value, list):
            assert value and len({type(v) for v in value}) == 1, name
    shipped = params.ROS2_PARAMS_FILE.read_text()
    assert shipped == params.ros2_params_yaml(), "regenerate ros2_params.yaml (docs/ros.md)"
    loaded = yaml.safe_load(shipped)[params.ROS2_NODE_NAME]["ros__parameters"]
    flat = {}

    def walk(prefix: str, node: object) -> None:
        if isinstance(node, dict):
            for key, child in node.items():
                walk(f"{prefix}.{key}" if prefix else key, child)
        else:
            flat[prefix] = node

    walk("", loaded)
    assert flat == defaults
    config = params.config_from_lookup(lambda n, d: flat.get(n, d), sep=".")
    assert config == params.RosNodeConfig()


def test_ros2_topic_names() -> None:
    assert params.ros2_topic("~advice") == "~/advice"
    assert params.ros2_topic("~/advice") == "~/advice"
    assert params.ros2_topic("/cmd_vel") == "/cmd_vel"


def test_ros2_node_and_launch_file_without_rclpy(capsys: pytest.CaptureFixture[str]) -> None:
    """rclpy is not installable here: the node module imports, and says in one line what is
    missing (exit code 2, docs/errors.md)."""
    import importlib.util
    import sys
    from pathlib import Path

    from vlm_social_nav.ros import ros2_node

    # the main venv never has rclpy: its wheels would shadow ROS 1's message packages; the
    # ROS 2 node is tested with rclpy in .venv-ros2 (test_ros2_node.py)
    assert importlib.util.find_spec("rclpy") is None, "rclpy in the main venv shadows ROS 1"
    with pytest.raises(SystemExit) as done:
        ros2_node.main(["vsn-ros2"])
    assert done.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: rclpy is not importable") and "ROS 2" in err
    assert err.count("\n") == 1
    assert "rclpy" not in sys.modules
    launch = Path(ros2_node.__file__).with_name("vlm_social_nav.launch.py")
    source = launch.read_text()
    compile(source, str(launch), "exec")
    assert '"vlm_social_nav.ros.ros2_node"' in source and "ros2_params.yaml" in source
    assert params.ROS2_PARAMS_FILE.exists()


def test_unknown_parameter_names_are_found() -> None:
    names = [
        "rate_hz",
        "planner/critics/path/weight",
        "planner/alpah",
        "vlm_options/base_url",
        "topic/scan",
    ]
    assert params.unknown_parameters(names) == ["planner/alpah", "topic/scan"]


def test_policy_options_per_policy() -> None:
    dwa = params.config_from_flat({"policy": "dwa", "planner/critics/social/weight": 2.0})
    assert dwa.policy_options() == {"planner": dwa.planner}
    bc = params.config_from_flat({"policy": "bc", "extra_policy_options": {"bc_weights": "w"}})
    assert bc.policy_options() == {"bc_weights": "w"}


def test_each_policy_gets_the_node_parameters_its_options_model_has() -> None:
    planner = DWAConfig(v_samples=7)
    dwa = params.RosNodeConfig(policy="dwa", planner=planner).policy_options()
    assert dwa == {"planner": planner}  # DWAPolicyOptions has `planner` only
    bc = params.RosNodeConfig(policy="bc", extra_policy_options={"bc_weights": "/m/bc.npz"})
    assert bc.policy_options() == {"bc_weights": "/m/bc.npz"}  # no node parameter applies
    social = params.RosNodeConfig(
        vlm="oracle", extra_policy_options={"prompt": {"rules": "left-hand"}}
    ).policy_options()
    assert sorted(social) == [
        "advisor", "detector", "detector_options", "mode", "planner", "prompt", "tracker",
        "tracker_options", "vlm", "vlm_options",
    ]  # fmt: skip
    assert social["mode"] == "thread" and social["prompt"] == {"rules": "left-hand"}
    assert social["tracker"] == "scan"
    untracked = params.RosNodeConfig(vlm="oracle", tracker="").policy_options()
    assert untracked["tracker"] is None  # empty parameter: no tracks, the paper's behaviour


def test_an_extra_option_that_is_a_node_parameter_is_an_error() -> None:
    config = params.RosNodeConfig(policy="dwa", extra_policy_options={"planner": {"dt": 0.2}})
    with pytest.raises(ValueError, match=r"extra_policy_options \['planner'\]: the node sets"):
        config.policy_options()
    with pytest.raises(ValueError, match="unknown policy 'teleport'"):
        params.RosNodeConfig(policy="teleport").policy_options()
