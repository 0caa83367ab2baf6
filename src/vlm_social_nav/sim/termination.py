"""How an episode ends in the world: its termination, the world's own geometric verdict.

    "collision"  the robot's body touches a person or an obstacle (world.collision())
    "goal"       the robot's centre is within the goal tolerance (world.at_goal())
    "timeout"    the scenario's time limit is reached (world.timed_out())

Checked in that order, once per control tick, by the episode runner and the gymnasium env.
This is not the judged outcome: whether the robot behaved as the scenario expects (stopped for
a gesture, kept a supervisor's distance) is decided from the record by `eval/judge.py`.
"""

from __future__ import annotations

from typing import Literal, Protocol

Termination = Literal["collision", "goal", "timeout"]
TERMINATIONS: tuple[Termination, ...] = ("collision", "goal", "timeout")


class EndConditions(Protocol):
    """What a world answers about the end of its episode (sim.world.World has all three)."""

    def collision(self) -> bool: ...

    def at_goal(self) -> bool: ...

    def timed_out(self) -> bool: ...


def termination(world: EndConditions) -> Termination | None:
    """ "collision", "goal" or "timeout" (in that order of precedence), None while it goes on."""
    if world.collision():
        return "collision"
    if world.at_goal():
        return "goal"
    if world.timed_out():
        return "timeout"
    return None
