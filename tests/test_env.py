"""The gymnasium environment: API check, observation content, documented reward."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from vlm_social_nav.eval.runner import run_episode
from vlm_social_nav.sim.env import ENV_ID, EnvConfig, SocialNavEnv


def test_check_env_passes_through_gym_make():
    env = gym.make(ENV_ID, scenario="frontal_approach")
    check_env(env.unwrapped)
    env.close()


def test_check_env_with_camera_images():
    env = gym.make(
        ENV_ID, scenario="intersection", config={"with_image": True}, render_mode="rgb_array"
    ).unwrapped
    check_env(env)
    obs, _ = env.reset(seed=0)
    assert obs["image"].shape == (240, 320, 3) and obs["image"].dtype == np.uint8
    assert obs["image"].std() > 1.0  # not blank
    frame = env.render()
    assert frame.shape == (240, 320, 3)
    env.close()


def test_observation_matches_the_world():
    env = SocialNavEnv("frontal_approach")
    obs, info = env.reset(seed=4)
    state = env.world.robot
    gx, gy = env.world.goal
    distance = np.hypot(gx - state.x, gy - state.y)
    assert np.hypot(*obs["goal"]) == pytest.approx(distance, rel=1e-5)
    assert obs["goal"][0] > 0  # the robot starts facing its goal
    assert obs["scan"].shape == (env.world_config.lidar.beams,)
    assert np.all(obs["scan"] <= env.world_config.lidar.range_max)
    assert obs["scan"].min() < 2.0  # the corridor walls are close
    assert info["seed"] == 4 and info["termination"] is None
    obs, *_ = env.step(np.array([0.3, 0.0], np.float32))
    assert obs["velocity"][0] > 0
    env.close()


def test_reward_is_progress_minus_time_and_standing_still_costs():
    env = SocialNavEnv("frontal_approach")
    config = EnvConfig()
    _, info = env.reset(seed=1)
    before = info["distance_to_goal"]
    for _ in range(20):  # the person is far away: no intrusion, no terminal term
        _, reward, _, _, info = env.step(np.array([0.7, 0.0], np.float32))
        progress = before - info["distance_to_goal"]
        assert reward == pytest.approx(config.progress_weight * progress - config.time_penalty)
        before = info["distance_to_goal"]
    assert progress > 0.03
    env.reset(seed=1)
    still = [env.step(np.array([0.0, 0.0], np.float32))[1] for _ in range(10)]
    assert sum(still) == pytest.approx(-10 * config.time_penalty)
    env.close()


def test_episode_ends_like_the_runner_and_pays_the_goal_reward():
    # Drive the env with the commands the runner's DWA episode chose: same seed, same episode.
    record = run_episode("frontal_approach", "dwa", seed=2)
    env = SocialNavEnv("frontal_approach")
    env.reset(seed=2)
    terminated = truncated = False
    rewards = []
    for step in record.steps[:-1]:
        assert not (terminated or truncated)
        _, reward, terminated, truncated, info = env.step(
            np.array([step.cmd_v, step.cmd_w], np.float32)
        )
        rewards.append(reward)
    assert info["termination"] == record.termination
    if record.termination == "goal":
        assert terminated and not truncated
        assert rewards[-1] > EnvConfig().goal_reward - 1.0
    env.close()


def test_bad_render_mode_and_config():
    with pytest.raises(ValueError, match="render_mode"):
        SocialNavEnv(render_mode="human")
    with pytest.raises(ValueError, match="goal_reward"):
        SocialNavEnv(config={"goal_reward": -1.0})
