"""Social critic (C_social, paper eq. 4): follow the VLM's preferred action (v_h, w_h).

C_social = advice.weight * (w_l * |v - v_h| + w_a * |w - w_h|), zero without advice. The
preferred action comes from the social scoring module (paper eq. 3); here it is just numbers.
Its weight is the paper's gamma (eq. 1; `DWAConfig(gamma=...)` sets it).
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from vlm_social_nav.planner.critics.base import Critic, CriticConfig, register_critic
from vlm_social_nav.planner.rollout import Trajectories
from vlm_social_nav.social.scoring import social_cost


class SocialConfig(CriticConfig):
    w_l: float = Field(
        4.0, ge=0, allow_inf_nan=False, description="linear term of C_social (eq. 4) [1/(m/s)]"
    )
    w_a: float = Field(
        1.5, ge=0, allow_inf_nan=False, description="angular term of C_social (eq. 4) [1/(rad/s)]"
    )


@register_critic("social")
class SocialCritic(Critic):
    config_type = SocialConfig
    config: SocialConfig

    def score(self, trajectories: Trajectories) -> np.ndarray:
        advice = self.context.advice
        if advice is None or advice.weight == 0:
            return np.zeros(len(trajectories))
        own = self.config
        cost = social_cost(trajectories.v, trajectories.w, advice.v_h, advice.w_h, own.w_l, own.w_a)
        return advice.weight * cost
