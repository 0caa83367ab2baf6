"""A "speed up" in the open is a floor, not a target (planner/critics/social.py).

Eq. 3 makes a "speed up" v_h = v_t + 0.15 m/s, v_t the speed when the question was asked, and
eq. 4 prices |v - v_h|: a robot told to speed up from rest was held at 0.15 m/s until the next
answer. With no tracked person within `speed_up_floor_clearance` (2 m, surface to surface) the
linear term is w_l * max(v_h - v, 0); nearer people keep |v - v_h|. Every cost below is worked
out by hand from w_l = 4 1/(m/s) and w_a = 1.5 1/(rad/s) (SocialConfig's defaults).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vlm_social_nav.planner import DWAConfig, DWAPlanner
from vlm_social_nav.planner.critics.base import PlanContext
from vlm_social_nav.planner.critics.social import SocialConfig, SocialCritic, speed_up_is_floor
from vlm_social_nav.planner.rollout import rollout
from vlm_social_nav.planner.window import DynamicWindow
from vlm_social_nav.types import Advice, Behavior, RobotLimits, RobotState, TrackedPerson

# the robot's radius and the people's: 0.25 m each, so a centre 2.5 m away is exactly 2 m clear
LIMITS = RobotLimits(radius=0.25)


def advice(speed: str, v_h: float = 0.3, w_h: float = 0.0, cues=("person",)) -> Advice:
    return Advice(v_h=v_h, w_h=w_h, weight=1.0, behavior=Behavior("straight", speed), cues=cues)


def person(x: float, y: float) -> TrackedPerson:
    return TrackedPerson(id=1, x=x, y=y, vx=0.0, vy=0.0, radius=0.25)


def context(given: Advice, people: tuple[TrackedPerson, ...] = ()) -> PlanContext:
    """The robot at the origin heading +x, the goal 10 m ahead (no goal fade), candidates at
    0.1, 0.3 and 0.5 m/s going straight and one at 0.1 m/s turning at 0.2 rad/s."""
    state = RobotState(0.0, 0.0, 0.0, 0.3, 0.0)
    candidates = np.array([[0.1, 0.0], [0.3, 0.0], [0.5, 0.0], [0.1, 0.2]])
    return PlanContext(
        state=state,
        goal=np.array([10.0, 0.0]),
        obstacles=np.zeros((0, 2)),
        advice=given,
        config=DWAConfig(limits=LIMITS),
        window=DynamicWindow(0.0, 0.7, -1.0, 1.0),
        trajectories=rollout(state, candidates, dt=0.25, steps=4),
        people=people,
    )


def social_costs(given: Advice, people=(), config: SocialConfig | None = None) -> np.ndarray:
    critic = SocialCritic(config or SocialConfig())
    ctx = context(given, tuple(people))
    critic.prepare(ctx)
    return critic.score(ctx.trajectories)


def test_a_speed_up_in_the_open_prices_only_the_slower_candidates() -> None:
    """v_h 0.3: 4 * (0.3 - 0.1) = 0.8 for the slow ones (plus 1.5 * 0.2 = 0.3 for the turn),
    0 at and above v_h: 0.5 m/s is as good as 0.3."""
    np.testing.assert_allclose(social_costs(advice("speed up")), [0.8, 0.0, 0.0, 1.1], atol=1e-12)


def test_the_floor_keeps_the_angular_term() -> None:
    """A "speed up" that also turns (w_h 0.2 rad/s): 1.5 * |w - 0.2| is added as in eq. 4,
    0.3 for the three going straight and 0 for the one turning at 0.2."""
    np.testing.assert_allclose(
        social_costs(advice("speed up", w_h=0.2)), [1.1, 0.3, 0.3, 0.8], atol=1e-12
    )


def test_a_speed_up_near_a_person_keeps_the_papers_target() -> None:
    """A person 1 m ahead-left, 1.5 m ahead, or 1.2 m behind: |v - v_h| again, 0.5 m/s costs
    4 * 0.2 = 0.8. A person behind counts too."""
    for near in (person(0.0, 1.0), person(1.5, 0.0), person(-1.2, 0.0)):
        costs = social_costs(advice("speed up"), [near])
        np.testing.assert_allclose(costs, [0.8, 0.0, 0.8, 1.1], atol=1e-12)


def test_the_floor_starts_at_the_clearance_itself() -> None:
    """Centre 2.5 m away: 2.5 - 0.25 - 0.25 = 2.0 m clear, exactly the default: a floor;
    2.499 m away (1.999 m clear): the target."""
    at = social_costs(advice("speed up"), [person(0.0, 2.5)])
    np.testing.assert_allclose(at, [0.8, 0.0, 0.0, 1.1], atol=1e-12)
    inside = social_costs(advice("speed up"), [person(0.0, 2.499)])
    np.testing.assert_allclose(inside, [0.8, 0.0, 0.8, 1.1], atol=1e-12)
    # the nearest person decides: one far, one near
    both = social_costs(advice("speed up"), [person(0.0, 5.0), person(0.0, -1.0)])
    np.testing.assert_allclose(both, [0.8, 0.0, 0.8, 1.1], atol=1e-12)


def test_no_floor_with_a_door_in_view() -> None:
    """People come through a door unseen: a "speed up" asked with a door in view keeps
    |v - v_h| however open the robot's surroundings look; without cues (a bare answer) or
    with a gesture only, the floor."""
    np.testing.assert_allclose(
        social_costs(advice("speed up", cues=("door",))), [0.8, 0.0, 0.8, 1.1], atol=1e-12
    )
    np.testing.assert_allclose(
        social_costs(advice("speed up", cues=("person", "door"))),
        [0.8, 0.0, 0.8, 1.1],
        atol=1e-12,
    )
    for cues in ((), ("gesture",)):
        np.testing.assert_allclose(
            social_costs(advice("speed up", cues=cues)), [0.8, 0.0, 0.0, 1.1], atol=1e-12
        )


def test_only_a_speed_up_is_a_floor() -> None:
    """'slow down' (v_h 0.15), 'constant' (0.3) and 'stop' (0) in the open: |v - v_h|."""
    np.testing.assert_allclose(
        social_costs(advice("slow down", v_h=0.15)), [0.2, 0.6, 1.4, 0.5], atol=1e-12
    )
    np.testing.assert_allclose(social_costs(advice("constant")), [0.8, 0.0, 0.8, 1.1], atol=1e-12)
    np.testing.assert_allclose(
        social_costs(advice("stop", v_h=0.0)), [0.4, 1.2, 2.0, 0.7], atol=1e-12
    )
    # an advice without a parsed behaviour (a bare v_h, w_h): the paper's cost
    bare = Advice(v_h=0.3, w_h=0.0, weight=1.0)
    np.testing.assert_allclose(social_costs(bare), [0.8, 0.0, 0.8, 1.1], atol=1e-12)


def test_none_and_other_clearances() -> None:
    off = SocialConfig(speed_up_floor_clearance=None)
    np.testing.assert_allclose(
        social_costs(advice("speed up"), config=off), [0.8, 0.0, 0.8, 1.1], atol=1e-12
    )
    # 0.5 m: the person 1 m ahead-left (0.5 m clear) no longer holds it back
    half = SocialConfig(speed_up_floor_clearance=0.5)
    np.testing.assert_allclose(
        social_costs(advice("speed up"), [person(0.0, 1.0)], config=half),
        [0.8, 0.0, 0.0, 1.1],
        atol=1e-12,
    )
    ctx = context(advice("speed up"), (person(0.0, 1.0),))
    assert speed_up_is_floor(ctx, ctx.advice, 0.5)
    assert not speed_up_is_floor(ctx, ctx.advice, 0.51)
    assert not speed_up_is_floor(ctx, ctx.advice, None)
    assert not speed_up_is_floor(ctx, advice("constant"), 0.5)
    with pytest.raises(ValueError):
        SocialConfig(speed_up_floor_clearance=-1.0)


def speed_after(seconds: float, people: list[TrackedPerson]) -> float:
    """The robot from rest, told "speed up" once (v_h = 0 + 0.15 m/s, held), planning every
    0.1 s in an empty room with `people` standing; its speed after `seconds`."""
    planner = DWAPlanner(DWAConfig(limits=LIMITS))
    state = RobotState(0.0, 0.0, 0.0, 0.0, 0.0)
    told = advice("speed up", v_h=0.15)
    for _ in range(round(seconds / 0.1)):
        command = planner.plan(state, (20.0, 0.0), None, told, people).command
        x = state.x + command.v * 0.1 * math.cos(state.theta)
        y = state.y + command.v * 0.1 * math.sin(state.theta)
        state = RobotState(x, y, state.theta + command.w * 0.1, command.v, command.w)
    return state.v


def test_told_to_speed_up_from_rest_the_robot_accelerates_at_its_limit_in_the_open() -> None:
    """In 2 s at 0.3 m/s^2 the robot can reach 0.6 m/s: in the open it does (more than 0.5);
    with a person standing 1.5 m to its side (1.0 m clear) it holds near the 0.15 m/s asked
    (one window step, 0.03 m/s, above at most)."""
    assert speed_after(2.0, []) > 0.5
    assert speed_after(2.0, [person(0.0, 1.5)]) <= 0.15 + 0.03 + 1e-9
