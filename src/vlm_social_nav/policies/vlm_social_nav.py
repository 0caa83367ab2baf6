"""The `vlm_social_nav` policy: perception -> social advisor -> DWA with the social critic.

Exactly the loop of ARCHITECTURE.md (paper, Algorithm 1), one control tick per `act()`:

1. `detections = detector.detect(obs)`: social cues (person, gesture, door) in the camera.
2. `advice = advisor.observe(obs, detections, obs.state)`: returns at once; when a cue is
   detected the advisor asks the VLM (the `oracle` in simulation by default) about the frame,
   parses "Move DIRECTION with SPEED" and turns it into a preferred action (v_h, w_h) whose
   weight decays with age.
3. `plan = planner.plan(obs.state, obs.goal, obs.obstacles, advice)`: C = alpha*C_goal +
   beta*C_obst + gamma*C_social; with no advice the social cost is zero (plain DWA).

In the simulator the advisor runs in mode "simulated" (the default here): the VLM is called
inside the tick that triggers the query and its answer is released `latency_s` of simulated
time later, so an episode is a pure function of (scenario, policy config, seed). On a robot use
mode "thread" (the query runs on a worker thread and the control tick never waits).
"""

from __future__ import annotations

from typing import Any, Literal

from vlm_social_nav.perception.base import make_detector
from vlm_social_nav.planner import DWAConfig, DWAPlanner, Plan
from vlm_social_nav.policies.base import register_policy
from vlm_social_nav.policies.dwa import as_config
from vlm_social_nav.social.advisor import AdvisorConfig, SocialAdvisor
from vlm_social_nav.social.prompt import PromptConfig
from vlm_social_nav.types import Command, Observation, StepInfo
from vlm_social_nav.vlm.base import make_backend

OPTIONS = (
    "vlm",
    "vlm_options",
    "detector",
    "detector_options",
    "advisor",
    "prompt",
    "planner",
    "mode",
)


class VLMSocialNavPolicy:
    """Detector -> SocialAdvisor -> DWAPlanner(advice); see the module docstring."""

    name = "vlm_social_nav"

    def __init__(
        self,
        vlm: str = "oracle",
        vlm_options: dict[str, Any] | None = None,
        detector: str = "ground_truth",
        detector_options: dict[str, Any] | None = None,
        advisor: AdvisorConfig | dict[str, Any] | None = None,
        prompt: PromptConfig | dict[str, Any] | None = None,
        planner: DWAConfig | dict[str, Any] | None = None,
        mode: Literal["simulated", "thread"] = "simulated",
    ) -> None:
        if mode not in ("simulated", "thread"):
            raise ValueError(f"policy option 'mode'={mode!r}: allowed are 'simulated', 'thread'")
        self.vlm_spec = vlm
        self.mode = mode
        self.planner_config: DWAConfig = as_config(planner, DWAConfig, "planner")
        self.advisor_config: AdvisorConfig = as_config(advisor, AdvisorConfig, "advisor")
        if prompt is not None:  # shorthand for advisor={"prompt": ...}
            prompt_config = as_config(prompt, PromptConfig, "prompt")
            self.advisor_config = self.advisor_config.model_copy(update={"prompt": prompt_config})
        self.planner = DWAPlanner(self.planner_config)
        self.detector = make_detector(detector, **(detector_options or {}))
        self.backend = make_backend(vlm, **self._backend_options(vlm, vlm_options or {}))
        self.advisor = SocialAdvisor(
            self.backend, self.advisor_config, limits=self.planner_config.limits, mode=mode
        )
        self.last_plan: Plan | None = None
        self._info = StepInfo()

    def _backend_options(self, vlm: str, options: dict[str, Any]) -> dict[str, Any]:
        """The oracle follows the advisor's rule set (keep right, or keep left)."""
        options = dict(options)
        rules = self.advisor_config.prompt.rules
        if vlm == "oracle" and rules in ("right-hand", "left-hand"):
            options.setdefault("rules", rules)
        return options

    def reset(self, seed: int | None = None) -> None:
        self.advisor.reset()
        self.last_plan = None
        self.planner.reset()
        self._info = StepInfo()

    def act(self, obs: Observation) -> Command:
        detections = self.detector.detect(obs)
        advice = self.advisor.observe(obs, detections, obs.state)
        self.last_plan = self.planner.plan(obs.state, obs.goal, obs.obstacles, advice=advice)
        self._info = StepInfo(tuple(detections), advice, tuple(self.advisor.drain_events()))
        return self.last_plan.command

    def step_info(self) -> StepInfo:
        return self._info

    def stats(self) -> dict[str, Any]:
        return {"vlm": self.vlm_spec, "mode": self.mode, **self.advisor.stats()}

    def close(self) -> None:
        self.advisor.close()


@register_policy("vlm_social_nav")
def make_vlm_social_nav_policy(**options: Any) -> VLMSocialNavPolicy:
    """Options: vlm (spec), vlm_options, detector (name), detector_options, advisor (an
    AdvisorConfig or dict), prompt (a PromptConfig or dict, replaces the advisor's), planner (a
    DWAConfig or dict), mode ('simulated' or 'thread')."""
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise ValueError(
            f"unknown option(s) {unknown} for policy 'vlm_social_nav': allowed are {list(OPTIONS)}"
        )
    return VLMSocialNavPolicy(**options)
