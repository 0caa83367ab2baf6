# ruff: noqa: N999  (ROS 2 launch files are named *.launch.py)
"""ROS 2 launch file for the vlm_social_nav node (untested with the real `launch`: docs/ros.md).

    ROS_DIR=$(python -c "import vlm_social_nav.ros as r; print(r.__path__[0])")
    ros2 launch $ROS_DIR/vlm_social_nav.launch.py params_file:=my.yaml cmd_vel:=/cmd_vel_social

vlm_social_nav is a pip-installed Python package, not an ament package, so the node is
started as a process with the interpreter that has vlm_social_nav installed (the one running
this launch file), with the packaged parameters file as the default.
"""

from __future__ import annotations

import sys
from pathlib import Path

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess
from launch.substitutions import LaunchConfiguration

PARAMS = str(Path(__file__).with_name("ros2_params.yaml"))


def generate_launch_description() -> LaunchDescription:
    params_file = LaunchConfiguration("params_file")
    use_sim_time = LaunchConfiguration("use_sim_time")
    cmd_vel = LaunchConfiguration("cmd_vel")
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "params_file", default_value=PARAMS, description="node parameters (YAML)"
            ),
            DeclareLaunchArgument(
                "use_sim_time", default_value="false", description="follow /clock"
            ),
            DeclareLaunchArgument(
                "cmd_vel", default_value="/cmd_vel", description="where to publish commands"
            ),
            ExecuteProcess(
                cmd=[
                    sys.executable,
                    "-m",
                    "vlm_social_nav.ros.ros2_node",
                    "--ros-args",
                    "-r",
                    "__node:=vlm_social_nav",
                    "--params-file",
                    params_file,
                    "-p",
                    ["use_sim_time:=", use_sim_time],
                    "-p",
                    ["topics.cmd_vel:=", cmd_vel],
                ],
                output="screen",
                emulate_tty=True,
            ),
        ]
    )
