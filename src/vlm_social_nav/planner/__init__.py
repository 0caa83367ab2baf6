"""The DWA local planner with pluggable critics (paper section III, eq. 1 and 4).

    from vlm_social_nav.planner import DWAConfig, DWAPlanner, Plan
    plan = DWAPlanner(DWAConfig()).plan(state, goal, obstacles, advice=None)
    plan.command  # types.Command

Imports only `vlm_social_nav.types` and `vlm_social_nav.social.scoring` of the package.
"""

from vlm_social_nav.planner.config import DWAConfig
from vlm_social_nav.planner.critics import (
    CRITICS,
    Critic,
    CriticConfig,
    PlanContext,
    register_critic,
    weight_field,
)
from vlm_social_nav.planner.dwa import DWAPlanner, Plan, warm_up
from vlm_social_nav.planner.speed_limit import SocialSpeedLimitConfig, social_speed_cap
from vlm_social_nav.planner.window import DynamicWindow, dynamic_window, sample_window

__all__ = [
    "CRITICS",
    "Critic",
    "CriticConfig",
    "DWAConfig",
    "DWAPlanner",
    "DynamicWindow",
    "Plan",
    "PlanContext",
    "SocialSpeedLimitConfig",
    "dynamic_window",
    "register_critic",
    "sample_window",
    "social_speed_cap",
    "warm_up",
    "weight_field",
]
