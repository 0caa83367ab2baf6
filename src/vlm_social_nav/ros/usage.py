"""`vsn-ros1 --help` / `vsn-ros2 --help` and `--debug`: handled before rospy or rclpy is
imported, so help never needs a robot, a master or a ROS installation."""

from __future__ import annotations

import json

from vlm_social_nav import errors
from vlm_social_nav.ros.params import parameter_defaults

HELP_FLAGS = ("-h", "--help")
DEBUG_FLAG = "--debug"


def wants_help(argv: list[str]) -> bool:
    """Whether the command line (without the program name) asks for help."""
    return any(arg in HELP_FLAGS for arg in argv)


def take_debug(argv: list[str]) -> list[str]:
    """`argv` without `--debug`; debug mode on when it was there (errors.set_debug)."""
    if DEBUG_FLAG in argv:
        errors.set_debug()
    return [arg for arg in argv if arg != DEBUG_FLAG]


def _value(value: object) -> str:
    return json.dumps(value) if isinstance(value, (dict, list, type(None))) else str(value)


def usage(program: str, ros: int) -> str:
    """The help text: how to run the node and every parameter with its default."""
    if ros == 1:
        head = (
            f"usage: {program} [--debug] [ROS remappings] [_PARAM:=VALUE ...]\n\n"
            "The vlm_social_nav policy as a ROS 1 node (rospy). Needs a running ROS master\n"
            "($ROS_MASTER_URI). Parameters are private (`_planner/dt:=0.1` on the command line,\n"
            "or ~planner/dt on the parameter server); mappings are YAML/JSON values.\n"
        )
        sep, pattern = "/", "  _{name}:={value}"
    else:
        head = (
            f"usage: {program} [--debug] --ros-args [-p PARAM:=VALUE ...] [--params-file FILE]\n\n"
            "The vlm_social_nav policy as a ROS 2 node (rclpy). Parameters use dotted names\n"
            "(`-p planner.dt:=0.1`); mappings are JSON strings; the shipped ros2_params.yaml\n"
            "holds them all.\n"
        )
        sep, pattern = ".", "  -p {name}:={value}"
    lines = [
        head,
        f"  --debug     on an error, print the full traceback (also ${errors.DEBUG_ENV}=1)",
        "  -h, --help  print this help and exit\n",
        "Exit codes: 0 stopped cleanly, 2 bad parameters / missing file or key / no master,",
        "1 internal error (traceback file named), 130 interrupted. See docs/ros.md.\n",
        "Parameters (defaults):",
    ]
    for name, value in sorted(parameter_defaults(sep).items()):
        lines.append(pattern.format(name=name, value=_value(value)))
    return "\n".join(lines)
