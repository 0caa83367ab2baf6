"""Critics of the DWA planner, one file each, registered by name (see critics/base.py)."""

from __future__ import annotations

import importlib
import pkgutil

from vlm_social_nav.planner.critics.base import (
    CRITICS,
    Critic,
    PlanContext,
    make_critic,
    register_critic,
)

for _info in pkgutil.iter_modules(__path__):
    if _info.name != "base":
        importlib.import_module(f"{__name__}.{_info.name}")

__all__ = ["CRITICS", "Critic", "PlanContext", "make_critic", "register_critic"]
