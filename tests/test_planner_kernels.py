"""The planner's compiled loops are ready before a robot's first tick (`planner.warm_up`)."""

from __future__ import annotations

import math

from vlm_social_nav.planner import kernels, warm_up

KERNELS = (
    "rollout_clearance",
    "people_least_clearance",
    "continuation_clearances",
    "continuation_costs",
    "personal_space_exponents",
    "sample_box",
)


def test_warm_up_compiles_every_loop_the_critics_call() -> None:
    """After one warm-up plan each kernel has a compiled signature (numba's dispatcher), and
    the plan saw the wall and the two people: finite command, the wall priced or vetoed,
    personal space priced."""
    plan = warm_up()
    for name in KERNELS:
        assert getattr(kernels, name).signatures, name
    assert math.isfinite(plan.command.v) and math.isfinite(plan.command.w)
    assert plan.costs["proxemics"].max() > 0.0
    assert plan.costs["obstacle"].max() > 0.0  # a veto (inf) or a price: the wall was seen
