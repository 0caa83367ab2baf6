"""Critics of the DWA planner, one file each (a critic class and its config class), registered
by name in `CRITICS` (see critics/base.py); the registry imports this package's modules on its
first look-up, so a new critic is one new file here."""

from __future__ import annotations

from vlm_social_nav.planner.critics.base import (
    CRITICS,
    Critic,
    CriticConfig,
    PlanContext,
    register_critic,
    weight_field,
)

__all__ = ["CRITICS", "Critic", "CriticConfig", "PlanContext", "register_critic", "weight_field"]
