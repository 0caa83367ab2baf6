"""The BC network's configuration, apart from torch: numpy inference reads it too."""

from __future__ import annotations

from pydantic import ConfigDict, Field

from vlm_social_nav.bc.features import FeatureConfig
from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.types import RobotLimits

_LIMITS = RobotLimits()


class BCModelConfig(FiniteModel):
    """Network shape, its input features and the output limits."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    features: FeatureConfig = Field(default_factory=FeatureConfig)
    hidden: tuple[int, ...] = Field((128, 128), description="hidden layer widths")
    min_speed: float = Field(_LIMITS.min_speed, description="lowest output v [m/s]")
    max_speed: float = Field(_LIMITS.max_speed, description="highest output v [m/s]")
    max_yaw_rate: float = Field(_LIMITS.max_yaw_rate, description="highest output |w| [rad/s]")
