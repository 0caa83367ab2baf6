"""The narrow doorway: stable door advice from the oracle, and the full loop gets through.

Before the fix the oracle answered "Move left/right with speed up" alternately every query
once the person had passed (the robot holds w_h = delta_d for a whole query period, so every
turn overshot the door), and the planner, without a sense of the path, turned away from the
door or along the wall: about half the seeds timed out in front of the dividing wall.
"""

from __future__ import annotations

import itertools
import math

import pytest

from vlm_social_nav.eval.runner import run_episode
from vlm_social_nav.social.prompt import build_prompt
from vlm_social_nav.types import DoorState, SceneDescription
from vlm_social_nav.vlm.base import VLMRequest
from vlm_social_nav.vlm.oracle import OracleBackend, oracle_behavior


def door_at(distance: float, bearing_deg: float) -> SceneDescription:
    """A free 0.95 m door gap `distance` ahead, `bearing_deg` off the heading (left > 0)."""
    b = math.radians(bearing_deg)
    return SceneDescription(
        doors=(DoorState(distance * math.cos(b), distance * math.sin(b), 0.95),)
    )


def ask(backend: OracleBackend, scene: SceneDescription, v: float = 0.15) -> str:
    reply = backend.query(VLMRequest(prompt=build_prompt(v, 0.0), scene=scene))
    return reply.text


def test_door_advice_never_alternates_while_the_robot_swings_past_the_gap() -> None:
    # the headings of the failing run: the door 18 deg left, then (after 2 s at 0.3 rad/s)
    # 16 deg right, then 15 deg left again, ...
    backend = OracleBackend()
    answers = [ask(backend, door_at(2.4, b)) for b in (18, -16, 15, -20, 12, -14)]
    assert answers[0] == "Move left with speed up"  # toward the gap first
    turns = [a.split()[1] for a in answers if a.split()[1] in ("left", "right")]
    assert set(turns) == {"left"}, answers  # never the opposite turn
    assert all(a.split()[1] in ("left", "straight") for a in answers)


def test_a_new_door_may_be_approached_from_the_other_side() -> None:
    backend = OracleBackend()
    assert ask(backend, door_at(2.4, 20)) == "Move left with speed up"
    assert ask(backend, SceneDescription()) == "Move straight with speed up"  # no door ahead
    assert ask(backend, door_at(2.4, -20)) == "Move right with speed up"  # memory cleared


def test_the_stateless_rule_still_turns_both_ways() -> None:
    assert oracle_behavior(door_at(2.4, 18), speed=0.1)[0].direction == "left"
    assert oracle_behavior(door_at(2.4, -18), speed=0.1)[0].direction == "right"
    assert oracle_behavior(door_at(2.4, -18), speed=0.1, door_turn="left")[0].direction == (
        "straight"
    )
    assert oracle_behavior(door_at(2.4, 3), speed=0.1)[0].direction == "straight"  # lined up


@pytest.mark.parametrize("seed", [0, 1])
def test_vlm_social_nav_waits_then_goes_through_the_door(seed: int) -> None:
    # seeds 0 and 1 timed out in front of the wall before the fix
    record = run_episode("narrow_doorway", "vlm_social_nav", seed=seed)
    assert record.termination == "goal"
    answers = [e.answer for s in record.steps for e in s.queries if e.answer]
    assert "Move straight with stop" in answers  # it waited for the person first
    turns = [a.split()[1] for a in answers if a.split()[1] in ("left", "right")]
    flips = sum(1 for a, b in itertools.pairwise(turns) if a != b)
    assert flips == 0, answers
