"""Record demonstrations (`vsn bc collect`): the human-like expert driven through randomised open
crowd scenes, one rosbag2 bag per episode (/scan, /odom, /cmd_vel, /goal at every tick).

Like the paper's BC data (SCAND: general human teleoperation), the scenes are not evaluation
scenarios: a scene whose `expected` behaviour is not "none" (one the judge tests a behaviour
in) is refused. Episodes in which the expert collides are dropped (a teleoperator's log
would not keep them), so the data shows only good driving; the count is reported.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from pydantic import ConfigDict, Field

from vlm_social_nav.bc.expert import ExpertConfig, HumanLikeExpert
from vlm_social_nav.data.bags import BagWriter
from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.sim.termination import TERMINATIONS, termination


class CollectConfig(FiniteModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    scenario: str = Field(
        "open_crowd",
        description="scene name or YAML path (its `expected` must be 'none': not an "
        "evaluation scenario)",
    )
    episodes: int = Field(30, ge=1, description="episodes to record")
    seed: int = Field(1000, description="first seed; episode i uses seed + i")
    keep_collisions: bool = Field(False, description="also keep episodes that end in collision")
    storage: str = Field("sqlite3", description="rosbag2 storage: sqlite3 or mcap")


def collect(
    out_dir: str | Path,
    config: CollectConfig | None = None,
    expert: ExpertConfig | None = None,
    progress: Callable[[int, str], None] | None = None,
) -> dict[str, Any]:
    """Record `config.episodes` episodes into `out_dir`/demo_<seed>; returns a summary."""
    from vlm_social_nav.sim.scenario import load_scenario
    from vlm_social_nav.sim.world import World, WorldConfig

    config = config or CollectConfig()
    scenario = load_scenario(config.scenario)
    if scenario.expected != "none":
        raise ValueError(
            f"scenario {scenario.name!r} expects {scenario.expected!r}, so it is an evaluation "
            "scenario: BC must be trained on scenes with expected: none (e.g. 'open_crowd')"
        )
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    world_config = WorldConfig()
    driver = HumanLikeExpert(expert, dt=world_config.dt)
    kept, terminations, samples = [], dict.fromkeys(TERMINATIONS, 0), 0
    for i in range(config.episodes):
        seed = config.seed + i
        world = World(scenario, world_config)
        path = out / f"demo_{seed:05d}"
        writer = BagWriter(path, storage=config.storage)
        try:
            obs = world.reset(seed)
            driver.reset()
            writer.write_goal(obs.t, obs.goal)
            while True:
                result = termination(world)
                if result is not None:
                    break
                cmd = driver.act(obs.state, obs.goal, obs.scan, obs.obstacles)
                if obs.scan is not None:
                    writer.write_scan(obs.t, obs.scan)
                writer.write_odom(obs.t, obs.state)
                writer.write_cmd(obs.t, cmd)
                samples += 1
                obs = world.step(cmd)
        except BaseException:
            writer.abort()
            raise
        finally:
            world.close()
        terminations[result] += 1
        if result == "collision" and not config.keep_collisions:
            writer.abort()
        else:
            writer.close()
            kept.append(path.name)
        if progress is not None:
            progress(i, result)
    return {
        "scenario": scenario.name,
        "episodes": config.episodes,
        "kept": kept,
        "terminations": terminations,
        "ticks": samples,
    }
