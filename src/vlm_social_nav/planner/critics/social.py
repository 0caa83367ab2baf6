"""Social critic (C_social, paper eq. 4): follow the VLM's preferred action (v_h, w_h).

C_social = advice.weight * (w_l * |v - v_h| + w_a * |w - w_h|), zero without advice. The
preferred action comes from the social scoring module (paper eq. 3); here it is just numbers.
"""

from __future__ import annotations

import numpy as np

from vlm_social_nav.planner.critics.base import Critic, register_critic
from vlm_social_nav.planner.rollout import Trajectories
from vlm_social_nav.social.scoring import social_cost


@register_critic("social")
class SocialCritic(Critic):
    weight_field = "gamma"

    def score(self, trajectories: Trajectories) -> np.ndarray:
        ctx = self.context
        advice = ctx.advice
        if advice is None or advice.weight == 0:
            return np.zeros(len(trajectories))
        cfg = ctx.config
        cost = social_cost(trajectories.v, trajectories.w, advice.v_h, advice.w_h, cfg.w_l, cfg.w_a)
        return advice.weight * cost
