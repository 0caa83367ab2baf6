"""The fast layer on the real clock (issue 11, item 5): the `vlm_social_nav` policy in thread
mode against an OpenAI-compatible server on 127.0.0.1 that answers after 3 s.

Ticks run at 10 Hz of wall time. A person is seen from the first tick (its query goes to the
server and takes 3 s); a stop gesture appears at tick 10, while that query is in flight. The
gesture's reflex must act in the tick the gesture is first seen (advice "reflex:gesture",
v_h = 0, the planner braking), the gesture's own query must start in that same tick
(pre-emption), and the first query's answer, arriving about 2 s later, must be dropped as
stale while the reflex holds. How long each tick takes is measured by
`benchmarks/advisor.py --server` (a benchmark, not a timed test).
"""

from __future__ import annotations

import time

import numpy as np

from test_vlm_openai_faults import ANSWER, server  # noqa: F401 (a fixture: the 127.0.0.1 server)
from vlm_social_nav.policies.base import make_policy
from vlm_social_nav.types import Detection, Observation, RobotState

PERSON = Detection("person", (100, 20, 160, 200), score=0.9)  # 180 px tall: a cue
GESTURE = Detection("gesture", (130, 30, 150, 60), score=0.9)
IMAGE = np.zeros((24, 32, 3), dtype=np.uint8)
TICK_S = 0.1  # 10 Hz


class Truth:
    """Observation.truth: the boxes a perfect detector sees this tick."""

    def __init__(self, boxes: list[Detection]) -> None:
        self.boxes = boxes

    def from_projection(self) -> list[Detection]:
        return list(self.boxes)

    def from_segmentation(self) -> list[Detection]:
        return list(self.boxes)


def test_the_gesture_reflex_acts_in_its_tick_while_a_3_s_query_is_in_flight(server) -> None:  # noqa: F811
    policy = make_policy(
        "vlm_social_nav",
        vlm="openai:m",
        vlm_options={"base_url": server.url("slow3"), "timeout_s": 10.0},
        mode="thread",
        reflexes=True,
        tracker=None,
    )
    state = RobotState(0.0, 0.0, 0.0, 0.5, 0.0)  # cruising at 0.5 m/s toward the goal
    infos, commands = [], []
    try:
        start = time.monotonic()
        for tick in range(40):  # 4 s
            boxes = [PERSON] if tick < 10 else [PERSON, GESTURE]
            obs = Observation(
                t=round(tick * TICK_S, 6),
                state=state,
                goal=(10.0, 0.0),
                render=lambda: IMAGE,
                truth=Truth(boxes),
            )
            commands.append(policy.act(obs))
            infos.append(policy.step_info())
            time.sleep(max(0.0, start + (tick + 1) * TICK_S - time.monotonic()))
    finally:
        policy.close()
    starts = [(i, e) for i, info in enumerate(infos) for e in info.queries
              if e.event == "query_started"]  # fmt: skip
    # the person's query at tick 0, the gesture's own at tick 10 (it pre-empts the first)
    assert [(i, e.cues) for i, e in starts] == [(0, ("person",)), (10, ("gesture", "person"))]
    # nothing before the gesture: the 3 s answer has not come (ticks 0-9 are 1 s)
    assert all(info.advice is None for info in infos[:10])
    # the reflex in the gesture's own tick, and every tick after while the gesture lasts
    for info, command in zip(infos[10:], commands[10:], strict=True):
        assert info.advice is not None and info.advice.source == "reflex:gesture"
        assert info.advice.v_h == 0.0
        assert command.v < state.v  # braking: 0.5 m/s is the speed it had
    # the first answer arrived after about 3 s (tick ~30) and was dropped as stale
    superseded = [i for i, info in enumerate(infos) for e in info.queries
                  if e.event == "query_superseded"]  # fmt: skip
    assert len(superseded) == 1 and 25 <= superseded[0] < 40
    assert server.hits["slow3"] >= 2 and ANSWER == "Move right with slow down"
