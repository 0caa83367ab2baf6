"""The `dwa` policy: the Dynamic Window Approach planner alone, with no social cost.

The paper's DWA baseline (Table I): goal, obstacle and speed critics over the lidar's obstacle
points. It never looks at the camera, so it costs no rendering.
"""

from __future__ import annotations

from typing import Any

from vlm_social_nav.planner import DWAConfig, DWAPlanner, Plan
from vlm_social_nav.policies.base import register_policy
from vlm_social_nav.types import Command, Observation, StepInfo


def as_config(value: Any, model: type, option: str) -> Any:
    """Accept a config object, a dict of its fields (from YAML or the CLI), or None (defaults).

    A wrong type or field gives a ValueError naming the policy option.
    """
    if value is None:
        return model()
    if isinstance(value, model):
        return value
    if isinstance(value, dict):
        try:
            return model(**value)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"policy option {option!r}: {exc}") from exc
    raise ValueError(
        f"policy option {option!r} must be a {model.__name__} or a dict of its fields, "
        f"got {type(value).__name__}"
    )


class DWAPolicy:
    """Observation -> DWAPlanner.plan(state, goal, obstacles) -> Command."""

    name = "dwa"

    def __init__(self, planner: DWAConfig | dict[str, Any] | None = None) -> None:
        self.planner_config: DWAConfig = as_config(planner, DWAConfig, "planner")
        self.planner = DWAPlanner(self.planner_config)
        self.last_plan: Plan | None = None

    def reset(self, seed: int | None = None) -> None:
        self.last_plan = None
        self.planner.reset()

    def act(self, obs: Observation) -> Command:
        self.last_plan = self.planner.plan(obs.state, obs.goal, obs.obstacles, advice=None)
        return self.last_plan.command

    def step_info(self) -> StepInfo:
        return StepInfo()

    def stats(self) -> dict[str, Any]:
        return {}

    def close(self) -> None:
        pass


@register_policy("dwa")
def make_dwa_policy(**options: Any) -> DWAPolicy:
    """Options: `planner` (a DWAConfig or a dict of its fields)."""
    unknown = sorted(set(options) - {"planner"})
    if unknown:
        raise ValueError(f"unknown option(s) {unknown} for policy 'dwa': allowed are ['planner']")
    return DWAPolicy(**options)
