"""The dwa and vlm_social_nav policies on hand-made observations (no simulator)."""

from __future__ import annotations

import json
from typing import ClassVar

import numpy as np
import pytest

from vlm_social_nav.eval.record import StepRecord
from vlm_social_nav.perception.base import register_detector
from vlm_social_nav.planner import DWAConfig
from vlm_social_nav.policies.base import (
    Policy,
    make_policy,
    policy_names,
    policy_options_model,
    register_policy,
)
from vlm_social_nav.policies.bc import BCPolicyOptions
from vlm_social_nav.policies.dwa import DWAPolicy, DWAPolicyOptions
from vlm_social_nav.policies.vlm_social_nav import VLMSocialNavOptions
from vlm_social_nav.types import (
    Behavior,
    Detection,
    Observation,
    PersonState,
    RobotState,
    SceneDescription,
    StepInfo,
)
from vlm_social_nav.vlm.base import VLMReply, VLMRequest, register_backend

BOX = (140.0, 40.0, 180.0, 220.0)  # a tall box: a near person, above the advisor's gate


class FixedDetector:
    """Returns the detections set by the test, like a perfect perception model would."""

    name = "test_fixed"
    detections: ClassVar[list[Detection]] = []

    def detect(self, obs: Observation) -> list[Detection]:
        return list(self.detections)


register_detector("test_fixed")(lambda **options: FixedDetector())


class OptionsVLM:
    """A VLM that keeps the options it was built with; it declares no options model."""

    name = "test_options"

    def __init__(self, **options: object) -> None:
        self.options = options

    def query(self, request: VLMRequest) -> VLMReply:
        return VLMReply(text="Move straight with constant", latency_s=0.0)


register_backend("test_options")(lambda arg="", **options: OptionsVLM(**options))


def observation(t: float, scene: SceneDescription | None, v: float = 0.4) -> Observation:
    return Observation(t=t, state=RobotState(0.0, 0.0, 0.0, v, 0.0), goal=(8.0, 0.0), scene=scene)


def approaching() -> SceneDescription:
    return SceneDescription(people=(PersonState(3.5, 0.2, -1.0, 0.0, 0.25),))


def gesturing() -> SceneDescription:
    return SceneDescription(people=(PersonState(3.0, 0.0, 0.0, 0.0, 0.25, gesturing=True),))


@pytest.fixture
def cues():
    FixedDetector.detections = []
    yield FixedDetector
    FixedDetector.detections = []


def test_both_policies_are_registered():
    assert {"dwa", "vlm_social_nav"} <= set(policy_names())


def test_dwa_heads_for_the_goal_and_logs_nothing_social():
    policy = make_policy("dwa")
    command = policy.act(observation(0.0, None, v=0.2))
    assert command.v > 0.2 and abs(command.w) < 1e-9
    assert policy.step_info() == StepInfo()


def test_no_cue_no_query_same_command_as_dwa(cues):
    social = make_policy("vlm_social_nav", detector="test_fixed")
    dwa = make_policy("dwa")
    for i in range(5):
        obs = observation(0.1 * i, gesturing())
        assert social.act(obs) == dwa.act(obs)
        assert social.step_info().advice is None
        assert social.step_info().queries == ()
    assert social.stats()["queries"] == 0
    social.close()


def test_stop_gesture_makes_the_robot_brake(cues):
    cues.detections = [Detection("person", BOX), Detection("gesture", BOX)]
    social = make_policy("vlm_social_nav", detector="test_fixed")
    dwa = make_policy("dwa")
    obs = observation(0.0, gesturing())
    braking = social.act(obs)
    info = social.step_info()
    assert braking.v < dwa.act(obs).v
    assert info.advice.behavior == Behavior("straight", "stop")
    assert info.advice.answer == "Move straight with stop"
    assert [e.event for e in info.queries][-1] == "query_answered"
    assert [d.kind for d in info.detections] == ["person", "gesture"]
    json.dumps(
        StepRecord(
            0, 0, 0, 0, 0, 0, 0, 0, [], list(info.detections), info.advice, list(info.queries)
        ).to_dict()
    )  # JSON-able for episode.json
    social.close()


def test_approaching_person_makes_the_robot_keep_right(cues):
    cues.detections = [Detection("person", BOX)]
    social = make_policy("vlm_social_nav", detector="test_fixed")
    dwa = make_policy("dwa")
    obs = observation(0.0, approaching())
    command = social.act(obs)
    assert social.step_info().advice.behavior.direction == "right"
    assert command.w < dwa.act(obs).w - 0.05  # w < 0 turns right
    social.close()


def test_left_hand_rules_reach_the_oracle(cues):
    cues.detections = [Detection("person", BOX)]
    social = make_policy("vlm_social_nav", detector="test_fixed", prompt={"rules": "left-hand"})
    command = social.act(observation(0.0, approaching()))
    assert social.step_info().advice.behavior.direction == "left"
    assert command.w > 0.05
    social.close()


def test_advice_survives_reset_only_until_reset(cues):
    cues.detections = [Detection("gesture", BOX)]
    social = make_policy("vlm_social_nav", detector="test_fixed")
    social.act(observation(0.0, gesturing()))
    social.reset(seed=1)
    cues.detections = []
    social.act(observation(0.0, gesturing()))
    assert social.step_info().advice is None
    assert social.stats()["queries"] == 0
    social.close()


def test_a_failing_vlm_means_plain_dwa(cues):
    """The paper's advisor (reflexes off): a VLM that fails gives no advice, so the commands are
    plain DWA's. With the fast layer the gesture's reflex still brakes: a precaution needs no
    answer."""
    cues.detections = [Detection("gesture", BOX)]
    # the oracle needs a scene: without one every query fails
    social = make_policy("vlm_social_nav", detector="test_fixed", reflexes=False)
    fast = make_policy("vlm_social_nav", detector="test_fixed")
    dwa = make_policy("dwa")
    for i in range(3):
        obs = observation(0.1 * i, None)
        plain = dwa.act(obs)
        assert social.act(obs) == plain
        braking = fast.act(obs)
        assert fast.step_info().advice.source == "reflex:gesture"
        assert braking.v < plain.v
    assert social.stats()["failures"]["error"] >= 1
    assert fast.stats()["failures"]["error"] >= 1
    social.close()
    fast.close()


def test_configs_as_dicts_and_obstacles_are_used(cues):
    policy = make_policy("dwa", planner={"v_samples": 11, "w_samples": 21})
    assert policy.planner_config.v_samples == 11
    wall = np.array([[0.5, y] for y in np.linspace(-1.0, 1.0, 21)])
    obs = Observation(0.0, RobotState(0, 0, 0, 0.3, 0), (8.0, 0.0), obstacles=wall)
    assert policy.act(obs).v < 0.3  # a wall 0.5 m ahead: brake


@pytest.mark.parametrize(
    ("name", "options", "match"),
    [
        ("dwa", {"vlm": "oracle"}, "field 'vlm': Extra inputs are not permitted"),
        ("dwa", {"planner": 3}, "planner"),
        ("dwa", {"planner": {"v_samples": -1}}, "planner"),
        ("vlm_social_nav", {"mode": "async"}, "mode"),
        ("vlm_social_nav", {"vlm": "nonsense:x", "detector": "test_fixed"}, "scheme"),
        ("vlm_social_nav", {"detector": "nope"}, "detector"),
        ("vlm_social_nav", {"advisor": {"bogus": 1}}, "advisor"),
        ("vlm_social_nav", {"colour": "red"}, "field 'colour': Extra inputs"),
        ("teleport", {}, "unknown policy 'teleport'"),
    ],
)
def test_bad_options_are_clear_errors(name, options, match):
    with pytest.raises(ValueError, match=match):
        make_policy(name, **options)


def test_thread_mode_never_waits_and_the_advice_arrives(cues):
    """On a robot: the oracle answers on a worker thread; act() returns meanwhile."""
    import time

    cues.detections = [Detection("gesture", BOX)]
    social = make_policy("vlm_social_nav", detector="test_fixed", mode="thread")
    deadline = time.monotonic() + 10.0
    t, advice = 0.0, None
    while advice is None and time.monotonic() < deadline:
        social.act(observation(t, gesturing()))
        advice = social.step_info().advice
        t += 0.1
        time.sleep(0.01)
    assert advice is not None and advice.behavior.speed == "stop"
    assert social.stats()["mode"] == "thread"
    social.close()


def test_every_option_is_a_described_field_of_the_options_model():
    assert policy_options_model("dwa") is DWAPolicyOptions
    assert policy_options_model("bc") is BCPolicyOptions
    assert policy_options_model("vlm_social_nav") is VLMSocialNavOptions
    assert list(VLMSocialNavOptions.model_fields) == [
        "vlm", "vlm_options", "detector", "detector_options", "tracker", "tracker_options",
        "advisor", "prompt", "reflexes", "planner",
        "mode",
    ]  # fmt: skip
    for name in policy_names():
        model = policy_options_model(name)
        assert model.model_config["extra"] == "forbid", name
        for field, info in model.model_fields.items():
            assert info.description and "default" in info.description, (name, field)
    with pytest.raises(ValueError, match=r"unknown policy 'x': allowed are \['bc', 'dwa'"):
        policy_options_model("x")


def test_an_unknown_option_is_one_line_naming_policy_field_and_allowed_fields():
    with pytest.raises(ValueError) as error:
        make_policy("dwa", vlm="oracle")
    assert str(error.value) == (
        "policy 'dwa': field 'vlm': Extra inputs are not permitted; allowed keys: planner"
    )
    with pytest.raises(ValueError) as error:
        make_policy("dwa", planner={"v_samples": 11, "alpah": 2.0})
    assert "\n" not in str(error.value)
    assert str(error.value).startswith(
        "policy 'dwa': field 'planner.alpah': Extra inputs are not permitted; allowed keys: "
    )


def test_options_are_validated_into_the_configs():
    planner = DWAConfig(v_samples=5)
    policy = make_policy("dwa", planner=planner)
    assert policy.planner_config is planner  # a config object is used as given
    social = make_policy(
        "vlm_social_nav", detector="test_fixed", advisor={"min_interval_s": 2.5},
        prompt={"rules": "left-hand"},
    )  # fmt: skip
    assert social.advisor_config.min_interval_s == 2.5
    assert social.advisor_config.prompt.rules == "left-hand"  # prompt replaces advisor.prompt
    assert social.mode == "simulated" and social.vlm_spec == "oracle"  # the defaults
    social.close()


def test_a_policy_name_registered_twice_is_an_error():
    with pytest.raises(ValueError, match="policy 'dwa' is registered twice"):
        register_policy("dwa", options=DWAPolicyOptions)(FixedDetector)  # type: ignore[arg-type]
    register_policy("dwa", options=DWAPolicyOptions)(DWAPolicy)  # the same class: a reload
    assert policy_options_model("dwa") is DWAPolicyOptions


def test_every_policy_implements_the_protocol():
    dwa, social = make_policy("dwa"), make_policy("vlm_social_nav", detector="test_fixed")
    for policy in (dwa, social):
        assert isinstance(policy, Policy)
        assert isinstance(policy.planner_config, DWAConfig)
    assert dwa.stats() == {}
    assert social.stats()["vlm"] == "oracle" and social.stats()["queries"] == 0
    social.close()


def test_the_oracle_follows_the_rule_set_because_its_options_have_rules():
    # the oracle's options model has `rules`: it gets the advisor's rule set ...
    left = make_policy("vlm_social_nav", detector="test_fixed", prompt={"rules": "left-hand"})
    assert left.backend.config.rules == "left-hand"
    left.close()
    # ... unless the VLM options say otherwise
    right = make_policy(
        "vlm_social_nav", detector="test_fixed", prompt={"rules": "left-hand"},
        vlm_options={"rules": "right-hand"},
    )  # fmt: skip
    assert right.backend.config.rules == "right-hand"
    right.close()
    # a backend without a `rules` option reads the rules in the prompt and is not given them
    other = make_policy(
        "vlm_social_nav", vlm="test_options", detector="test_fixed", prompt={"rules": "left-hand"}
    )
    assert other.backend.options == {}
    other.close()


def test_the_tracker_feeds_the_planner_and_null_gives_the_papers_loop(cues):
    # ground-truth tracks: a person 3.5 m ahead walking at the robot; the plan keeps clear
    tracked = make_policy("vlm_social_nav", detector="test_fixed", tracker="ground_truth")
    tracked.act(observation(0.0, approaching()))
    (person,) = tracked.step_info().people
    assert (person.x, person.y, person.vx) == pytest.approx((3.5, 0.2, -1.0))
    assert np.any(tracked.last_plan.costs["proxemics"] > 0)
    untracked = make_policy("vlm_social_nav", detector="test_fixed", tracker=None)
    untracked.act(observation(0.0, approaching()))
    assert untracked.step_info().people == ()
    assert np.all(untracked.last_plan.costs["proxemics"] == 0)  # no people given: plain DWA
    with pytest.raises(ValueError, match="tracker"):
        make_policy("vlm_social_nav", tracker="teleport")
    tracked.close()
    untracked.close()
