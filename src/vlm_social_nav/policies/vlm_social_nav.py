"""The `vlm_social_nav` policy: perception -> social advisor -> DWA with the social critic.

Exactly the loop of ARCHITECTURE.md (paper, Algorithm 1), one control tick per `act()`:

1. `detections = detector.detect(obs)`: social cues (person, gesture, door) in the camera.
2. `people = tracker.update(obs, detections)`: the people as tracks (position, velocity) from
   the scan, fused with the camera's person boxes (beyond the paper; `tracker: null` skips it).
3. `advice = advisor.observe(obs, detections, obs.state, people)`: returns at once; when a cue
   is detected the advisor asks the VLM (the `oracle` in simulation by default) about the
   frame, parses "Move DIRECTION with SPEED" and turns it into a preferred action (v_h, w_h)
   whose weight decays with age.
4. `plan = planner.plan(obs.state, obs.goal, obs.obstacles, advice, people)`: C = alpha*C_goal
   + beta*C_obst + gamma*C_social (+ personal and group space of the tracked people, checked
   against their predicted motion); with no advice the social cost is zero.

In the simulator the advisor runs in mode "simulated" (the default here): the VLM is called
inside the tick that triggers the query and its answer is released `latency_s` of simulated
time later, so an episode is a pure function of (scenario, policy config, seed). On a robot use
mode "thread" (the query runs on a worker thread and the control tick never waits).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Literal, get_args

from pydantic import ConfigDict, Field, field_validator

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.perception.base import make_detector
from vlm_social_nav.perception.tracking import make_tracker
from vlm_social_nav.planner import DWAConfig, DWAPlanner, Plan, SocialSpeedLimitConfig
from vlm_social_nav.policies.base import checked_observation, register_policy
from vlm_social_nav.social.advisor import AdvisorConfig, SocialAdvisor
from vlm_social_nav.social.prompt import PromptConfig
from vlm_social_nav.types import Command, Observation, StepInfo
from vlm_social_nav.vlm.base import VLMBackend, backend_options_model, make_backend


class VLMFields(FiniteModel):
    """The VLM of the `vlm_social_nav` policy: a backend spec and its options."""

    model_config = ConfigDict(extra="forbid")

    vlm: str = Field(
        "oracle",
        description="VLM backend spec SCHEME[:ARG] (make_backend): default 'oracle' (the "
        "simulator's ground truth written as an answer), or openai:MODEL, hf:PATH, "
        "replay:FILE.jsonl, student[:PATH], faulty:SPEC?...",
    )
    vlm_options: dict[str, Any] = Field(
        default_factory=dict,
        description="keyword options of the backend (e.g. OracleConfig or OpenAIConfig "
        "fields); default {}",
    )


class SocialNavFields(FiniteModel):
    """Everything of the policy but its VLM: perception, tracking, advisor, planner, mode.

    Shared by `vlm_social_nav` (VLMSocialNavOptions) and `vlm_social_nav_student`
    (policies/vlm_social_nav_student.py), which differ only in who answers.
    """

    model_config = ConfigDict(extra="forbid")

    detector: str = Field(
        "ground_truth",
        description="detector name (make_detector): default 'ground_truth' (simulation), or "
        "'yolo' (camera frames)",
    )
    detector_options: dict[str, Any] = Field(
        default_factory=dict,
        description="keyword options of the detector, e.g. {weights: yolov8m.pt}; default {}",
    )
    tracker: str | None = Field(
        "scan",
        description="people tracker name (make_tracker): default 'scan' (lidar clusters with "
        "a Kalman filter, fused with the camera's person boxes), 'ground_truth' (the "
        "simulator's), or null: no tracks (the paper: people only as scan points)",
    )
    tracker_options: dict[str, Any] = Field(
        default_factory=dict, description="keyword options of the tracker; default {}"
    )
    advisor: AdvisorConfig = Field(
        default_factory=AdvisorConfig,
        description="gating, timing and scoring of the VLM queries: an AdvisorConfig or a "
        "mapping of its fields; default AdvisorConfig()",
    )
    prompt: PromptConfig | None = Field(
        None,
        description="shorthand for advisor.prompt (replaces the advisor's prompt config): a "
        "PromptConfig or a mapping of its fields, e.g. {rules: left-hand}; default None "
        "(the advisor's)",
    )
    reflexes: bool | None = Field(
        None,
        description="shorthand for advisor.reflexes (the fast layer, beyond the paper: "
        "reflexes, pre-emption, eq. 3 at the answer's arrival): true, false (the paper's "
        "advisor exactly); default None (the advisor's, on)",
    )
    planner: DWAConfig = Field(
        default_factory=lambda: DWAConfig(social_speed_limit=SocialSpeedLimitConfig()),
        description="the DWA planner with the social critic: a DWAConfig or a mapping of its "
        "fields; default DWAConfig() with social_speed_limit on at SocialSpeedLimitConfig()'s "
        "defaults (a mapping without the key gets them too; social_speed_limit: null turns it "
        "off; a DWAConfig object is taken as it is)",
    )
    mode: Literal["simulated", "thread"] = Field(
        "simulated",
        description="how the advisor runs the VLM: 'simulated' (default: the answer arrives "
        "latency_s of simulated time later, deterministic) or 'thread' (a worker thread, on "
        "a robot)",
    )

    @field_validator("planner", mode="before")
    @classmethod
    def _speed_limit_on(cls, value: Any) -> Any:
        """A mapping of DWAConfig fields that leaves out social_speed_limit gets it on."""
        if isinstance(value, dict) and "social_speed_limit" not in value:
            return {**value, "social_speed_limit": SocialSpeedLimitConfig()}
        return value


class VLMSocialNavOptions(SocialNavFields, VLMFields):
    """Options of the `vlm_social_nav` policy (`make_policy("vlm_social_nav", vlm=..., ...)`).

    Names and configs; the physical settings, each with its unit, are the fields of
    AdvisorConfig (docs/social.md) and DWAConfig (docs/planner.md). Field order: the VLM's
    first (pydantic takes the bases' fields last base first).
    """

    model_config = ConfigDict(extra="forbid")


@register_policy("vlm_social_nav", options=VLMSocialNavOptions)
class VLMSocialNavPolicy:
    """Detector -> SocialAdvisor -> DWAPlanner(advice); see the module docstring.

    `wrap_backend` (not an option: code only): called with the backend built from
    `options.vlm`, returns the backend the advisor asks instead, e.g. a recorder of every
    question and answer (`vlm_social_nav.distill.collect`); None: the backend itself.
    """

    name = "vlm_social_nav"

    def __init__(
        self,
        options: VLMSocialNavOptions | None = None,
        wrap_backend: Callable[[VLMBackend], VLMBackend] | None = None,
    ) -> None:
        options = options if options is not None else VLMSocialNavOptions()
        self.vlm_spec = options.vlm
        self.mode = options.mode
        self.planner_config: DWAConfig = options.planner
        self.advisor_config: AdvisorConfig = options.advisor
        if options.prompt is not None:  # shorthand for advisor={"prompt": ...}
            self.advisor_config = self.advisor_config.model_copy(update={"prompt": options.prompt})
        if options.reflexes is not None:  # shorthand for advisor={"reflexes": ...}
            self.advisor_config = self.advisor_config.model_copy(
                update={"reflexes": options.reflexes}
            )
        self.planner = DWAPlanner(self.planner_config)
        self.detector = make_detector(options.detector, **options.detector_options)
        self.tracker = (
            None
            if options.tracker is None
            else make_tracker(options.tracker, **options.tracker_options)
        )
        self.backend = make_backend(
            options.vlm, **self._backend_options(options.vlm, options.vlm_options)
        )
        if wrap_backend is not None:
            self.backend = wrap_backend(self.backend)
        self.advisor = SocialAdvisor(
            self.backend, self.advisor_config, limits=self.planner_config.limits, mode=self.mode
        )
        self.last_plan: Plan | None = None
        self._info = StepInfo()

    def _backend_options(self, vlm: str, options: dict[str, Any]) -> dict[str, Any]:
        """A backend with a rule set of its own follows the advisor's (keep right or left).

        Such a backend (the oracle) has a `rules` option listing the rule sets it knows; a
        VLM has none and reads the rules in the prompt. An explicit `rules` option wins.
        """
        options = dict(options)
        model = backend_options_model(vlm)
        field = model.model_fields.get("rules") if model is not None else None
        rules = self.advisor_config.prompt.rules
        if field is not None and rules in get_args(field.annotation):
            options.setdefault("rules", rules)
        return options

    def reset(self, seed: int | None = None) -> None:
        self.advisor.reset()
        if self.tracker is not None:
            self.tracker.reset()
        self.last_plan = None
        self.planner.reset()
        self._info = StepInfo()

    def act(self, obs: Observation) -> Command:
        obs = checked_observation(obs, "VLMSocialNavPolicy.act")
        detections = self.detector.detect(obs)
        people = None if self.tracker is None else self.tracker.update(obs, detections)
        advice = self.advisor.observe(obs, detections, obs.state, people)
        self.last_plan = self.planner.plan(
            obs.state, obs.goal, obs.obstacles, advice=advice, people=people
        )
        self._info = StepInfo(
            tuple(detections), advice, tuple(self.advisor.drain_events()), tuple(people or ())
        )
        return self.last_plan.command

    def step_info(self) -> StepInfo:
        return self._info

    def stats(self) -> dict[str, Any]:
        return {"vlm": self.vlm_spec, "mode": self.mode, **self.advisor.stats()}

    def close(self) -> None:
        self.advisor.close()
