"""The ROS node's parameters: one pydantic config, flattened to ROS parameter names.

Every field of `RosNodeConfig`, including every planner (`DWAConfig`) and advisor
(`AdvisorConfig`) field, is a ROS parameter with the package's default. Nested fields are named
by their path: `planner/dt` in ROS 1 (private `~planner/dt`), `planner.dt` in ROS 2.
Both nodes share this module; only the lookup function differs.

A mapping of named configs (`planner/critics`) is nested like a config: the default critics'
settings are `planner/critics/obstacle/weight`, ... (which critics score is fixed to the
defaults here). Mappings (`vlm_options`, `advisor/scoring/speed_delta`, ...) are
dicts in ROS 1 and JSON strings in ROS 2 (typed parameters cannot hold a dict); a JSON string
is accepted in ROS 1 too.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from vlm_social_nav.data.clouds import CloudConfig
from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.io import format_validation_error
from vlm_social_nav.planner import DWAConfig
from vlm_social_nav.policies.base import policy_options_model
from vlm_social_nav.social.advisor import AdvisorConfig


class TopicsConfig(FiniteModel):
    model_config = ConfigDict(extra="forbid")

    image: str = Field("/camera/rgb/image_raw", description="sensor_msgs/Image, camera frames")
    scan: str = Field("/scan", description="sensor_msgs/LaserScan, in the base frame")
    cloud: str = Field(
        "",
        description="sensor_msgs/PointCloud2 in the base frame, flattened to a scan; "
        "when set it replaces `scan` (e.g. a Velodyne VLP-16 as in the paper)",
    )
    odom: str = Field("/odom", description="nav_msgs/Odometry, pose in the world frame")
    goal: str = Field("/move_base_simple/goal", description="geometry_msgs/PoseStamped goal")
    cmd_vel: str = Field("/cmd_vel", description="geometry_msgs/Twist output")
    advice: str = Field("~advice", description="std_msgs/String, the current advice as JSON")
    markers: str = Field(
        "~trajectories", description="visualization_msgs/MarkerArray, candidate and chosen paths"
    )
    truth: str = Field(
        "",
        description="std_msgs/String, simulator ground truth as JSON (scene and detections) for "
        "the `oracle` VLM and the `ground_truth` detector; simulation only, empty = off",
    )


class FramesConfig(FiniteModel):
    model_config = ConfigDict(extra="forbid")

    world: str = Field("odom", description="frame of odometry poses and goals")
    base: str = Field("base_footprint", description="robot base frame of scans and clouds")


class RosNodeConfig(FiniteModel):
    """Everything the ROS node reads from ROS parameters, with the package's defaults."""

    model_config = ConfigDict(extra="forbid")

    rate_hz: float = Field(10.0, gt=0, description="control rate [Hz]")
    sensor_timeout_s: float = Field(
        0.5, gt=0, description="scan/odometry older than this [s] -> zero velocity"
    )
    image_timeout_s: float = Field(
        1.0, gt=0, description="camera frames older than this [s] are not shown to the VLM"
    )
    goal_tolerance_m: float = Field(0.2, gt=0, description="goal reached within this [m] -> stop")
    max_markers: int = Field(50, ge=0, description="candidate trajectories drawn per tick")
    topics: TopicsConfig = Field(default_factory=TopicsConfig)
    frames: FramesConfig = Field(default_factory=FramesConfig)
    cloud: CloudConfig = Field(default_factory=CloudConfig)
    policy: str = Field("vlm_social_nav", description="policy name (make_policy)")
    extra_policy_options: dict[str, Any] = Field(
        default_factory=dict,
        description="policy options that are no node parameter, e.g. {bc_weights: /path/bc.npz} "
        "for `bc`",
    )
    vlm: str = Field("openai:gpt-4o", description="VLM backend spec (make_backend)")
    vlm_options: dict[str, Any] = Field(default_factory=dict, description="backend options")
    detector: str = Field("yolo", description="detector name (make_detector)")
    detector_options: dict[str, Any] = Field(
        default_factory=dict, description="detector options, e.g. {weights: /path/yolov8m.pt}"
    )
    tracker: str = Field(
        "scan", description="people tracker name (make_tracker); empty = no tracks (the paper)"
    )
    tracker_options: dict[str, Any] = Field(default_factory=dict, description="tracker options")
    planner: DWAConfig = Field(default_factory=DWAConfig)
    advisor: AdvisorConfig = Field(default_factory=AdvisorConfig)

    def policy_options(self) -> dict[str, Any]:
        """Keyword options of `make_policy(self.policy, ...)`.

        Each node parameter goes to the policy whose options model has a field of that name
        (the `dwa` policy takes `planner` only); `mode` is "thread" wherever the policy has one,
        so the VLM never runs on the control thread. `extra_policy_options` adds the policy's
        other options; one that is also a node parameter is an error (set the parameter).
        """
        fields = policy_options_model(self.policy).model_fields
        node = {
            "vlm": self.vlm,
            "vlm_options": dict(self.vlm_options),
            "detector": self.detector,
            "detector_options": dict(self.detector_options),
            "tracker": self.tracker or None,
            "tracker_options": dict(self.tracker_options),
            "advisor": self.advisor,
            "planner": self.planner,
            "mode": "thread",
        }
        options = {name: value for name, value in node.items() if name in fields}
        both = sorted(set(options) & set(self.extra_policy_options))
        if both:
            raise ValueError(
                f"extra_policy_options {both}: the node sets these itself (from the parameters "
                "of the same name; mode is always 'thread')"
            )
        return {**options, **self.extra_policy_options}


# -- flattening ------------------------------------------------------------------------------
def _children(value: Any) -> dict[str, Any] | None:
    """The fields of a nested config value (pydantic model or dataclass), else None."""
    if isinstance(value, BaseModel):
        return {name: getattr(value, name) for name in type(value).model_fields}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: getattr(value, f.name) for f in dataclasses.fields(value)}
    if isinstance(value, dict) and value and all(isinstance(v, BaseModel) for v in value.values()):
        return dict(value)  # named configs (the planner's critics): one namespace each
    return None


def _plain(value: Any) -> Any:
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    if isinstance(value, list):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    return value


def flatten(config: BaseModel, sep: str = "/") -> dict[str, Any]:
    """{'planner/dt': 0.1, ...}: every leaf field of `config` by its path."""
    flat: dict[str, Any] = {}

    def walk(prefix: str, value: Any) -> None:
        children = _children(value)
        if children is None:
            flat[prefix] = _plain(value)
            return
        for name, child in children.items():
            walk(f"{prefix}{sep}{name}" if prefix else name, child)

    walk("", config)
    return flat


def parameter_defaults(sep: str = "/") -> dict[str, Any]:
    """Every ROS parameter name with its default value."""
    return flatten(RosNodeConfig(), sep)


def unflatten(flat: Mapping[str, Any], sep: str = "/") -> dict[str, Any]:
    nested: dict[str, Any] = {}
    for name, value in flat.items():
        parts = name.split(sep)
        node = nested
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = value
    return nested


def config_from_lookup(
    lookup: Callable[[str, Any], Any], sep: str = "/", source: str = "ROS parameters"
) -> RosNodeConfig:
    """Build the config by asking `lookup(name, default)` for every parameter.

    ROS 1: `lambda n, d: rospy.get_param("~" + n, d)`; ROS 2: a declared parameter's value.
    A bad value is a ValueError naming the parameter and the rule it broke.
    """
    values = {}
    for name, default in parameter_defaults(sep).items():
        value = lookup(name, default)
        if isinstance(default, dict | list) and isinstance(value, str):
            value = _parse_json(name, value, type(default), source)
        values[name] = value
    return config_from_flat(values, sep, source)


def config_from_flat(
    values: Mapping[str, Any], sep: str = "/", source: str = "ROS parameters"
) -> RosNodeConfig:
    known = parameter_defaults(sep)
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise ValueError(f"{source}: unknown parameter(s) {unknown}; see docs/ros.md")
    try:
        return RosNodeConfig(**unflatten(values, sep))
    except ValidationError as exc:
        lines = format_validation_error(source, exc, RosNodeConfig, sep=sep, show_input=True)
        raise ValueError("; ".join(lines.splitlines())) from None


def _parse_json(name: str, text: str, kind: type, source: str) -> Any:
    what = "a JSON object" if kind is dict else "a JSON list"
    try:
        value = json.loads(text) if text.strip() else kind()
    except json.JSONDecodeError as exc:
        raise ValueError(f"{source}: parameter {name!r} must be {what}: {exc}") from None
    if not isinstance(value, kind):
        raise ValueError(f"{source}: parameter {name!r} must be {what}, got {text!r}")
    return value


# -- ROS 2 parameters YAML -------------------------------------------------------------------
ROS2_NODE_NAME = "vlm_social_nav"
ROS2_PARAMS_FILE = Path(__file__).with_name("ros2_params.yaml")


def ros2_parameter_defaults() -> dict[str, Any]:
    """ROS 2 parameter names ('planner.dt') and declarable defaults.

    ROS 2 parameters are typed: mappings, empty lists and mixed lists become JSON strings;
    None-valued fields are left undeclared (the package default applies).
    """
    out = {}
    for name, value in parameter_defaults(".").items():
        if value is None:
            continue
        if isinstance(value, dict) or (isinstance(value, list) and not _uniform_list(value)):
            value = json.dumps(value, sort_keys=True)
        out[name] = value
    return out


def _uniform_list(value: list[Any]) -> bool:
    """A list ROS 2 can type: non-empty, all bool, all int, all float or all str."""
    return (
        bool(value)
        and len({type(v) for v in value}) == 1
        and (type(value[0]) in (bool, int, float, str))
    )


def ros2_params_yaml() -> str:
    """The ROS 2 parameters file (`ros2 run ... --ros-args --params-file`) with all defaults."""
    params = unflatten(ros2_parameter_defaults(), ".")
    header = (
        "# Parameters of the vlm_social_nav ROS 2 node, all at the package defaults.\n"
        "# Generated by vlm_social_nav.ros.params.ros2_params_yaml(); see docs/ros.md.\n"
    )
    body = yaml.safe_dump({ROS2_NODE_NAME: {"ros__parameters": params}}, sort_keys=True)
    return header + body


def ros2_topic(name: str) -> str:
    """A topic name in ROS 2 syntax: the ROS 1 private form '~advice' becomes '~/advice'."""
    if name.startswith("~") and not name.startswith("~/"):
        return "~/" + name[1:]
    return name


def unknown_parameters(names: list[str], sep: str = "/") -> list[str]:
    """The names that set no config field (typos), given every parameter set for the node.

    Names below a mapping field (`vlm_options/base_url`) belong to that mapping.
    """
    defaults = parameter_defaults(sep)
    mappings = [name + sep for name, value in defaults.items() if isinstance(value, dict)]
    return sorted(
        n for n in names if n not in defaults and not any(n.startswith(m) for m in mappings)
    )
