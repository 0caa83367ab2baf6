"""vlm_social_nav.ros.adapter: the safety rules and the policy call of every ROS tick."""

from __future__ import annotations

import numpy as np
import pytest

from vlm_social_nav.ros.adapter import STOP, PolicyAdapter
from vlm_social_nav.ros.params import RosNodeConfig
from vlm_social_nav.types import (
    Advice,
    Behavior,
    Command,
    Detection,
    LaserScan,
    Observation,
    PersonState,
    RobotState,
    SceneDescription,
    StepInfo,
)


class Plan:
    def __init__(self) -> None:
        self.trajectories = np.zeros((4, 5, 3))
        self.best_index = 2
        self.admissible = np.array([True, False, True, True])


class StandInPolicy:
    """Drives at a fixed command, records what it saw, can be told to fail."""

    name = "stand_in"

    def __init__(self) -> None:
        self.command = Command(0.3, 0.1)
        self.seen: list[Observation] = []
        self.resets = 0
        self.fail = False
        self.look_at_camera = False
        self.last_plan = Plan()

    def reset(self, seed: int | None = None) -> None:
        self.resets += 1

    def act(self, obs: Observation) -> Command:
        if self.fail:
            raise RuntimeError("planner exploded")
        if self.look_at_camera:
            obs.image()
        self.seen.append(obs)
        return self.command

    def step_info(self) -> StepInfo:
        advice = Advice(0.0, -0.2, weight=0.5, behavior=Behavior("right", "stop"))
        return StepInfo(advice=advice)

    def close(self) -> None:
        pass


SCAN = LaserScan(ranges=np.array([1.0, 2.0]), angle_min=0.0, angle_increment=np.pi / 2,
                 range_max=5.0)  # fmt: skip


@pytest.fixture
def adapter() -> PolicyAdapter:
    return PolicyAdapter(StandInPolicy(), RosNodeConfig(sensor_timeout_s=0.5))


def _feed(adapter: PolicyAdapter, t: float, state: RobotState | None = None) -> None:
    adapter.on_scan(SCAN, t)
    adapter.on_odom(state or RobotState(1.0, 2.0, np.pi / 2), t)


def test_no_goal_means_stop(adapter: PolicyAdapter) -> None:
    _feed(adapter, 0.0)
    result = adapter.tick(0.1)
    assert (result.command, result.reason) == (STOP, "no_goal")
    assert result.advice == {"t": 0.1, "active": False}


def test_fresh_sensors_and_goal_drive_the_policy(adapter: PolicyAdapter) -> None:
    adapter.on_goal((5.0, 5.0))
    _feed(adapter, 1.0)
    result = adapter.tick(1.2)
    assert (result.command, result.reason) == (Command(0.3, 0.1), "policy")
    obs = adapter.policy.seen[-1]
    assert obs.t == 1.2 and obs.goal == (5.0, 5.0) and obs.state.x == 1.0
    # scan points in the robot frame -> world obstacles: 1 m ahead of a robot facing +y
    np.testing.assert_allclose(obs.obstacles[0], [1.0, 3.0], atol=1e-12)
    np.testing.assert_allclose(obs.obstacles[1], [-1.0, 2.0], atol=1e-12)
    assert result.advice["behavior"] == "Move right with stop" and result.advice["weight"] == 0.5
    assert [m.ns for m in result.markers] == ["candidates"] * 4 + ["chosen"]


@pytest.mark.parametrize("stale", ["scan", "odom"])
def test_stale_scan_or_odometry_means_stop(adapter: PolicyAdapter, stale: str) -> None:
    adapter.on_goal((5.0, 5.0))
    _feed(adapter, 0.0)
    if stale == "scan":
        adapter.on_odom(RobotState(1.0, 2.0, 0.0), 0.9)
    else:
        adapter.on_scan(SCAN, 0.9)
    assert adapter.tick(0.45).reason == "policy"  # both still fresh
    result = adapter.tick(1.0)  # one of them 1.0 s old > 0.5 s
    assert (result.command, result.reason) == (STOP, f"stale_{stale}")
    _feed(adapter, 1.0)
    assert adapter.tick(1.1).reason == "policy"  # fresh data: driving again


def test_never_received_sensors_mean_stop(adapter: PolicyAdapter) -> None:
    adapter.on_goal((5.0, 5.0))
    assert adapter.tick(0.0).reason == "stale_scan"
    adapter.on_scan(SCAN, 0.0)
    assert adapter.tick(0.0).reason == "stale_odom"
    assert adapter.policy.seen == []


def test_goal_reached_stops_until_a_new_goal(adapter: PolicyAdapter) -> None:
    adapter.on_goal((1.1, 2.0))
    _feed(adapter, 0.0)
    assert adapter.tick(0.1).reason == "goal_reached"  # 0.1 m < 0.2 m tolerance
    _feed(adapter, 0.2, RobotState(0.5, 2.0, 0.0))  # drifted away: stays stopped
    assert adapter.tick(0.3).command == STOP
    resets = adapter.policy.resets
    adapter.on_goal((4.0, 2.0))  # a new goal is a new episode, reset on the tick's thread
    assert adapter.policy.resets == resets
    assert adapter.tick(0.3).reason == "policy"
    assert adapter.policy.resets == resets + 1
    adapter.tick(0.35)
    assert adapter.policy.resets == resets + 1


def test_failing_or_non_finite_policy_means_stop(adapter: PolicyAdapter) -> None:
    adapter.on_goal((5.0, 5.0))
    _feed(adapter, 0.0)
    adapter.policy.fail = True
    assert (adapter.tick(0.1).command, adapter.tick(0.1).reason) == (STOP, "policy_error")
    adapter.policy.fail = False
    adapter.policy.command = Command(float("inf"), 0.0)
    assert adapter.tick(0.1).reason == "policy_error"


def test_camera_frames_are_decoded_only_when_looked_at_and_only_while_fresh(
    adapter: PolicyAdapter,
) -> None:
    decoded = []

    def decode() -> np.ndarray:
        decoded.append(1)
        return np.zeros((2, 2, 3), np.uint8)

    adapter.on_goal((5.0, 5.0))
    _feed(adapter, 0.0)
    adapter.on_image(decode, 0.0)
    adapter.tick(0.1)
    assert decoded == []  # the policy did not look: no decoding
    adapter.policy.look_at_camera = True
    adapter.tick(0.2)
    assert decoded == [1] and adapter.policy.seen[-1].has_image
    _feed(adapter, 1.5)
    adapter.tick(1.5)  # the frame is 1.5 s old > image_timeout_s = 1.0
    assert adapter.policy.seen[-1].render is None and decoded == [1]


def test_simulator_truth_reaches_the_observation_only_while_fresh(adapter: PolicyAdapter) -> None:
    scene = SceneDescription(people=(PersonState(2.0, 0.0, -1.0, 0.0, 0.25),))
    person = Detection("person", (10.0, 10.0, 40.0, 150.0))
    adapter.on_goal((5.0, 5.0))
    _feed(adapter, 0.0)
    adapter.tick(0.1)
    assert adapter.policy.seen[-1].scene is None and adapter.policy.seen[-1].truth is None
    adapter.on_truth(scene, [person], 0.1)
    adapter.tick(0.2)
    obs = adapter.policy.seen[-1]
    assert obs.scene == scene and obs.truth.from_projection() == [person]
    _feed(adapter, 1.0)
    adapter.tick(1.0)  # the truth is 0.9 s old > sensor_timeout_s
    assert adapter.policy.seen[-1].scene is None and adapter.policy.seen[-1].truth is None
