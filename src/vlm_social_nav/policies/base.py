"""What drives the robot: a policy maps an Observation to a Command, one control tick at a time.

A policy is one module in this package: a class implementing `Policy` and a pydantic options
model (extra="forbid", every field described), registered together:

    class DWAPolicyOptions(BaseModel): ...

    @register_policy("dwa", options=DWAPolicyOptions)
    class DWAPolicy:
        def __init__(self, options: DWAPolicyOptions) -> None: ...

`make_policy(name, **options)` validates the options through the model (a one-line error
naming the policy, the field and the allowed fields) and builds the policy from the validated
model. Callers that need to know what a policy accepts (the CLI's `--vlm`, the bench, the ROS
parameters) ask `policy_options_model(name)`, never the policy's name. The registry imports
this package's modules on the first look-up; a name registered twice is an error.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

from pydantic import BaseModel, ValidationError

from vlm_social_nav.finite import finite_array, finite_number
from vlm_social_nav.io import format_validation_error
from vlm_social_nav.planner.config import DWAConfig
from vlm_social_nav.registry import Registry
from vlm_social_nav.types import Command, Observation, RobotState, StepInfo


@runtime_checkable
class Policy(Protocol):
    name: str
    # The planner's config when the policy plans with DWA (the runner checks its dt against the
    # world's), None for a policy without a planner (bc).
    planner_config: DWAConfig | None

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode (clear advice, histories); `seed` for any randomness."""

    def act(self, obs: Observation) -> Command:
        """Return the command for this tick. Must return promptly; never waits for a VLM."""

    def step_info(self) -> StepInfo:
        """What the last tick saw and did (detections, advice, query events) for the records."""

    def stats(self) -> dict[str, Any]:
        """JSON-able statistics of the episode so far (the episode record's `info.policy`)."""

    def close(self) -> None:
        """Release threads, models, files."""


def checked_observation(obs: Observation, where: str) -> Observation:
    """`obs`, its time, state and goal set to plain floats (numpy scalars and 0-d arrays are
    numbers) and its obstacles to an (N, 2) float array, in place (so a frame it renders stays
    cached for the caller); ValueError naming `where` and the field when one is not finite or
    has the wrong shape (the scan's angles and range_max too). Scan ranges are not checked: NaN
    and inf are legal there (REP 117: no return, out of range)."""
    if not isinstance(obs, Observation):
        raise ValueError(f"{where}: obs must be an Observation, got {type(obs).__name__}")
    if not isinstance(obs.state, RobotState):
        raise ValueError(f"{where}: obs.state must be a RobotState, got {type(obs.state).__name__}")
    state = RobotState(
        **{
            name: finite_number(getattr(obs.state, name), f"{where}: obs.state.{name}")
            for name in ("x", "y", "theta", "v", "w")
        }
    )
    goal = finite_array(obs.goal, f"{where}: obs.goal", (2,))
    obstacles = finite_array(obs.obstacles, f"{where}: obs.obstacles")
    if obstacles.size == 0:
        obstacles = obstacles.reshape(0, 2)
    elif obstacles.ndim != 2 or obstacles.shape[1] != 2:
        raise ValueError(f"{where}: obs.obstacles: expected shape (N, 2), got {obstacles.shape}")
    if obs.scan is not None:
        for name in ("angle_min", "angle_increment", "range_max"):
            finite_number(getattr(obs.scan, name), f"{where}: obs.scan.{name}")
    obs.t = finite_number(obs.t, f"{where}: obs.t")
    obs.state = state
    obs.goal = (float(goal[0]), float(goal[1]))
    obs.obstacles = obstacles
    return obs


PolicyFactory = Callable[[Any], Policy]  # called with the validated options model
POLICIES: Registry[PolicyFactory] = Registry("policy", package="vlm_social_nav.policies")
POLICY_OPTIONS: Registry[type[BaseModel]] = Registry("policy options model")


def register_policy(
    name: str, options: type[BaseModel]
) -> Callable[[PolicyFactory], PolicyFactory]:
    """Register `factory(options_model_instance) -> Policy` under `name`, with its options model.

    A taken name is an error.
    """

    def decorate(factory: PolicyFactory) -> PolicyFactory:
        POLICIES.add(name, factory)
        POLICY_OPTIONS.add(name, options)
        return factory

    return decorate


def policy_names() -> list[str]:
    return POLICIES.names()


def policy_options_model(name: str) -> type[BaseModel]:
    """The options model of the policy registered as `name`; ValueError names the allowed ones."""
    POLICIES.get(name)  # imports the plug-ins; the error lists the registered policies
    return POLICY_OPTIONS.get(name)


def make_policy(name: str, **options: Any) -> Policy:
    """Build the policy registered as `name` from `options` (validated by its options model).

    ValueError, one line, for an unknown policy or a bad option.
    """
    factory = POLICIES.get(name)
    model = POLICY_OPTIONS.get(name)
    try:
        validated = model.model_validate(options)
    except ValidationError as exc:
        lines = format_validation_error(f"policy {name!r}", exc, model).splitlines()
        raise ValueError("; ".join(lines)) from None
    return factory(validated)
