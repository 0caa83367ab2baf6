"""The `bc` policy: the behaviour-cloning baseline of the paper's Table I.

An MLP trained on demonstrations (`vsn bc collect` + `vsn bc train`) maps the downsampled scan
and the goal in the robot frame to (v, w). It knows nothing of people or gestures beyond what
the scan shows, like the paper's BC trained on SCAND.

Weights: `bc_weights=PATH` (.pt or .npz from `vsn bc train`), or the default model shipped in
the package (`vlm_social_nav/bc/default_bc.npz`, reproduced by the commands in docs/eval.md).
Inference runs with numpy (bc/weights.py), so the policy needs no torch.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from pydantic import ConfigDict, Field

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.policies.base import checked_observation, register_policy
from vlm_social_nav.types import Command, Observation, StepInfo

if TYPE_CHECKING:
    from vlm_social_nav.planner import DWAConfig

DEFAULT_WEIGHTS = Path(__file__).resolve().parent.parent / "bc" / "default_bc.npz"


class BCPolicyOptions(FiniteModel):
    """Options of the `bc` policy (`make_policy("bc", bc_weights="bc.npz")`)."""

    model_config = ConfigDict(extra="forbid")

    bc_weights: Path | None = Field(
        None,
        description="weights file (.pt or .npz) from `vsn bc train`; default None: the model "
        "shipped in the package (vlm_social_nav/bc/default_bc.npz)",
    )


@register_policy("bc", options=BCPolicyOptions)
class BCPolicy:
    """Observation -> features -> MLP -> Command."""

    name = "bc"
    planner_config: DWAConfig | None = None  # no DWA planner: no planner dt to check

    def __init__(self, options: BCPolicyOptions | None = None) -> None:
        from vlm_social_nav.bc.weights import load_weights

        options = options if options is not None else BCPolicyOptions()
        self.weights = options.bc_weights if options.bc_weights is not None else DEFAULT_WEIGHTS
        self.net, self.meta = load_weights(self.weights)
        self.features = self.net.config.features
        self._last: dict[str, Any] = {}

    def reset(self, seed: int | None = None) -> None:
        self._last = {}

    def act(self, obs: Observation) -> Command:
        obs = checked_observation(obs, "BCPolicy.act")
        from vlm_social_nav.bc.features import features

        x = features(obs.state, obs.goal, obs.scan, obs.obstacles, self.features)
        y = self.net(x[None])[0]
        return Command(float(y[0]), float(y[1]))

    def step_info(self) -> StepInfo:
        return StepInfo()

    def stats(self) -> dict[str, Any]:
        return {"weights": self.weights.name, "samples": self.meta.get("samples")}

    def close(self) -> None:
        pass
