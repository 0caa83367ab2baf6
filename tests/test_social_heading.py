"""An answer's DIRECTION against the way to the goal (Advice.heading "path", the fast layer).

With the paper's eq. 3 "straight" is w_h = 0: it holds whatever heading the robot has when the
answer arrives, so a "left" followed by "straight"s keeps a robot that the "left" turned off its
way on a course into the wall beside a door (traced in docs/eval.md). With heading "path" the
social critic adds the turn back onto the way: w_h' = clip(w_h + path_gain * wrap(bearing -
theta), +-max_yaw_rate). The cases here have no obstacles, so the way is the straight line to
the goal and every bearing is worked out by hand.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vlm_social_nav.planner.config import DWAConfig
from vlm_social_nav.planner.critics.base import PlanContext
from vlm_social_nav.planner.critics.social import (
    SocialConfig,
    SocialCritic,
    is_side_step,
    path_turn,
)
from vlm_social_nav.planner.rollout import rollout
from vlm_social_nav.planner.window import DynamicWindow
from vlm_social_nav.social.advisor import AdvisorConfig, SocialAdvisor
from vlm_social_nav.social.scoring import ScoringConfig
from vlm_social_nav.types import Advice, Detection, Observation, RobotState
from vlm_social_nav.vlm.base import VLMReply, VLMRequest


class ScriptedVLM:
    """Answers from a list (the last repeats), at once."""

    name = "scripted"

    def __init__(self, answers: tuple[str, ...]) -> None:
        self.answers = answers
        self.requests: list[VLMRequest] = []

    def query(self, request: VLMRequest) -> VLMReply:
        self.requests.append(request)
        return VLMReply(self.answers[min(len(self.requests), len(self.answers)) - 1], latency_s=0.0)


def context(theta: float, goal=(10.0, 0.0), advice: Advice | None = None) -> PlanContext:
    """The robot at the origin heading `theta`, three candidates at 0.3 m/s turning at
    -0.5, 0 and +0.5 rad/s (4 steps of 0.25 s), no obstacles."""
    state = RobotState(0.0, 0.0, theta, 0.3, 0.0)
    candidates = np.array([[0.3, -0.5], [0.3, 0.0], [0.3, 0.5]])
    return PlanContext(
        state=state,
        goal=np.array(goal),
        obstacles=np.zeros((0, 2)),
        advice=advice,
        config=DWAConfig(),
        window=DynamicWindow(0.0, 0.5, -1.0, 1.0),
        trajectories=rollout(state, candidates, dt=0.25, steps=4),
    )


def test_path_turn_by_hand() -> None:
    """Heading 0.5 rad left of the goal's bearing (0): 'straight' becomes a turn right of
    path_gain * 0.5; 'left' (0.3) adds to it; the clip is the robot's max yaw rate."""
    ctx = context(0.5)
    assert path_turn(ctx, 0.0, SocialConfig(path_gain=1.0)) == pytest.approx(-0.5)
    assert path_turn(ctx, 0.3, SocialConfig(path_gain=1.0)) == pytest.approx(-0.2)
    assert path_turn(ctx, 0.0, SocialConfig(path_gain=2.0)) == pytest.approx(-1.0)
    # gain 10: -5 rad/s, clipped to -max_yaw_rate (1.92 rad/s, RobotLimits' default)
    assert path_turn(ctx, 0.0, SocialConfig(path_gain=10.0)) == pytest.approx(-1.92)
    assert path_turn(context(-0.5), 0.0, SocialConfig(path_gain=10.0)) == pytest.approx(1.92)
    # gain 0: the paper's w_h
    assert path_turn(ctx, 0.3, SocialConfig(path_gain=0.0)) == pytest.approx(0.3)


def test_a_side_step_turns_at_its_own_rate_and_settles_wider() -> None:
    """The defaults: side_step_rate 0.5 rad/s, side_step_gain 0.4 1/s. At heading 0.5 (error
    -0.5): 'right' (any w_h < 0) -0.5 + 0.4 * -0.5 = -0.7, 'left' 0.5 - 0.2 = 0.3, whatever
    the table's magnitude; 'straight' (w_h 0) stays path_gain's -0.5. Without side_step the
    table's w_h with path_gain: 'left' 0.3 - 0.5 = -0.2."""
    ctx, own = context(0.5), SocialConfig()
    assert (own.side_step_rate, own.side_step_gain, own.path_gain) == (0.5, 0.4, 1.0)
    assert path_turn(ctx, -0.3, own, side_step=True) == pytest.approx(-0.7)
    assert path_turn(ctx, -0.05, own, side_step=True) == pytest.approx(-0.7)
    assert path_turn(ctx, 0.3, own, side_step=True) == pytest.approx(0.3)
    assert path_turn(ctx, 2.0, own, side_step=True) == pytest.approx(0.3)
    assert path_turn(ctx, 0.0, own, side_step=True) == pytest.approx(-0.5)
    assert path_turn(ctx, 0.3, own) == pytest.approx(-0.2)
    assert path_turn(ctx, 0.3, own, side_step=False) == pytest.approx(-0.2)
    # a side step held settles where the two cancel: rate / gain = 1.25 rad off the way
    assert path_turn(context(-1.25), -0.3, own, side_step=True) == pytest.approx(0.0, abs=1e-12)
    assert path_turn(context(-1.0), -0.3, own, side_step=True) == pytest.approx(-0.5 + 0.4)
    assert path_turn(context(1.25), 0.3, own, side_step=True) == pytest.approx(0.0, abs=1e-12)
    # side_step_rate None: no side step
    off = SocialConfig(side_step_rate=None, side_step_gain=5.0)
    assert path_turn(ctx, 0.3, off, side_step=True) == pytest.approx(-0.2)
    for field in ("side_step_rate", "side_step_gain"):
        with pytest.raises(ValueError, match=field):
            SocialConfig(**{field: -0.1})


def test_only_a_turn_about_a_person_with_no_door_is_a_side_step() -> None:
    def advice(w_h: float, cues: tuple[str, ...]) -> Advice:
        return Advice(v_h=0.3, w_h=w_h, heading="path", cues=cues)

    assert is_side_step(advice(-0.3, ("person",)))
    assert is_side_step(advice(0.3, ("gesture", "person")))
    assert not is_side_step(advice(0.0, ("person",)))  # straight
    assert not is_side_step(advice(-0.3, ("door", "person")))  # a turn toward a door gap
    assert not is_side_step(advice(-0.3, ("door",)))
    assert not is_side_step(advice(-0.3, ("gesture",)))
    assert not is_side_step(advice(-0.3, ()))  # not known: as before


def test_the_social_critic_prices_a_side_step_against_its_own_turn() -> None:
    """Heading 0, on the way, 'right' (w_h -0.3) at v_h = v: about a person w_h' = -0.5 (the
    side step's rate, no error), so the three candidates (-0.5, 0, +0.5 rad/s) cost 1.5 *
    (0, 0.5, 1.0); about a door w_h' = -0.3: 1.5 * (0.2, 0.3, 0.8)."""
    critic = SocialCritic(SocialConfig(goal_fade=0.0))
    for cues, expected in ((("person",), [0.0, 0.75, 1.5]), (("door", "person"), [0.3, 0.45, 1.2])):
        ctx = context(0.0, advice=Advice(v_h=0.3, w_h=-0.3, heading="path", cues=cues))
        critic.prepare(ctx)
        np.testing.assert_allclose(critic.score(ctx.trajectories), expected)
    # the paper's heading "robot" takes w_h as it is, cues or not
    ctx = context(0.0, advice=Advice(v_h=0.3, w_h=-0.3, heading="robot", cues=("person",)))
    critic.prepare(ctx)
    np.testing.assert_allclose(critic.score(ctx.trajectories), [0.3, 0.45, 1.2])


def test_path_turn_takes_the_short_way_round() -> None:
    """Goal behind-left: bearing atan2(0.1, -10) = pi - 0.01; heading -pi + 0.2 (facing
    behind-right, the same as pi + 0.2 - 2 pi). The error is (pi - 0.01) - (pi + 0.2) = -0.21
    (turn right by 0.21 rad), not the 2 pi - 0.21 rad a plain difference gives."""
    ctx = context(-math.pi + 0.2, goal=(-10.0, 0.1))
    expected = math.atan2(0.1, -10.0) - (math.pi + 0.2)
    assert expected == pytest.approx(-0.21, abs=1e-4)  # atan2(0.1, -10) = pi - 0.0099997
    assert path_turn(ctx, 0.0, SocialConfig(path_gain=1.0)) == pytest.approx(expected)


def social_scores(heading: str, theta: float) -> np.ndarray:
    advice = Advice(v_h=0.3, w_h=0.0, weight=1.0, heading=heading)  # "straight, constant"
    ctx = context(theta, advice=advice)
    critic = SocialCritic(SocialConfig(w_l=4.0, w_a=1.5, path_gain=1.0, goal_fade=0.0))
    critic.prepare(ctx)
    return critic.score(ctx.trajectories)


def test_straight_steers_back_onto_the_way_with_heading_path() -> None:
    """Heading 0.5 rad off the way, "straight": the paper's w_h = 0 scores |w| * 1.5 (the
    straight candidate cheapest: 0.75, 0, 0.75); against the path w_h' = -0.5, so the turn
    right is free and the others cost 1.5 * 0.5 and 1.5 * 1.0 (v = v_h: no linear term)."""
    np.testing.assert_allclose(social_scores("robot", 0.5), [0.75, 0.0, 0.75])
    np.testing.assert_allclose(social_scores("path", 0.5), [0.0, 0.75, 1.5])
    # on the way (heading 0), the two agree
    np.testing.assert_allclose(social_scores("path", 0.0), social_scores("robot", 0.0))


def test_advice_heading_round_trips_and_is_checked() -> None:
    advice = Advice(v_h=0.1, w_h=0.2, heading="path")
    assert advice.to_dict()["heading"] == "path"
    assert Advice.from_dict(advice.to_dict()) == advice
    assert "heading" not in Advice(v_h=0.1, w_h=0.2).to_dict()  # older records read the same
    assert Advice.from_dict({"v_h": 0.1, "w_h": 0.2}).heading == "robot"
    about = Advice(v_h=0.1, w_h=0.2, cues=("door", "person"))
    assert about.to_dict()["cues"] == ["door", "person"]
    assert Advice.from_dict(about.to_dict()) == about
    assert "cues" not in Advice(v_h=0.1, w_h=0.2).to_dict()
    assert Advice.from_dict({"v_h": 0.1, "w_h": 0.2}).cues == ()
    assert Advice.from_dict({"v_h": 0.1, "w_h": 0.2, "cues": ("door",)}).cues == ("door",)
    for bad in ("person", [1], {"person": 1}):
        with pytest.raises(ValueError, match=r"Advice\.cues is .*; allowed is a list of cue kinds"):
            Advice.from_dict({"v_h": 0.1, "w_h": 0.2, "cues": bad})
    with pytest.raises(ValueError, match=r"Advice\.heading is 'road'; allowed are 'robot', 'path'"):
        Advice.from_dict({"v_h": 0.1, "w_h": 0.2, "heading": "road"})


def observation(t: float) -> Observation:
    """The robot at the origin at 0.4 m/s, a black camera frame."""
    state = RobotState(0.0, 0.0, 0.0, 0.4, 0.0)
    return Observation(t=t, state=state, goal=(5.0, 0.0), render=lambda: np.zeros((24, 32, 3)))


@pytest.mark.parametrize(
    ("reflexes", "heading", "expected"),
    [
        (True, None, "path"),
        (False, None, "robot"),
        (True, "robot", "robot"),
        (False, "path", "path"),
    ],
)
def test_the_advisor_marks_its_advice(reflexes: bool, heading: str | None, expected: str) -> None:
    """The fast layer takes answers against the way; without it the paper's; an explicit
    `scoring.heading` wins either way."""
    config = AdvisorConfig(reflexes=reflexes, scoring=ScoringConfig(heading=heading))
    advisor = SocialAdvisor(
        ScriptedVLM(("Move straight with slow down",)), config, mode="simulated"
    )
    person = Detection("person", (100, 20, 140, 200), score=0.9)  # 180 px tall: a cue
    obs = observation(0.0)
    advice = advisor.observe(obs, [person], obs.state)
    assert advice is not None and advice.answer == "Move straight with slow down"
    assert advice.heading == expected
    assert advice.cues == ("person",)  # what the question was asked about
    # a reflex's advice is marked the same way: the gesture reflex at the next tick
    gesture = Detection("gesture", (130, 30, 150, 60), score=0.8)
    obs = observation(0.1)
    advice = advisor.observe(obs, [person, gesture], obs.state)
    assert advice is not None
    if reflexes:
        assert advice.source == "reflex:gesture"
        assert advice.cues == ("gesture", "person")  # the tick's cues
    assert advice.heading == expected
