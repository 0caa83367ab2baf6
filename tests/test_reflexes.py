"""Reflexes (social.reflexes, beyond the paper): each rule's cue on hand-built tracks and
detections, the advice a reflex gives (eq. 3 at the onset), when it acts and when the VLM's
answer replaces it, and that `reflexes=False` is the paper's advisor tick for tick."""

from __future__ import annotations

import pytest

from vlm_social_nav.policies.base import make_policy
from vlm_social_nav.social.advisor import AdvisorConfig, SocialAdvisor
from vlm_social_nav.social.reflexes import (
    ApproachConfig,
    ApproachReflex,
    DoorConfig,
    DoorReflex,
    GestureConfig,
    GestureReflex,
    ReflexContext,
    closest_approach,
    make_reflexes,
)
from vlm_social_nav.types import Advice, Behavior, Detection, Observation, RobotState, TrackedPerson
from vlm_social_nav.vlm.base import VLMReply, VLMRequest

PERSON = Detection("person", (100, 20, 160, 200), score=0.9)  # 180 px tall
GESTURE = Detection("gesture", (130, 30, 150, 60), score=0.8)
DOOR = Detection("door", (0, 0, 60, 200), score=0.7)
ROBOT = RobotState(0.0, 0.0, 0.0, 0.5, 0.0)  # at the origin, facing +x, 0.5 m/s


class SlowVLM:
    """Answers from a list (the last repeats) with a fixed simulated latency."""

    name = "slow"

    def __init__(self, answers=("Move right with slow down",), latency_s=3.0):
        self.answers = list(answers)
        self.latency_s = latency_s
        self.requests: list[VLMRequest] = []

    def query(self, request: VLMRequest) -> VLMReply:
        self.requests.append(request)
        text = self.answers[min(len(self.requests) - 1, len(self.answers) - 1)]
        return VLMReply(text=text, latency_s=self.latency_s)


def context(detections=(), people=(), state=ROBOT) -> ReflexContext:
    return ReflexContext(tuple(detections), tuple(people), state, min_score=0.25)


def ticks(t0, t1, dt=0.1):
    return [round(t0 + i * dt, 6) for i in range(round((t1 - t0) / dt) + 1)]


def test_closest_approach_by_hand():
    # a point at (4, 0.3) moving at (-2, 0): closest at t = 2 s, 0.3 m off
    assert closest_approach(4.0, 0.3, -2.0, 0.0) == pytest.approx((2.0, 0.3))
    # moving away: now is the closest
    assert closest_approach(4.0, 0.3, 1.0, 0.0) == pytest.approx((0.0, (16 + 0.09) ** 0.5))


def test_gesture_rule_fires_on_a_confident_gesture_box_only():
    rule = GestureReflex(GestureConfig())
    assert rule.fires(context([PERSON, GESTURE]))
    assert not rule.fires(context([PERSON]))
    weak = Detection("gesture", GESTURE.box, score=0.1)  # below min_score 0.25
    assert not rule.fires(context([weak]))
    assert rule.behavior("right") == Behavior("straight", "stop")


def test_approach_rule_on_hand_built_tracks():
    rule = ApproachReflex(ApproachConfig())
    # 4 m ahead, 0.3 m left, walking at us at 1 m/s; we drive at 0.5 m/s: relative (-1.5, 0),
    # closest approach 0.3 m (<= clearance 1 m) in 4/1.5 = 2.67 s (<= ttca 4 s)
    assert rule.fires(context(people=[TrackedPerson(1, 4.0, 0.3, -1.0, 0.0)]))
    # passes 2 m to the side: clear
    assert not rule.fires(context(people=[TrackedPerson(1, 4.0, 2.0, -1.0, 0.0)]))
    # walking away (own speed toward the robot < 0.2 m/s)
    assert not rule.fires(context(people=[TrackedPerson(1, 4.0, 0.0, 0.3, 0.0)]))
    # standing on the path: not "approaching" (the robot closes in, the person does not)
    assert not rule.fires(context(people=[TrackedPerson(1, 3.0, 0.0, 0.0, 0.0)]))
    # 9 m away (> range 8 m)
    assert not rule.fires(context(people=[TrackedPerson(1, 9.0, 0.0, -1.0, 0.0)]))
    # 7 m ahead at 1 m/s: closest approach in 7/1.5 = 4.67 s > ttca 4 s
    assert not rule.fires(context(people=[TrackedPerson(1, 7.0, 0.0, -1.0, 0.0)]))
    # the robot's heading counts: facing +y, the person at (0.3, 4) walking -y is ahead
    north = RobotState(0.0, 0.0, 1.5707963267948966, 0.5, 0.0)
    assert rule.fires(context(people=[TrackedPerson(1, 0.3, 4.0, 0.0, -1.0)], state=north))
    assert rule.behavior("right") == Behavior("right", "slow down")
    assert rule.behavior("left") == Behavior("left", "slow down")


def test_door_rule_needs_a_door_and_a_person_coming_through_soon():
    rule = DoorReflex(DoorConfig())
    coming = TrackedPerson(1, 5.5, 0.0, -1.0, 0.0)  # closing 1 + 0.5 m/s: meet in 3.7 s <= 4
    assert rule.fires(context([DOOR], [coming]))
    assert not rule.fires(context([PERSON], [coming]))  # no door in view
    slow = TrackedPerson(1, 6.0, 0.0, -0.5, 0.0)  # closing 1.0 m/s: 6 s > horizon 4 s
    assert not rule.fires(context([DOOR], [slow]))
    behind = TrackedPerson(1, -2.0, 0.0, 1.0, 0.0)
    assert not rule.fires(context([DOOR], [behind]))
    assert rule.behavior("right") == Behavior("straight", "stop")


def test_unknown_reflex_and_bad_option_are_one_line_errors():
    with pytest.raises(ValueError, match="reflex 'sneeze'; allowed are"):
        AdvisorConfig(reflex_rules={"sneeze": {}})
    with pytest.raises(ValueError, match=r"reflex_rules\.approach"):
        make_reflexes({"approach": {"ttca_s": -1}}, "AdvisorConfig.reflex_rules")


def gesture_run(config: AdvisorConfig, gesture_from: float, t_end: float = 4.0):
    """Person cue from t = 0, the gesture from `gesture_from`; the VLM answers in 3 s."""
    backend = SlowVLM(["Move right with slow down", "Move straight with stop"], latency_s=3.0)
    advisor = SocialAdvisor(backend, config, mode="simulated")
    out: list[tuple[float, Advice | None]] = []
    for t in ticks(0.0, t_end):
        seen = [PERSON, GESTURE] if t >= gesture_from else [PERSON]
        obs = Observation(t=t, state=ROBOT, goal=(10.0, 0.0))
        out.append((t, advisor.observe(obs, seen, ROBOT)))
    return out, backend


def test_the_gesture_reflex_acts_in_the_tick_of_the_cue():
    out, _ = gesture_run(AdvisorConfig(reflexes=True), gesture_from=0.5)
    index = [t for t, _ in out].index(0.5)
    assert all(a is None for _, a in out[:index])  # before the cue: nothing (VLM in flight)
    advice = out[index][1]  # the very tick the gesture is seen
    assert advice is not None and advice.source == "reflex:gesture"
    assert advice.behavior == Behavior("straight", "stop")
    assert (advice.v_h, advice.w_h, advice.weight) == (0.0, 0.0, 1.0)
    assert advice.to_dict()["source"] == "reflex:gesture"
    assert Advice.from_dict(advice.to_dict()) == advice


def test_approach_reflex_preferred_action_is_eq3_at_the_onset():
    backend = SlowVLM(latency_s=3.0)
    advisor = SocialAdvisor(backend, AdvisorConfig(reflexes=True), mode="simulated")
    person = TrackedPerson(1, 4.0, 0.3, -1.0, 0.0)
    obs = Observation(t=0.0, state=ROBOT, goal=(10.0, 0.0))
    advice = advisor.observe(obs, [PERSON], ROBOT, [person])
    # "right with slow down" at v = 0.5: v_h = 0.5 - 0.15, w_h = -0.3 (the default tables)
    assert advice is not None and advice.source == "reflex:approach"
    assert (advice.v_h, advice.w_h) == pytest.approx((0.35, -0.3))
    assert advice.cues == ("person",)
    # 4 m away, beyond track_cue_range (3 m), no box: the tick has no cue, the reflex's own
    # kind says what the advice is about (the planner's side step reads it)
    quiet = SocialAdvisor(SlowVLM(latency_s=3.0), AdvisorConfig(reflexes=True), mode="simulated")
    advice = quiet.observe(obs, [], ROBOT, [person])
    assert advice is not None and advice.source == "reflex:approach"
    assert advice.cues == ("person",)
    # left-hand rules: the other side
    left = AdvisorConfig(reflexes=True, prompt={"rules": "left-hand"})
    advisor = SocialAdvisor(SlowVLM(latency_s=3.0), left, mode="simulated")
    advice = advisor.observe(obs, [PERSON], ROBOT, [person])
    assert (advice.v_h, advice.w_h) == pytest.approx((0.35, 0.3))


def test_an_answer_asked_after_the_cue_replaces_the_reflex_an_older_one_does_not():
    # the gesture at t = 0.5: the person query (t = 0) is superseded, the gesture query
    # (t = 0.5) answers "stop" at 3.5; until then the reflex holds
    out, backend = gesture_run(AdvisorConfig(reflexes=True), gesture_from=0.5)
    by_t = dict(out)
    assert by_t[3.0].source == "reflex:gesture"  # the t = 0 answer arrived: dropped
    assert by_t[3.4].source == "reflex:gesture"
    assert by_t[3.5].source == "vlm" and by_t[3.5].behavior == Behavior("straight", "stop")
    assert len(backend.requests) == 2


def test_a_reflex_acts_over_older_vlm_advice_and_ends_after_its_hold():
    backend = SlowVLM(["Move straight with speed up"], latency_s=0.0)
    config = AdvisorConfig(reflexes=True, refresh_after_s=None, min_interval_s=10.0)
    advisor = SocialAdvisor(backend, config, mode="simulated")
    out = {}
    for t in ticks(0.0, 3.0):
        seen = [PERSON, GESTURE] if 1.0 <= t <= 1.5 else [PERSON]
        obs = Observation(t=t, state=ROBOT, goal=(10.0, 0.0))
        out[t] = advisor.observe(obs, seen, ROBOT)
    assert out[0.9].source == "vlm"  # the t = 0 answer, asked before the gesture
    assert out[1.0].source == "reflex:gesture"
    # the gesture was last seen at 1.5; hold_s = 1.0: the reflex lasts until 2.5
    assert out[2.5].source == "reflex:gesture"
    assert out[2.6].source == "vlm"


def test_reflexes_off_is_the_paper_advisor_on_a_hand_built_sequence():
    # the paper's advisor: one query in flight, the gesture waits for the t = 0 answer
    # ("right with slow down" at 3.0, eq. 3 from the velocity when asked), then asks at 3.0
    out, backend = gesture_run(AdvisorConfig(reflexes=False), gesture_from=0.5, t_end=6.0)
    by_t = dict(out)
    assert all(by_t[t] is None for t in ticks(0.0, 2.9))
    first = by_t[3.0]
    assert first.source == "vlm" and first.behavior == Behavior("right", "slow down")
    assert (first.v_h, first.w_h) == pytest.approx((0.35, -0.3))
    assert by_t[5.9].behavior == Behavior("right", "slow down")
    assert by_t[6.0].behavior == Behavior("straight", "stop")  # asked at 3.0, + 3 s
    assert [r.prompt.count("linear velocity") for r in backend.requests] == [1, 1]
    assert "superseded" not in SocialAdvisor(backend, AdvisorConfig(reflexes=False)).stats()


def test_the_policy_option_reflexes_is_a_shorthand_for_the_advisor_option():
    default = make_policy("vlm_social_nav")
    assert default.advisor_config.reflexes is True  # the fast layer is on by default
    off = make_policy("vlm_social_nav", reflexes=False)  # the paper's advisor
    assert off.advisor_config.reflexes is False
    nested = make_policy("vlm_social_nav", advisor={"reflexes": False})
    assert nested.advisor_config.reflexes is False
    # the shorthand wins over the advisor's own field
    both = make_policy("vlm_social_nav", reflexes=True, advisor={"reflexes": False})
    assert both.advisor_config.reflexes is True
    for policy in (default, off, nested, both):
        policy.close()


@pytest.mark.parametrize(
    ("velocity_at", "reflexes", "expected_v_h"),
    [
        ("answer", True, 0.2 - 0.15),  # the speed when the answer arrives: 0.2 m/s
        ("query", True, 0.5 - 0.15),  # the speed when asked (the paper): 0.5 m/s
        (None, True, 0.2 - 0.15),  # default with reflexes: at the answer
        (None, False, 0.5 - 0.15),  # default without: the paper's
    ],
)
def test_eq3_is_computed_against_the_configured_velocity(velocity_at, reflexes, expected_v_h):
    # asked at 0.5 m/s, the robot slows to 0.2 m/s before the 2 s answer arrives
    config = AdvisorConfig(reflexes=reflexes, reflex_rules={}, scoring={"velocity_at": velocity_at})
    advisor = SocialAdvisor(SlowVLM(["Move left with slow down"], 2.0), config, mode="simulated")
    advice = None
    for t in ticks(0.0, 2.0):
        state = RobotState(0.0, 0.0, 0.0, 0.5 if t < 1.0 else 0.2, 0.0)
        advice = advisor.observe(Observation(t=t, state=state, goal=(9.0, 0.0)), [PERSON], state)
    assert advice is not None and advice.age == 0.0
    assert (advice.v_h, advice.w_h) == pytest.approx((expected_v_h, 0.3))


def test_approach_rule_leaves_a_crossing_person_to_the_vlm():
    rule = ApproachReflex(ApproachConfig())
    # 1 m ahead, 1 m to the left, walking to the right across the path at 1 m/s: closest
    # approach (relative velocity (-0.5, -1)) in 1.2 s at (0.4, -0.2), 0.45 m, but sideways
    crossing = TrackedPerson(1, 1.0, 1.0, 0.0, -1.0)
    assert closest_approach(1.0, 1.0, -0.5, -1.0) == pytest.approx((1.2, 0.2**0.5))
    assert not rule.fires(context(people=[crossing]))
    # the same person coming at 30 degrees off head-on: fires
    assert rule.fires(context(people=[TrackedPerson(1, 3.0, 0.5, -0.87, -0.25)]))


@pytest.mark.parametrize("firm", [True, False])
def test_a_firm_reflex_gives_way_only_to_an_answer_no_faster(firm):
    """The gesture at t = 0.5 pre-empts the person's query; its own answer (instant, asked
    after the cue) is a wrong "right with constant": v_h = v + 0 = 0.5 m/s, faster than the
    reflex's stop (0). A firm gesture reflex keeps the robot stopping; a non-firm one yields.
    The next answer, "straight with stop" (v_h 0, no faster than the stop), replaces either."""
    answers = ["Move straight with speed up", "Move right with constant", "Move straight with stop"]
    backend = SlowVLM(answers, latency_s=0.0)
    rules = {"gesture": {"firm": firm}, "approach": {}, "door": {}}
    config = AdvisorConfig(reflexes=True, reflex_rules=rules, min_interval_s=0.0,
                           refresh_after_s=0.5)  # fmt: skip
    advisor = SocialAdvisor(backend, config, mode="simulated")
    out = {}
    for t in ticks(0.0, 1.2):
        seen = [PERSON, GESTURE] if t >= 0.5 else [PERSON]
        obs = Observation(t=t, state=ROBOT, goal=(10.0, 0.0))
        out[t] = advisor.observe(obs, seen, ROBOT)
    assert out[0.4].source == "vlm" and out[0.4].answer == "Move straight with speed up"
    assert len(backend.requests) == 3  # at 0 (person), 0.5 (the gesture), 1.0 (refresh)
    wrong = out[0.5]  # the gesture's own query answered at once: "right with constant"
    if firm:
        assert wrong.source == "reflex:gesture" and wrong.v_h == 0.0
    else:
        assert wrong.source == "vlm" and wrong.answer == "Move right with constant"
        assert wrong.v_h == pytest.approx(0.5)  # eq. 3: 0.5 + 0 (constant)
    # the third answer (asked at 1.0, refresh_after_s 0.5 after 0.5) is a stop: it replaces
    assert out[1.0].source == "vlm" and out[1.0].answer == "Move straight with stop"
    assert out[1.1].source == "vlm" and out[1.1].v_h == 0.0


def test_each_reflex_names_the_kind_of_cue_it_is_about():
    assert (GestureReflex.cue, ApproachReflex.cue, DoorReflex.cue) == ("gesture", "person", "door")


@pytest.mark.parametrize("firm", [True, False, None])
def test_a_door_in_use_is_a_firm_stop_by_default(firm):
    """A person walks toward the robot from 5.5 m (1 m/s; with the robot's 0.5 m/s they meet in
    3.7 s, within the door rule's 4 s); a door comes into view at t = 0.5 and leaves it at
    t = 1.0. The door's own query is answered at once with a wrong "right with slow down"
    (v_h = 0.5 - 0.15 = 0.35 m/s, faster than the stop's 0). The door rule is firm unless told
    otherwise (None: its default), so the robot keeps stopping while the door is in use; once
    the door has been out of view for hold_s (0.5 s after its last tick, 0.9), the answer
    guides."""
    backend = SlowVLM(["Move straight with speed up", "Move right with slow down"], 0.0)
    door = {} if firm is None else {"firm": firm}
    config = AdvisorConfig(reflexes=True, reflex_rules={"door": door}, min_interval_s=0.0)
    advisor = SocialAdvisor(backend, config, mode="simulated")
    coming = TrackedPerson(1, 5.5, 0.0, -1.0, 0.0)
    out = {}
    for t in ticks(0.0, 1.6):
        seen = [PERSON, DOOR] if 0.5 <= t < 1.0 else [PERSON]
        obs = Observation(t=t, state=ROBOT, goal=(10.0, 0.0))
        out[t] = advisor.observe(obs, seen, ROBOT, [coming])
    assert out[0.4].source == "vlm" and out[0.4].answer == "Move straight with speed up"
    assert len(backend.requests) == 3  # at 0, at 0.5 (the door) and at 1.0 (the cues changed)
    for t in (0.5, 0.9, 1.4):
        if firm is False:
            assert out[t].source == "vlm" and out[t].answer == "Move right with slow down"
            assert out[t].v_h == pytest.approx(0.35)
        else:
            assert out[t].source == "reflex:door" and out[t].v_h == 0.0
    assert out[1.5].source == "vlm" and out[1.5].v_h == pytest.approx(0.35)
