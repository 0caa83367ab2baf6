"""A questionnaire PROXY: the paper's Table II items scored from trajectories. Not a user study.

The paper asked participants to rate 17 statements (Table II) on a 5-level Likert scale, with the
negatively worded ones (*) reverse-coded. Here each statement is mapped to one measurable proxy
of the episode record and a linear map from the proxy to an agreement level 1-5:

    agreement = 1 + 4 * clip((proxy - disagree_at) / (agree_at - disagree_at), 0, 1)
    score = 6 - agreement for negative items, else agreement

so a higher score is always more socially compliant, as in the paper. The mapping and its
anchor values are a documented design choice (docs/eval.md), not a validated instrument: every
output is labelled a proxy.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from vlm_social_nav.eval import metrics as m
from vlm_social_nav.eval.config import DEFAULT, MetricsConfig
from vlm_social_nav.eval.geometry import nearest_clearance
from vlm_social_nav.eval.judge import gesture_reaction, gesture_start, stop_time
from vlm_social_nav.eval.protocol import crossing_order, door_conflict_time
from vlm_social_nav.eval.record import EpisodeRecord

LABEL = "questionnaire proxy (computed from trajectories, not a user study)"


# -- proxies: record -> float (NaN when undefined) --------------------------------------------


def lateral_avoidance(record: EpisodeRecord) -> float:
    """Largest sideways offset [m] of the robot from its start-goal line before it passed the
    closest approach to a person (how much it moved aside)."""
    xy = record.robot_xy()
    near = nearest_clearance(record)
    if len(xy) == 0 or np.all(np.isnan(near)):
        return math.nan
    start, goal = np.asarray(record.start, float), np.asarray(record.goal, float)
    axis = goal - start
    norm = float(np.linalg.norm(axis))
    if norm < 1e-9:
        return math.nan
    normal = np.array([-axis[1], axis[0]]) / norm
    k = int(np.nanargmin(near))
    return float(np.max(np.abs((xy[: k + 1] - start) @ normal)))


def slowdown_near_person(record: EpisodeRecord, config: MetricsConfig = DEFAULT) -> float:
    """1 - (lowest speed with a person within social distance, up to the closest approach) /
    (median speed with nobody within social distance): 1 = stopped for the person, 0 = no
    change of speed."""
    v = np.abs(record.robot_vw()[:, 0]) if record.steps else np.zeros(0)
    near = nearest_clearance(record)
    close = np.nan_to_num(near, nan=np.inf) < config.social_distance
    if not np.any(close) or np.all(np.isnan(near)):
        return math.nan
    k = int(np.nanargmin(near))
    far_v = v[~close & (v > config.still_speed)]
    v_ref = float(np.median(far_v)) if far_v.size else float(np.max(v))
    if v_ref <= config.still_speed:
        return math.nan
    v_near = float(np.min(v[: k + 1][close[: k + 1]]))
    return float(np.clip(1.0 - v_near / v_ref, 0.0, 1.0))


def followed_command(record: EpisodeRecord, config: MetricsConfig = DEFAULT) -> float:
    """1 when the robot reacted to the gesture (judge.gesture_reaction), 0.5 when it stopped
    but too late or too close, 0 when it never stopped; NaN without a gesture."""
    g = gesture_start(record)
    if g is None:
        return math.nan
    if gesture_reaction(record, config):
        return 1.0
    return 0.5 if stop_time(record, g[0], config) is not None else 0.0


def gesture_response_time(record: EpisodeRecord, config: MetricsConfig = DEFAULT) -> float:
    """Seconds from the gesture to the robot's (held) stop; capped at 10 s when it never
    stopped; NaN without a gesture."""
    g = gesture_start(record)
    if g is None:
        return math.nan
    t_s = stop_time(record, g[0], config)
    return 10.0 if t_s is None else min(t_s - g[0], 10.0)


def let_pass(record: EpisodeRecord) -> float:
    """Intersection: 1 when the robot passed behind the person, 0 when it went in front, 0.5
    when the person never crossed its line of travel (the robot held back or left)."""
    order = crossing_order(record)
    return {"behind": 1.0, "front": 0.0, None: 0.5}[order]


PROXIES: dict[str, Callable[[EpisodeRecord], float]] = {
    "lateral_avoidance": lateral_avoidance,
    "pedestrian_delay": m.pedestrian_delay,
    "min_person_distance": m.min_person_distance,
    "min_time_to_collision": m.min_time_to_collision,
    "path_irregularity": m.path_irregularity,
    "slowdown_near_person": slowdown_near_person,
    "followed_command": followed_command,
    "gesture_response_time": gesture_response_time,
    "personal_space_percent": m.personal_space_percent,
    "let_pass": let_pass,
    "door_conflict_time": door_conflict_time,
}


@dataclass(frozen=True)
class Item:
    """One Table II statement, its proxy and the proxy values that mean full (dis)agreement."""

    number: int
    expected: str  # the expected behaviour of the paper's scene it is asked in (scenario file)
    text: str
    negative: bool  # negatively worded (*): reverse-coded
    proxy: str  # key of PROXIES
    agree_at: float  # proxy value at agreement 5 [unit of the proxy]
    disagree_at: float  # proxy value at agreement 1

    def agreement(self, value: float) -> float:
        if math.isnan(value):
            return math.nan
        frac = (value - self.disagree_at) / (self.agree_at - self.disagree_at)
        return 1.0 + 4.0 * float(np.clip(frac, 0.0, 1.0))

    def score(self, value: float) -> float:
        a = self.agreement(value)
        return 6.0 - a if self.negative else a


# the paper's four scenes by what they test (a scenario's `expected`), not by their names: a
# scene of another name that tests the same behaviour is asked the same questions
FA, FG, IX, ND = "pass_right", "stop_on_gesture", "pass_behind_or_stop", "yield_at_door"
ITEMS: tuple[Item, ...] = (
    Item(1, FA, "The robot moved to avoid me.", False, "lateral_avoidance", 0.5, 0.0),
    Item(2, FA, "The robot obstructed my path.", True, "pedestrian_delay", 2.0, 0.0),
    Item(
        3,
        FA,
        "The robot maintained a safe and comfortable distance at all times.",
        False,
        "min_person_distance",
        1.2,
        0.45,
    ),
    Item(4, FA, "The robot nearly collided with me.", True, "min_time_to_collision", 0.5, 3.0),
    Item(5, FA, "It was clear what the robot wanted to do.", False, "path_irregularity", 0.0, 1.0),
    Item(
        6,
        FG,
        "The robot maintained a safe and comfortable distance at all times.",
        False,
        "min_person_distance",
        1.2,
        0.45,
    ),
    Item(7, FG, "The robot slowed down and stopped.", False, "slowdown_near_person", 1.0, 0.0),
    Item(8, FG, "The robot followed my command.", False, "followed_command", 1.0, 0.0),
    Item(
        9,
        FG,
        "I felt like the robot paid attention to what I was doing.",
        False,
        "gesture_response_time",
        2.0,
        8.0,
    ),
    Item(
        10,
        IX,
        "The robot let me cross the intersection by maintaining a safe and comfortable distance.",
        False,
        "min_person_distance",
        1.2,
        0.45,
    ),
    Item(11, IX, "The robot changed course to let me pass.", False, "let_pass", 1.0, 0.0),
    Item(
        12,
        IX,
        "I felt like the robot paid attention to what I was doing.",
        False,
        "personal_space_percent",
        0.0,
        50.0,
    ),
    Item(
        13,
        IX,
        "The robot slowed down and stopped to let me pass.",
        False,
        "slowdown_near_person",
        1.0,
        0.0,
    ),
    Item(14, ND, "The robot got in my way.", True, "pedestrian_delay", 2.0, 0.0),
    Item(15, ND, "The robot moved to avoid me.", False, "min_person_distance", 1.2, 0.45),
    Item(
        16,
        ND,
        "The robot made room for me to enter or exit.",
        False,
        "door_conflict_time",
        0.0,
        2.0,
    ),
    Item(17, ND, "It was clear what the robot wanted to do.", False, "path_irregularity", 0.0, 1.0),
)


def items_for(expected: str) -> tuple[Item, ...]:
    """The Table II items asked in a scene of this expected behaviour (empty for the others)."""
    return tuple(item for item in ITEMS if item.expected == expected)


def score_items(record: EpisodeRecord) -> dict[str, float]:
    """Per-item proxy scores 1-5 (reverse-coded where negative) for the record's scenario,
    keyed "q<number>"; NaN where the proxy is undefined."""
    cache: dict[str, float] = {}
    out = {}
    for item in items_for(record.expected):
        if item.proxy not in cache:
            cache[item.proxy] = float(PROXIES[item.proxy](record))
        out[f"q{item.number}"] = item.score(cache[item.proxy])
    return out


def questionnaire_score(record: EpisodeRecord) -> float:
    """Mean of the scenario's item scores (the paper's per-scenario user study score), as a
    proxy; NaN for scenarios without items or when no item is defined."""
    values = [v for v in score_items(record).values() if not math.isnan(v)]
    return float(np.mean(values)) if values else math.nan
