"""The subscriber callbacks the ROS 1 and ROS 2 nodes share.

Each callback converts its message with `vlm_social_nav.data.messages` (the conversion the
bag reader and the bag replay use too, on ROS 1, ROS 2 and rosbags messages alike) and
stores it in the `PolicyAdapter`; nothing here ticks the policy. A node mixes this class in
and provides `_now()` (its clock) and `_warn()` (its logger).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from vlm_social_nav.data import messages
from vlm_social_nav.data.clouds import cloud_msg_to_scan
from vlm_social_nav.io import one_line
from vlm_social_nav.ros import convert
from vlm_social_nav.ros.adapter import PolicyAdapter
from vlm_social_nav.ros.params import RosNodeConfig

DROP_WARN_S = 10.0  # [s] at most one "message dropped" warning per call site this often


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

    def _convert(self, topic: str, convert: Callable[[Any], Any], msg: Any) -> Any:
        """`convert(msg)`, or None with a throttled warning naming the topic and the field
        when the message is malformed (NaN or inf odometry, an empty scan, a wrong-size
        image, ...): it is dropped, so the data ages and the adapter's safety logic stops the
        robot once it is stale. Scan ranges that are NaN or inf are legal (REP 117)."""
        try:
            return convert(msg)
        except (ValueError, TypeError, AttributeError) as exc:
            self._warn(f"{topic}: message dropped: {one_line(str(exc))}", throttle_s=DROP_WARN_S)
            return None

    def _on_scan(self, msg: Any) -> None:
        scan = self._convert(self.config.topics.scan, messages.scan_from_msg, msg)
        if scan is not None:
            self.adapter.on_scan(scan, self._now())

    def _on_cloud(self, msg: Any) -> None:
        scan = self._convert(
            self.config.topics.cloud, lambda m: cloud_msg_to_scan(m, self.config.cloud), msg
        )
        if scan is not None:
            self.adapter.on_scan(scan, self._now())

    def _on_odom(self, msg: Any) -> None:
        state = self._convert(self.config.topics.odom, messages.state_from_odom, msg)
        if state is not None:
            self.adapter.on_odom(state, self._now())

    def _on_image(self, msg: Any) -> None:
        # the encoding and size are checked now: decoding would fail inside a tick
        decode = self._convert(self.config.topics.image, messages.image_decoder, msg)
        if decode is not None:
            self.adapter.on_image(decode, self._now())

    def _on_truth(self, msg: Any) -> None:
        truth = self._convert(
            self.config.topics.truth, lambda m: convert.truth_from_json(m.data), msg
        )
        if truth is not None:
            self.adapter.on_truth(*truth, self._now())

    def _on_goal(self, msg: Any) -> None:
        frame = msg.header.frame_id.lstrip("/")
        if frame and frame != self.config.frames.world:
            self._warn(
                f"goal in frame {frame!r} ignored: goals must be in the world frame "
                f"{self.config.frames.world!r} (no tf lookup)"
            )
            return
        goal = self._convert(self.config.topics.goal, messages.goal_from_pose, msg)
        if goal is not None:
            self.adapter.on_goal(goal)
