"""Record a simulated episode as a rosbag2 (MCAP by default): `vsn run ... --bag DIR`.

`BagRecorder` wraps the episode's policy (the runner sees an ordinary Policy) and, at every
tick the policy acts, writes what a robot's `rosbag record` would hold, through
`vlm_social_nav.data.bags.BagWriter`:

    /scan                   sensor_msgs/LaserScan   the lidar, base frame
    /odom                   nav_msgs/Odometry       pose (odom frame) and velocity
    /camera/image_raw       sensor_msgs/Image       the egocentric camera, rgb8
    /cmd_vel                geometry_msgs/Twist     the command chosen this tick
    /goal                   geometry_msgs/PoseStamped  when the goal is first seen or changes
    /vlm_social_nav/advice  std_msgs/String         the advice JSON the ROS node publishes

Stamps are simulation time. The bag appears under its final name only when the episode ends
normally (`close()`); after `abort()` nothing is left.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from vlm_social_nav.data.bags import BagWriter, TopicMap
from vlm_social_nav.policies.base import Policy
from vlm_social_nav.ros.convert import advice_to_json
from vlm_social_nav.types import Command, Observation, StepInfo

ADVICE_TOPIC = "/vlm_social_nav/advice"


class BagRecorder:
    """A Policy that records each tick to a rosbag2 and delegates the decision to `policy`."""

    def __init__(
        self,
        policy: Policy,
        path: str | Path,
        topics: TopicMap | None = None,
        record_images: bool = True,
        storage: str = "mcap",  # or "sqlite3"; MCAP is ROS 2's default storage since Iron
    ) -> None:
        self.policy = policy
        self.name = policy.name
        self.planner_config = policy.planner_config
        self.record_images = record_images
        self.writer = BagWriter(path, topics=topics, version="ros2", storage=storage,
                                frame_id="odom", base_frame_id="base_footprint")  # fmt: skip
        self.path = self.writer.path
        self._goal: tuple[float, float] | None = None
        self.ticks = 0

    def reset(self, seed: int | None = None) -> None:
        self.policy.reset(seed)
        self._goal = None

    def act(self, obs: Observation) -> Command:
        command = self.policy.act(obs)
        t = float(obs.t)
        goal = (float(obs.goal[0]), float(obs.goal[1]))
        if goal != self._goal:
            self.writer.write_goal(t, goal)
            self._goal = goal
        if obs.scan is not None:
            self.writer.write_scan(t, obs.scan, frame_id="base_footprint")
        self.writer.write_odom(t, obs.state)
        if self.record_images:
            image = obs.image()  # rendered after the policy acted: it saw the same observation
            if image is not None:
                self.writer.write_image(t, image)
        self.writer.write_cmd(t, command)
        advice = self.policy.step_info().advice
        self.writer.write_string(t, advice_to_json(advice, t), topic=ADVICE_TOPIC)
        self.ticks += 1
        return command

    def step_info(self) -> StepInfo:
        return self.policy.step_info()

    def stats(self) -> dict[str, Any]:
        return self.policy.stats()

    def abort(self) -> None:
        """Drop the partial bag (the episode failed)."""
        self.writer.abort()

    def close(self) -> None:
        """Finish the bag under its final name, then close the wrapped policy."""
        try:
            self.writer.close()
        finally:
            self.policy.close()
