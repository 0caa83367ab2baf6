"""The control tick both ROS nodes run, without ROS: latest sensors -> policy -> command.

The nodes' subscriber callbacks only store the latest message (`on_scan`, `on_odom`, ...);
a timer calls `tick(now)`, which applies the safety rules and otherwise asks the policy, the
same `Policy` object the simulator drives. The policy's advisor runs the VLM on its own worker
thread (mode "thread"), so neither callbacks nor ticks ever wait for a VLM.

Safety rules, checked in this order, each giving a zero command:
- no goal yet;
- no scan (or cloud) or odometry received within `sensor_timeout_s`;
- goal reached (within `goal_tolerance_m`): the robot stays stopped until a new goal;
- the policy raised, or returned a non-finite command.
"""

from __future__ import annotations

import logging
import math
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vlm_social_nav.planner import warm_up
from vlm_social_nav.policies.base import Policy
from vlm_social_nav.ros.convert import (
    MarkerLine,
    RelayedTruth,
    advice_record,
    plan_marker_lines,
    rollout_marker_lines,
)
from vlm_social_nav.ros.params import RosNodeConfig
from vlm_social_nav.types import (
    Command,
    Detection,
    LaserScan,
    Observation,
    RobotState,
    SceneDescription,
    StepInfo,
    robot_to_world,
)

STOP = Command(v=0.0, w=0.0)
log = logging.getLogger(__name__)


@dataclass
class TickResult:
    """What one tick decided: the command, why, and what to publish beside it."""

    command: Command
    reason: str  # "policy", "no_goal", "stale_scan", "stale_odom", "goal_reached", "policy_error"
    advice: dict[str, Any] = field(default_factory=dict)  # the advice topic's JSON object
    markers: list[MarkerLine] = field(default_factory=list)
    info: StepInfo = field(default_factory=StepInfo)  # the policy's step_info()


@dataclass
class _Stamped:
    value: Any
    t: float  # receipt time on the node's clock [s]


class PolicyAdapter:
    """Holds the latest sensor data and turns it into one command per tick."""

    def __init__(self, policy: Policy, config: RosNodeConfig | None = None) -> None:
        self.policy = policy
        self.config = config or RosNodeConfig()
        # the planner's compiled loops now (seconds on a fresh install), not in the first tick
        warm_up()
        self._lock = threading.Lock()
        self._scan: _Stamped | None = None
        self._odom: _Stamped | None = None
        self._image: _Stamped | None = None  # (decoder callable) -> HxWx3 RGB
        self._truth: _Stamped | None = None  # (scene, RelayedTruth)
        self._goal: tuple[float, float] | None = None
        self._goal_reached = False
        self._new_goal = False
        self.last: TickResult | None = None

    # -- callbacks (any thread) -----------------------------------------------------------
    def on_scan(self, scan: LaserScan, t: float) -> None:
        with self._lock:
            self._scan = _Stamped(scan, t)

    def on_odom(self, state: RobotState, t: float) -> None:
        with self._lock:
            self._odom = _Stamped(state, t)

    def on_image(self, decode: Callable[[], np.ndarray], t: float) -> None:
        """Store a frame undecoded: it is decoded only if the advisor queries the VLM."""
        with self._lock:
            self._image = _Stamped(decode, t)

    def on_truth(
        self, scene: SceneDescription | None, detections: Sequence[Detection], t: float
    ) -> None:
        """Simulator ground truth (simulation only): for the oracle and ground_truth detector."""
        with self._lock:
            self._truth = _Stamped((scene, RelayedTruth(tuple(detections))), t)

    def on_goal(self, goal: tuple[float, float]) -> None:
        """A new goal starts a new episode: the next tick clears the policy's advice and
        histories (on the tick's thread: only that thread ever touches the policy)."""
        with self._lock:
            self._goal = (float(goal[0]), float(goal[1]))
            self._goal_reached = False
            self._new_goal = True

    @property
    def goal(self) -> tuple[float, float] | None:
        return self._goal

    # -- the control tick (timer thread) --------------------------------------------------
    def tick(self, now: float) -> TickResult:
        with self._lock:
            goal, scan, odom = self._goal, self._scan, self._odom
            image, truth = self._image, self._truth
            new_goal, self._new_goal = self._new_goal, False
        if new_goal:
            self.policy.reset()
        timeout = self.config.sensor_timeout_s
        if goal is None:
            return self._stop("no_goal", now)
        if scan is None or now - scan.t > timeout:
            return self._stop("stale_scan", now)
        if odom is None or now - odom.t > timeout:
            return self._stop("stale_odom", now)
        state: RobotState = odom.value
        if self._goal_reached or math.hypot(goal[0] - state.x, goal[1] - state.y) <= (
            self.config.goal_tolerance_m
        ):
            self._goal_reached = True
            return self._stop("goal_reached", now)

        fresh_image = image is not None and now - image.t <= self.config.image_timeout_s
        scene, relayed = None, None
        if truth is not None and now - truth.t <= timeout:
            scene, relayed = truth.value
        obs = Observation(
            t=now,
            state=state,
            goal=goal,
            scan=scan.value,
            obstacles=robot_to_world(scan.value.points(), state),
            render=image.value if fresh_image else None,
            scene=scene,
            truth=relayed,
        )
        try:
            command = self.policy.act(obs)
            info = self.policy.step_info()
        except Exception:  # a failing policy must never leave the robot moving
            log.exception("policy %s failed; commanding zero velocity", self.policy.name)
            return self._stop("policy_error", now)
        if not (math.isfinite(command.v) and math.isfinite(command.w)):
            log.error("policy %s returned %s; commanding zero velocity", self.policy.name, command)
            return self._stop("policy_error", now)
        plan = getattr(self.policy, "last_plan", None)
        markers = []
        if plan is not None and self.config.max_markers >= 0:
            rollout = getattr(plan, "rollout", None)  # the planner's (K, T) x, y: no stacking
            if rollout is not None:
                markers = rollout_marker_lines(
                    rollout.x, rollout.y, plan.best_index, plan.admissible, self.config.max_markers
                )
            else:
                markers = plan_marker_lines(
                    plan.trajectories, plan.best_index, plan.admissible, self.config.max_markers
                )
        self.last = TickResult(
            command=command,
            reason="policy",
            advice=advice_record(info.advice, now),
            markers=markers,
            info=info,
        )
        return self.last

    def _stop(self, reason: str, now: float) -> TickResult:
        self.last = TickResult(command=STOP, reason=reason, advice=advice_record(None, now))
        return self.last
