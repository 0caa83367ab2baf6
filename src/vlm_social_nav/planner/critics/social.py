"""Social critic (C_social, paper eq. 4): follow the VLM's preferred action (v_h, w_h).

C_social = advice.weight * fade * (w_l * |v - v_h| + w_a * |w - w_h|), zero without advice
(a "speed up" in the open: w_l * max(v_h - v, 0) in the linear term, below).
The preferred action comes from the social scoring module (paper eq. 3); here it is just
numbers. Its weight is the paper's gamma (eq. 1; `DWAConfig(gamma=...)` sets it).

Advice with `heading == "path"` (the advisor's fast layer, beyond the paper): w_h is taken
against the way to the goal, w_h' = clip(w_h + path_gain * wrap(bearing - theta), +-max yaw
rate), bearing the heading along the free-space path at the robot (`PlanContext.goal_bearing`,
the heading critic's), so "straight" steers back onto the way instead of holding a heading an
earlier "left" left the robot with. With `heading == "robot"` (the paper) w_h is used as it is.

A side step (beyond the paper): a "left" or "right" against the way that was asked about a
person with no door in view (`Advice.cues`, `is_side_step`) turns at `side_step_rate` with the
sign of w_h, pulled back by `side_step_gain`: w_h' = clip(side_step_rate * sign(w_h) +
side_step_gain * wrap(bearing - theta), +-max yaw rate). Held, it settles side_step_rate /
side_step_gain (0.5 / 0.4 = 1.25 rad) off the way where no other critic pulls back: room to
pass people walking toward the robot. With a door in view a turn is one toward the gap, and a
wide one overshoots it: those keep w_h and path_gain.

A "speed up" in the open (beyond the paper): while no tracked person is within
`speed_up_floor_clearance` of the robot (surface to surface), a "speed up" is a floor, not a
target: its linear term is w_l * max(v_h - v, 0), so candidates faster than v_h cost nothing
more. Eq. 3 adds delta_s to the speed of the moment the question was asked, so a robot that
set off from rest was held at 0.15 m/s until the next answer and climbed to its cruise speed
in stairs of 0.15 m/s, one per answer (about 2 s), where without advice it accelerates at its
limit: the answer meant to speed it up slowed it down. Near people, and with a door in view
(`Advice.cues`: people step out of a door unseen), the paper's |v - v_h| stays: there the
stairs are a careful acceleration. The default, 2 m, is the social speed limit's `d_far`, the
clearance beyond which nothing caps the speed for people.

fade = min(1, d_goal / goal_fade) (beyond the paper): within `goal_fade` metres of the goal
the advice fades out linearly, so an answer about the way ahead ("speed up", "constant",
"right") cannot carry the robot past its goal or hold it off it; 0 turns the fade off. A
stop is not faded: firm stops are the planner's constraint (`DWAConfig.firm_stop_weight`).
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field

from vlm_social_nav.planner.critics.base import Critic, CriticConfig, PlanContext, register_critic
from vlm_social_nav.planner.rollout import Trajectories
from vlm_social_nav.planner.speed_limit import nearest_person_clearance
from vlm_social_nav.social.scoring import social_cost
from vlm_social_nav.types import Advice


class SocialConfig(CriticConfig):
    w_l: float = Field(
        4.0, ge=0, allow_inf_nan=False, description="linear term of C_social (eq. 4) [1/(m/s)]"
    )
    w_a: float = Field(
        1.5, ge=0, allow_inf_nan=False, description="angular term of C_social (eq. 4) [1/(rad/s)]"
    )
    side_step_rate: float | None = Field(
        0.5,
        ge=0,
        allow_inf_nan=False,
        description="advice with heading 'path' asked about a person and no door (cue "
        "'person', not 'door'): the turn rate of 'left' and 'right' in place of "
        "the direction table's |w_h| [rad/s]; None: no side step, w_h as it is",
    )
    side_step_gain: float = Field(
        0.4,
        ge=0,
        allow_inf_nan=False,
        description="the side step's turn rate per radian of heading error to the way added "
        "to side_step_rate; held, it settles side_step_rate / side_step_gain off the way [1/s]",
    )
    path_gain: float = Field(
        1.0,
        ge=0,
        allow_inf_nan=False,
        description="advice with heading 'path': the turn rate per radian of heading error to "
        "the way to the goal added to w_h [1/s]",
    )
    speed_up_floor_clearance: float | None = Field(
        2.0,
        ge=0,
        allow_inf_nan=False,
        description="a 'speed up' asked with no door in view while no tracked person is "
        "within this clearance (surface to surface) is a floor: w_l * max(v_h - v, 0) instead "
        "of w_l * |v - v_h| (beyond the paper; module docstring) [m]; None: always |v - v_h|",
    )
    goal_fade: float = Field(
        1.5,
        ge=0,
        allow_inf_nan=False,
        description="the advice fades out linearly within this distance of the goal (beyond "
        "the paper) [m]; 0: no fade",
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
        w_h = advice.w_h
        if advice.heading == "path":
            w_h = path_turn(self.context, w_h, own, side_step=is_side_step(advice))
        v = trajectories.v
        if speed_up_is_floor(self.context, advice, own.speed_up_floor_clearance):
            # |min(v, v_h) - v_h| = max(v_h - v, 0): faster than v_h costs nothing more
            v = np.minimum(v, advice.v_h)
        cost = social_cost(v, trajectories.w, advice.v_h, w_h, own.w_l, own.w_a)  # eq. 4
        return advice.weight * goal_fade(self.context, own.goal_fade) * cost


def speed_up_is_floor(context: PlanContext, advice: Advice, clearance: float | None) -> bool:
    """True for a "speed up" asked with no door in view (`Advice.cues`) while no tracked
    person (ahead or behind) is within `clearance` [m] of the robot, surface to surface
    (module docstring); False when `clearance` is None."""
    if clearance is None or advice.behavior is None or advice.behavior.speed != "speed up":
        return False
    if "door" in advice.cues:  # people come through doors unseen: no floor near one
        return False
    radius = context.config.limits.radius
    nearest = nearest_person_clearance(context.state, context.people, radius, behind=True)
    return nearest >= clearance


def is_side_step(advice: Advice) -> bool:
    """True for a "left" or "right" (w_h != 0) asked about a person with no door in view: a
    turn to make room for people, not one toward a door gap."""
    return advice.w_h != 0.0 and "person" in advice.cues and "door" not in advice.cues


def path_turn(
    context: PlanContext, w_h: float, config: SocialConfig, side_step: bool = False
) -> float:
    """w_h against the way: turn + gain * wrap(bearing - theta), clipped to +-max yaw rate;
    turn, gain = w_h, path_gain, or for a side step (with side_step_rate set)
    side_step_rate with w_h's sign, side_step_gain."""
    state = context.state
    bearing = context.goal_bearing(np.array([state.x]), np.array([state.y]), follow_path=True)
    error = math.remainder(float(bearing[0]) - state.theta, 2 * math.pi)
    turn, gain = w_h, config.path_gain
    if side_step and config.side_step_rate is not None and w_h != 0.0:
        turn, gain = math.copysign(config.side_step_rate, w_h), config.side_step_gain
    limit = context.config.limits.max_yaw_rate
    return min(max(turn + gain * error, -limit), limit)


def goal_fade(context: PlanContext, fade: float) -> float:
    """min(1, d_goal / fade): 1 far from the goal, 0 at it (1 when fade is 0)."""
    if fade <= 0:
        return 1.0
    d_goal = math.hypot(context.goal[0] - context.state.x, context.goal[1] - context.state.y)
    return min(1.0, d_goal / fade)
