"""The subscriber callbacks the ROS 1 and ROS 2 nodes share.

Each callback converts its message with `vlm_social_nav.data.messages` (the conversion the
bag reader and the bag replay use too, on ROS 1, ROS 2 and rosbags messages alike) and
stores it in the `PolicyAdapter`; nothing here ticks the policy. A node mixes this class in
and provides `_now()` (its clock) and `_warn()` (its logger).
"""

from __future__ import annotations

from typing import Any

from vlm_social_nav.data import messages
from vlm_social_nav.data.clouds import cloud_msg_to_scan
from vlm_social_nav.ros import convert
from vlm_social_nav.ros.adapter import PolicyAdapter
from vlm_social_nav.ros.params import RosNodeConfig


class SensorCallbacks:
    """Store-and-return callbacks for scan, point cloud, odometry, image, truth and goal."""

    adapter: PolicyAdapter
    config: RosNodeConfig

    def _now(self) -> float:
        """The node's clock [s]."""
        raise NotImplementedError

    def _warn(self, text: str, throttle_s: float | None = None) -> None:
        """Log a warning, at most once per `throttle_s` when given."""
        raise NotImplementedError

    def _on_scan(self, msg: Any) -> None:
        self.adapter.on_scan(messages.scan_from_msg(msg), self._now())

    def _on_cloud(self, msg: Any) -> None:
        self.adapter.on_scan(cloud_msg_to_scan(msg, self.config.cloud), self._now())

    def _on_odom(self, msg: Any) -> None:
        self.adapter.on_odom(messages.state_from_odom(msg), self._now())

    def _on_image(self, msg: Any) -> None:
        try:  # the encoding is checked now: decoding would fail inside a tick
            decode = messages.image_decoder(msg)
        except ValueError as exc:
            self._warn(f"camera frame dropped: {exc}", throttle_s=10.0)
            return
        self.adapter.on_image(decode, self._now())

    def _on_truth(self, msg: Any) -> None:
        scene, detections = convert.truth_from_json(msg.data)
        self.adapter.on_truth(scene, detections, self._now())

    def _on_goal(self, msg: Any) -> None:
        frame = msg.header.frame_id.lstrip("/")
        if frame and frame != self.config.frames.world:
            self._warn(
                f"goal in frame {frame!r} ignored: goals must be in the world frame "
                f"{self.config.frames.world!r} (no tf lookup)"
            )
            return
        try:
            self.adapter.on_goal(messages.goal_from_pose(msg))
        except ValueError as exc:
            self._warn(f"goal ignored: {exc}")
