"""The `dwa` policy: the Dynamic Window Approach planner alone, with no social cost.

The paper's DWA baseline (Table I): goal, obstacle and speed critics over the lidar's obstacle
points. It never looks at the camera, so it costs no rendering.
"""

from __future__ import annotations

from typing import Any

from pydantic import ConfigDict, Field

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.planner import DWAConfig, DWAPlanner, Plan
from vlm_social_nav.policies.base import checked_observation, register_policy
from vlm_social_nav.types import Command, Observation, StepInfo


class DWAPolicyOptions(FiniteModel):
    """Options of the `dwa` policy (`make_policy("dwa", planner={...})`)."""

    model_config = ConfigDict(extra="forbid")

    planner: DWAConfig = Field(
        default_factory=DWAConfig,
        description="the DWA planner: a DWAConfig or a mapping of its fields (each with its "
        "unit, docs/planner.md); default DWAConfig(), the paper's settings",
    )


@register_policy("dwa", options=DWAPolicyOptions)
class DWAPolicy:
    """Observation -> DWAPlanner.plan(state, goal, obstacles) -> Command."""

    name = "dwa"

    def __init__(self, options: DWAPolicyOptions | None = None) -> None:
        options = options if options is not None else DWAPolicyOptions()
        self.planner_config: DWAConfig = options.planner
        self.planner = DWAPlanner(self.planner_config)
        self.last_plan: Plan | None = None

    def reset(self, seed: int | None = None) -> None:
        self.last_plan = None
        self.planner.reset()

    def act(self, obs: Observation) -> Command:
        obs = checked_observation(obs, "DWAPolicy.act")
        self.last_plan = self.planner.plan(obs.state, obs.goal, obs.obstacles, advice=None)
        return self.last_plan.command

    def step_info(self) -> StepInfo:
        return StepInfo()

    def stats(self) -> dict[str, Any]:
        return {}

    def close(self) -> None:
        pass
