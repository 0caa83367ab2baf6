"""The social speed limit (planner/speed_limit.py): the function by hand, the window's cap
within the braking limit, plan() near and far from a person, plain DWA unchanged."""

from __future__ import annotations

import hashlib
import math

import numpy as np
import pytest
from pydantic import ValidationError

from vlm_social_nav.planner import DWAConfig, DWAPlanner, SocialSpeedLimitConfig
from vlm_social_nav.planner.speed_limit import (
    cap_window,
    nearest_person_clearance,
    social_speed_cap,
)
from vlm_social_nav.planner.window import DynamicWindow
from vlm_social_nav.policies.base import make_policy
from vlm_social_nav.types import RobotState, TrackedPerson

LIMIT = SocialSpeedLimitConfig(v_min_social=0.3, d_near=0.5, d_far=2.0)


@pytest.mark.parametrize(
    ("clearance", "expected"),
    [
        (-0.1, 0.3),  # bodies overlap: the floor
        (0.2, 0.3),  # within d_near
        (0.5, 0.3),  # at d_near
        (1.25, 0.5),  # half way: 0.3 + 0.4 * 0.5
        (1.625, 0.6),  # three quarters: 0.3 + 0.4 * 0.75
        (2.0, 0.7),  # at d_far
        (9.0, 0.7),  # beyond
        (math.inf, 0.7),  # nobody
    ],
)
def test_cap_by_hand(clearance: float, expected: float) -> None:
    assert social_speed_cap(clearance, 0.7, LIMIT) == pytest.approx(expected, abs=1e-12)


def test_a_floor_above_the_top_speed_caps_nothing() -> None:
    assert social_speed_cap(0.0, 0.7, SocialSpeedLimitConfig(v_min_social=1.0)) == 0.7


def test_far_must_be_beyond_near() -> None:
    with pytest.raises(ValidationError, match="d_far"):
        SocialSpeedLimitConfig(d_near=2.0, d_far=1.0)


def test_clearance_is_surface_to_surface() -> None:
    state = RobotState(x=1.0, y=1.0, theta=0.0, v=0.0, w=0.0)
    people = [
        TrackedPerson(id=1, x=4.0, y=5.0, vx=0, vy=0, radius=0.25),  # 5 m away
        TrackedPerson(id=2, x=1.0, y=3.0, vx=0, vy=0, radius=0.3),  # 2 m away
    ]
    # 2 - 0.177 - 0.3
    assert nearest_person_clearance(state, people, 0.177) == pytest.approx(1.523)
    assert nearest_person_clearance(state, [], 0.177) == math.inf
    # a person straight ahead (offset in x only) and one at (3, 4) m: 2.5 - 0.2 - 0.3, 5 - 0.2 - 0.3
    ahead = [TrackedPerson(id=3, x=3.5, y=1.0, vx=0, vy=0, radius=0.3)]
    assert nearest_person_clearance(state, ahead, 0.2) == pytest.approx(2.0)
    diagonal = [TrackedPerson(id=4, x=4.0, y=5.0, vx=0, vy=0, radius=0.3)]
    assert nearest_person_clearance(state, diagonal, 0.2) == pytest.approx(4.5)


def test_people_behind_count_only_when_asked() -> None:
    """Behind = centre behind the robot's centre along its heading. A robot at (1, 1) facing +y:
    a person at (1, 0) is behind (dx cos + dy sin = -1), one at (0, 1) abreast (0: counts),
    one at (1, 3) ahead."""
    state = RobotState(x=1.0, y=1.0, theta=math.pi / 2, v=0.0, w=0.0)
    behind = TrackedPerson(id=1, x=1.0, y=0.0, vx=0, vy=1.3, radius=0.3)  # 1 m back
    abreast = TrackedPerson(id=2, x=0.0, y=1.0, vx=0, vy=0, radius=0.3)  # 1 m to the left
    ahead = TrackedPerson(id=3, x=1.0, y=3.0, vx=0, vy=0, radius=0.3)  # 2 m ahead
    assert nearest_person_clearance(state, [behind], 0.2, behind=False) == math.inf
    assert nearest_person_clearance(state, [behind], 0.2) == pytest.approx(0.5)  # 1 - 0.2 - 0.3
    assert nearest_person_clearance(state, [behind, abreast], 0.2, behind=False) == pytest.approx(
        0.5
    )
    assert nearest_person_clearance(state, [behind, ahead], 0.2, behind=False) == pytest.approx(1.5)
    # just behind by 1 mm: left out; facing -x instead, the same person is ahead
    grazing = TrackedPerson(id=4, x=1.5, y=0.999, vx=0, vy=0, radius=0.3)
    assert nearest_person_clearance(state, [grazing], 0.2, behind=False) == math.inf
    facing_x = RobotState(x=1.0, y=1.0, theta=math.pi, v=0.0, w=0.0)
    assert nearest_person_clearance(facing_x, [behind], 0.2, behind=False) == pytest.approx(0.5)
    assert SocialSpeedLimitConfig().behind is False
    # the tolerance itself: at exactly 1e-9 m behind along the heading (theta 0, cos 1, sin 0)
    # a person still counts as abreast; twice as far back, not
    origin = RobotState(x=0.0, y=0.0, theta=0.0, v=0.0, w=0.0)
    edge = TrackedPerson(id=5, x=-1e-9, y=1.0, vx=0, vy=0, radius=0.3)
    assert nearest_person_clearance(origin, [edge], 0.2, behind=False) == pytest.approx(0.5)
    past = TrackedPerson(id=6, x=-2e-9, y=1.0, vx=0, vy=0, radius=0.3)
    assert nearest_person_clearance(origin, [past], 0.2, behind=False) == math.inf


def test_a_person_coming_up_from_behind_does_not_slow_the_plan() -> None:
    """0.8 m straight behind a robot at 0.3 m/s: no cap by default (the window's 0.33 m/s);
    with `behind` the cap of 0.8 - 0.177 - 0.25 = 0.373 m of clearance, 0.3 + 0.4 * 0 = 0.3."""
    person = [TrackedPerson(id=1, x=-0.8, y=0.0, vx=1.3, vy=0.0, radius=0.25)]
    assert _plan_v(DWAConfig(social_speed_limit=LIMIT), 0.3, person) == pytest.approx(0.33)
    counted = LIMIT.model_copy(update={"behind": True})
    assert _plan_v(DWAConfig(social_speed_limit=counted), 0.3, person) <= 0.3 + 1e-9


def test_the_cap_never_demands_more_braking_than_the_window_has() -> None:
    window = DynamicWindow(v_min=0.67, v_max=0.7, w_min=-0.35, w_max=0.35)
    capped = cap_window(window, 0.3)  # the cap is below what one period can brake to
    assert (capped.v_min, capped.v_max) == (0.67, 0.67)
    assert cap_window(window, 0.68).v_max == 0.68
    assert cap_window(window, 5.0) == window


def _beside(distance: float) -> list[TrackedPerson]:
    """A person standing `distance` [m] (centre) to the left of a robot at the origin."""
    return [TrackedPerson(id=1, x=0.0, y=distance, vx=0.0, vy=0.0, radius=0.25)]


def _plan_v(config: DWAConfig, v: float, people: list[TrackedPerson]) -> float:
    state = RobotState(x=0.0, y=0.0, theta=0.0, v=v, w=0.0)
    plan = DWAPlanner(config).plan(state, (6.0, 0.0), None, people=people)
    return plan.command.v


def test_a_person_near_slows_the_plan_and_one_far_does_not() -> None:
    on = DWAConfig(social_speed_limit=LIMIT)
    # at 0.3 m/s, the window reaches 0.33 m/s; a person 1 m to the side is 0.573 m of
    # clearance: cap 0.3 + 0.4 * 0.073 / 1.5 = 0.3195 m/s
    near = _plan_v(on, 0.3, _beside(1.0))
    far = _plan_v(on, 0.3, _beside(4.0))
    assert near <= 0.3 + 0.4 * (1.0 - 0.177 - 0.25 - 0.5) / 1.5 + 1e-9
    assert far == pytest.approx(0.33)  # speeds up as far as the window allows
    assert _plan_v(DWAConfig(), 0.3, _beside(1.0)) == pytest.approx(0.33)  # limit off


def test_a_fast_robot_near_a_person_brakes_at_the_limit_only() -> None:
    on = DWAConfig(social_speed_limit=LIMIT)
    # cap 0.3 m/s, but one period brakes 0.7 -> 0.67 m/s at most
    assert _plan_v(on, 0.7, _beside(0.8)) == pytest.approx(0.67)


def test_the_vlm_social_nav_policy_has_it_on_and_dwa_off() -> None:
    assert make_policy("dwa").planner_config.social_speed_limit is None
    default = make_policy("vlm_social_nav").planner_config.social_speed_limit
    assert default == SocialSpeedLimitConfig()
    tuned = make_policy("vlm_social_nav", planner={"gamma": 0.5}).planner_config
    assert tuned.social_speed_limit == SocialSpeedLimitConfig()
    off = make_policy("vlm_social_nav", planner={"social_speed_limit": None}).planner_config
    assert off.social_speed_limit is None


def _seeded_plans(config: DWAConfig) -> list[tuple[float, float]]:
    """Commands of 40 seeded random scenes: robot state, goal, points, 0-3 people near."""
    rng = np.random.default_rng(11)
    planner = DWAPlanner(config)
    commands = []
    for _ in range(40):
        state = RobotState(
            x=0.0,
            y=0.0,
            theta=float(rng.uniform(-math.pi, math.pi)),
            v=float(rng.uniform(0.0, 0.7)),
            w=float(rng.uniform(-1.0, 1.0)),
        )
        goal = rng.uniform(-6.0, 6.0, 2)
        points = rng.uniform(-4.0, 4.0, (int(rng.integers(0, 60)), 2))
        people = [
            TrackedPerson(
                id=i,
                x=float(rng.uniform(-2.5, 2.5)),
                y=float(rng.uniform(-2.5, 2.5)),
                vx=float(rng.uniform(-1.0, 1.0)),
                vy=float(rng.uniform(-1.0, 1.0)),
            )
            for i in range(int(rng.integers(0, 4)))
        ]
        planner.reset()
        command = planner.plan(state, goal, points, people=people).command
        commands.append((command.v, command.w))
    return commands


def _digest(commands: list[tuple[float, float]]) -> str:
    return hashlib.sha256(np.array(commands, dtype=np.float64).tobytes()).hexdigest()


# the digest of _seeded_plans(DWAConfig()) on the planner before the speed limit existed
# (commit f13083a)
PLAIN_DWA_DIGEST = "61a998ab79134d714da2c70fe76fb7197c19928731b4534f51c5f3f645890f81"


def test_plain_dwa_commands_are_byte_identical_to_before() -> None:
    plain = _seeded_plans(make_policy("dwa").planner_config)
    assert _digest(plain) == PLAIN_DWA_DIGEST
    # the scenes do bring people near: the limit changes some command, so the digest can fail
    limited = _seeded_plans(DWAConfig(social_speed_limit=LIMIT))
    assert limited != plain
