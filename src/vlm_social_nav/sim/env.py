"""A gymnasium environment over the MuJoCo world: `SocialNavEnv`, registered `VlmSocialNav-v0`.

    import gymnasium as gym
    import vlm_social_nav.sim.env  # registers the id
    env = gym.make("VlmSocialNav-v0", scenario="intersection")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

Observation (a `spaces.Dict`):
- `scan`: the lidar ranges (beams,) [m], float32, no-hit beams reported as `range_max`;
- `goal`: the goal in the robot frame (x forward, y left) [m], float32 (2,);
- `velocity`: the robot's current (v [m/s], w [rad/s]), float32 (2,);
- `image` (only with `EnvConfig.with_image`): the egocentric camera frame, HxWx3 uint8.

Action: (v, w) in [min_speed, max_speed] x [-max_yaw_rate, max_yaw_rate] (TurtleBot 2 limits);
the world integrates it under the acceleration limits, one control period per step.

Reward per step (every weight an `EnvConfig` field):

    r = progress_weight * (d_goal(before) - d_goal(after))       progress toward the goal [m]
        - time_penalty                                            every step
        - intrusion_penalty   if the nearest person is closer than comfort_distance (net of radii)
        + goal_reward         when the goal is reached (terminated)
        - collision_penalty   at a collision (terminated)

`terminated` at the goal or a collision, `truncated` at the scenario's timeout. `info` has
`termination` ("collision" | "goal" | "timeout" | None, `sim/termination.py`), `t` and
`distance_to_goal`.

Seeding: `reset(seed=N)` runs the world's episode N, exactly what `run_episode(.., seed=N)`
runs; `reset()` without a seed draws the next episode seed from the env's `np_random`.
"""

from __future__ import annotations

import math
import operator
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from pydantic import ConfigDict, Field

from vlm_social_nav.finite import FiniteModel, finite_array
from vlm_social_nav.io import validate_model
from vlm_social_nav.sim.scenario import Scenario, load_scenario
from vlm_social_nav.sim.termination import Termination, termination
from vlm_social_nav.sim.world import World, WorldConfig
from vlm_social_nav.types import Command, Observation, world_to_robot

ENV_ID = "VlmSocialNav-v0"


class EnvConfig(FiniteModel):
    """Observation content and reward weights of SocialNavEnv (see the module docstring)."""

    model_config = ConfigDict(extra="forbid")

    with_image: bool = Field(False, description="add the camera frame to the observation")
    progress_weight: float = Field(1.0, ge=0, description="reward per metre toward the goal")
    time_penalty: float = Field(0.01, ge=0, description="cost of every step")
    comfort_distance: float = Field(
        0.45, ge=0, description="intimate zone: closer to a person (net of radii) is penalised [m]"
    )
    intrusion_penalty: float = Field(0.1, ge=0, description="cost of a step inside it")
    goal_reward: float = Field(10.0, ge=0, description="bonus for reaching the goal")
    collision_penalty: float = Field(10.0, ge=0, description="cost of a collision")


def goal_in_robot_frame(obs: Observation) -> np.ndarray:
    """The goal (x forward, y left) [m] relative to the robot."""
    return world_to_robot(np.array([obs.goal], dtype=float), obs.state)[0]


def nearest_person_gap(world: World) -> float:
    """Distance from the robot's footprint to the nearest person's body [m] (inf if none)."""
    robot = world.robot
    gaps = [
        math.hypot(p.x - robot.x, p.y - robot.y) - p.radius - world.robot_radius
        for p in world.pedestrians
    ]
    return min(gaps, default=math.inf)


def _seed(seed: Any) -> int:
    """A seed as a Python int (numpy integers and 0-d integer arrays included); ValueError
    naming the argument otherwise."""
    try:
        return operator.index(seed)
    except TypeError:
        raise ValueError(
            f"SocialNavEnv.reset: seed must be an integer, got {type(seed).__name__}"
        ) from None


class SocialNavEnv(gym.Env):
    """One scenario of the simulator as a gymnasium environment (see the module docstring)."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        scenario: Scenario | str | Path = "frontal_approach",
        world_config: WorldConfig | dict[str, Any] | None = None,
        config: EnvConfig | dict[str, Any] | None = None,
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode={render_mode!r}: allowed are {self.metadata['render_modes']}"
            )
        self.render_mode = render_mode
        if not isinstance(scenario, Scenario | str | Path):
            raise ValueError(
                "SocialNavEnv: scenario must be a Scenario, a packaged scenario's name or a "
                f"YAML path, got {type(scenario).__name__}"
            )
        self.scenario = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        if isinstance(world_config, dict):
            world_config = validate_model(WorldConfig, world_config, "SocialNavEnv world_config")
        self.world_config = world_config or WorldConfig()
        if not isinstance(config, EnvConfig):
            config = validate_model(EnvConfig, config or {}, "SocialNavEnv config")
        self.config = config
        self.world = World(self.scenario, self.world_config)
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.world_config.dt)}

        limits = self.world_config.limits
        lidar, camera = self.world_config.lidar, self.world_config.camera
        self.range_max = float(lidar.range_max)
        space = {
            "scan": spaces.Box(0.0, self.range_max, (lidar.beams,), np.float32),
            "goal": spaces.Box(-np.inf, np.inf, (2,), np.float32),
            "velocity": spaces.Box(
                np.array([limits.min_speed, -limits.max_yaw_rate], np.float32),
                np.array([limits.max_speed, limits.max_yaw_rate], np.float32),
                dtype=np.float32,
            ),
        }
        if self.config.with_image:
            space["image"] = spaces.Box(0, 255, (camera.height, camera.width, 3), np.uint8)
        self.observation_space = spaces.Dict(space)
        self.action_space = spaces.Box(
            np.array([limits.min_speed, -limits.max_yaw_rate], np.float32),
            np.array([limits.max_speed, limits.max_yaw_rate], np.float32),
            dtype=np.float32,
        )
        self._obs: Observation | None = None
        self._distance = 0.0

    # -- gymnasium API -------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        if seed is not None:
            seed = _seed(seed)
        super().reset(seed=seed)
        episode_seed = int(self.np_random.integers(2**31 - 1)) if seed is None else int(seed)
        self._obs = self.world.reset(episode_seed)
        self._distance = self._goal_distance()
        return self._observation(), {"seed": episode_seed, **self._info(None)}

    def step(
        self, action: np.ndarray
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        low, high = self.action_space.low, self.action_space.high
        v, w = np.clip(finite_array(action, "SocialNavEnv.step: action (v, w)", (2,)), low, high)
        self._obs = self.world.step(Command(float(v), float(w)))
        distance = self._goal_distance()
        c = self.config
        reward = c.progress_weight * (self._distance - distance) - c.time_penalty
        self._distance = distance
        if nearest_person_gap(self.world) < c.comfort_distance:
            reward -= c.intrusion_penalty
        end = termination(self.world)
        if end == "collision":
            reward -= c.collision_penalty
        elif end == "goal":
            reward += c.goal_reward
        terminated = end in ("collision", "goal")
        truncated = end == "timeout"
        return self._observation(), float(reward), terminated, truncated, self._info(end)

    def render(self) -> np.ndarray | None:
        if self.render_mode == "rgb_array":
            return self.world.render_camera()
        return None

    def close(self) -> None:
        if self.world is not None:
            self.world.close()
            self.world = None  # type: ignore[assignment]

    # -- helpers -------------------------------------------------------------------------------
    def _goal_distance(self) -> float:
        assert self._obs is not None
        s = self._obs.state
        return math.hypot(self._obs.goal[0] - s.x, self._obs.goal[1] - s.y)

    def _observation(self) -> dict[str, np.ndarray]:
        obs = self._obs
        assert obs is not None
        if obs.scan is not None:
            ranges = np.asarray(obs.scan.ranges, dtype=float)
            ranges = np.where(np.isfinite(ranges), ranges, self.range_max)
        else:
            ranges = np.full(self.observation_space["scan"].shape, self.range_max)
        out = {
            "scan": np.clip(ranges, 0.0, self.range_max).astype(np.float32),
            "goal": goal_in_robot_frame(obs).astype(np.float32),
            "velocity": np.array([obs.state.v, obs.state.w], dtype=np.float32),
        }
        if self.config.with_image:
            out["image"] = np.array(obs.image(), dtype=np.uint8, copy=True)
        return out

    def _info(self, end: Termination | None) -> dict[str, Any]:
        assert self._obs is not None
        return {"termination": end, "t": float(self._obs.t), "distance_to_goal": self._distance}


if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="vlm_social_nav.sim.env:SocialNavEnv")
