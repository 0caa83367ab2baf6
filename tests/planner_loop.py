"""What the planner tests take from outside the package: the demo's closed loop.

examples/plan_demo.py (the planner demo, not part of the installed package) holds `simulate`,
a minimal closed loop (perfect velocity tracking, the rollout's unicycle step); this helper puts
examples/ on the path and re-exports it and the demo module, so test modules import them like
any helper here.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
BENCHMARKS = ROOT / "benchmarks"
if str(EXAMPLES) not in sys.path:
    sys.path.insert(0, str(EXAMPLES))

import plan_demo  # noqa: E402
from plan_demo import SimResult, simulate  # noqa: E402

__all__ = ["BENCHMARKS", "EXAMPLES", "SimResult", "plan_demo", "simulate"]
