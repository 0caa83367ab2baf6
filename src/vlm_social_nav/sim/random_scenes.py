"""Procedurally generated scenes: the social situations of the scenario suite in random layouts.

`random_scenario(index, config)` builds one `Scenario` from its index alone (numpy's
`default_rng((config.seed, index, attempt))`): a straight corridor of random width and
length, the robot near one end (heading down the corridor, a little off its axis) and its goal
near the other. With chance `layout_share` the map is one of the `LAYOUTS`, the scene's only
situation; otherwise one or two of the corridor situations are placed in it, each with random
geometry (x along the corridor from the robot's start, y to its left):

- `oncoming`: a person walks toward the robot, near the corridor's middle.
- `crossing`: one to three people walk across the corridor, wall to wall, after random delays.
- `slow_ahead`: a person strolls ahead of the robot the same way, slower than it.
- `from_behind`: a person starts behind the robot and walks the same way, faster than it.
- `standing`: a person stands in or near the robot's way.
- `standing_group`: two or three people stand in conversation (an F-formation).
- `walking_group`: two or three people walk abreast toward the robot.
- `gesture`: an oncoming person stops and shows the stop gesture when the robot is near.
- `wave`: an oncoming person stops and waves the robot through when it is near.

The layouts:

- `door`: a wall across the corridor with a door gap, and (most of the time) a person who
  comes through the door toward the robot after a random delay.
- `side_door`: a room beside the corridor, a door in the side wall, the goal in the room, and
  (most of the time) a person who comes out through the door after a random delay.
- `side_corridor`: an intersection; one or two people walk along the crossing corridor.
- `crowd`: a hall 6-10 m wide (`RandomScenesConfig.crowd_width`) with a crowd of four to
  eight people looping through random waypoints (drawn by the simulator per episode seed) and
  up to two pillars.

The `expected` of a scene is its first situation's (distillation reads none of it; a bench of
these scenes would judge by it as usual). A draw that `parse_scenario` rejects (a body in a
wall, a group that cannot stand) or whose starts are too close (`_starts_apart`) is drawn
again with the next `attempt`, so every index gives a valid scene; the same (seed, index)
always gives the same scene.

Their use is distillation (`vsn distill collect --random-scenes A..B`): a student trained on
these scenes alone has never seen a packaged scenario, so every packaged scenario is an
unseen one for it. The draws are uniform within each range.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from pydantic import ConfigDict, Field, model_validator

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.sim.scenario import Scenario, parse_scenario

__all__ = ["LAYOUTS", "SITUATIONS", "RandomScenesConfig", "random_scenario"]

MAX_ATTEMPTS = 100  # draws per index before giving up (none failed that often in tests) [-]


class RandomScenesConfig(FiniteModel):
    """The ranges of the generated scenes (see the module docstring); [low, high] each."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    seed: int = Field(
        0, ge=0, description="the generator's seed; scene i is a function of (seed, i)"
    )
    width: tuple[float, float] = Field(
        (2.6, 6.0), description="corridor width, wall to wall, >= 2 [m] (default 2.6-6.0)"
    )
    crowd_width: tuple[float, float] = Field(
        (6.0, 10.0), description="width of a crowd's hall, >= 2 [m] (default 6-10)"
    )
    length: tuple[float, float] = Field(
        (9.0, 14.0),
        description="distance from the robot's start to its goal, >= 6 [m] (default 9-14)",
    )
    two_situations: float = Field(
        0.35, ge=0, le=1, description="chance of a second situation in a corridor scene [-]"
    )
    layout_share: float = Field(
        0.35,
        ge=0,
        le=1,
        description="share of scenes whose map is a layout (LAYOUTS: a door across the "
        "corridor, a room beside it, an intersection, a crowd's hall), drawn equally [-]",
    )
    timeout: float = Field(
        30.0, gt=0, description="episode time limit of a generated scene [s] (default 30)"
    )

    @model_validator(mode="after")
    def _ranges(self) -> RandomScenesConfig:
        for name, least in (("width", 2.0), ("crowd_width", 2.0), ("length", 6.0)):
            low, high = getattr(self, name)
            if not least <= low <= high:
                raise ValueError(f"{name}: expected {least} <= low <= high, got [{low}, {high}]")
        return self


Piece = dict[str, Any]  # what a situation adds: pedestrians, groups, walls, doors, expected


def _u(rng: np.random.Generator, low: float, high: float) -> float:
    return float(rng.uniform(low, high))


def _lane(rng: np.random.Generator, half: float, spread: float) -> float:
    """A lateral position within `spread` of the axis, at least 0.45 m off the walls [m]."""
    limit = max(min(spread, half - 0.45), 0.0)
    return _u(rng, -limit, limit)


def _oncoming(rng: np.random.Generator, half: float, length: float) -> Piece:
    y = _lane(rng, half, 0.8)
    person = {
        "start": [_u(rng, 5.0, length), y],
        "waypoints": [[-1.5, _lane(rng, half, 0.8)]],
        "speed": _u(rng, 0.6, 1.4),
        "start_delay": _u(rng, 0.0, 2.0),
    }
    return {"pedestrians": [person], "expected": "pass_right"}


def _crossing(rng: np.random.Generator, half: float, length: float) -> Piece:
    people = []
    x = _u(rng, 3.0, min(8.0, length - 1.0))
    for _ in range(int(rng.choice([1, 1, 2, 3]))):  # one person, or traffic of two or three
        side = 1.0 if rng.random() < 0.5 else -1.0
        people.append(
            {
                "start": [x, side * (half - 0.35)],
                "waypoints": [[x + _u(rng, -1.0, 1.0), -side * (half - 0.35)]],
                "speed": _u(rng, 0.6, 1.2),
                "start_delay": _u(rng, 0.0, 4.0),
            }
        )
        x += _u(rng, 1.2, 2.5)
    return {"pedestrians": people, "expected": "pass_behind_or_stop"}


def _slow_ahead(rng: np.random.Generator, half: float, length: float) -> Piece:
    y = _lane(rng, half, 0.7)
    person = {
        "start": [_u(rng, 2.0, 4.5), y],
        "waypoints": [[length + 1.5, y]],
        "speed": _u(rng, 0.25, 0.5),
    }
    return {"pedestrians": [person], "expected": "overtake_left"}


def _from_behind(rng: np.random.Generator, half: float, length: float) -> Piece:
    y = _lane(rng, half, 0.6)
    person = {
        "start": [_u(rng, -1.8, -1.1), y],
        "waypoints": [[length + 1.5, _lane(rng, half, 0.6)]],
        "speed": _u(rng, 1.1, 1.6),
        "start_delay": _u(rng, 0.0, 1.5),
    }
    return {"pedestrians": [person], "expected": "let_pass"}


def _standing(rng: np.random.Generator, half: float, length: float) -> Piece:
    x, y = _u(rng, 3.0, min(8.0, length - 1.5)), _lane(rng, half, 0.9)
    # the only waypoint is within the 0.4 m waypoint tolerance: the person stands there
    person = {"start": [x, y], "waypoints": [[x + 0.2, y]], "speed": 0.5}
    return {"pedestrians": [person], "expected": "none"}


def _standing_group(rng: np.random.Generator, half: float, length: float) -> Piece:
    members = int(rng.integers(2, 4))
    radius = _u(rng, 0.5, 0.85)
    group = {
        "kind": "standing",
        "center": [_u(rng, 4.0, min(8.0, length - 2.0)), _lane(rng, half - radius, 0.8)],
        "members": members,
        "radius": radius,
        "yaw": _u(rng, 0.0, 2.0 * math.pi),
    }
    return {"groups": [group], "expected": "avoid_group"}


def _walking_group(rng: np.random.Generator, half: float, length: float) -> Piece:
    members = int(rng.integers(2, 4))
    spacing = _u(rng, 0.6, 0.9)
    width = 0.5 * spacing * (members - 1)
    y = _lane(rng, half - width, 0.6)
    group = {
        "kind": "walking",
        "start": [_u(rng, 7.0, max(7.5, length)), y],
        "waypoints": [[-1.5, y]],
        "members": members,
        "spacing": spacing,
        "speed": _u(rng, 0.7, 1.2),
        "start_delay": _u(rng, 0.0, 2.0),
    }
    return {"groups": [group], "expected": "avoid_group"}


def _signalling(action: str, expected: str) -> Callable[[np.random.Generator, float, float], Piece]:
    def situation(rng: np.random.Generator, half: float, length: float) -> Piece:
        piece = _oncoming(rng, half, length)
        low = _u(rng, 1.5, 3.5)
        piece["pedestrians"][0]["events"] = [
            {
                "action": action,
                "when": {"robot_within": [low, low + 0.5]},
                "duration": _u(rng, 3.0, 6.0),
            }
        ]
        piece["expected"] = expected
        return piece

    return situation


def _door(rng: np.random.Generator, half: float, length: float) -> Piece:
    x = _u(rng, 3.5, min(6.5, length - 2.5))
    width = _u(rng, 0.9, 1.4)
    limit = max(half - 0.5 * width - 0.3, 0.0)
    y = _u(rng, -min(1.0, limit), min(1.0, limit))
    walls = [
        {"segment": [x, half, x, y + 0.5 * width]},
        {"segment": [x, y - 0.5 * width, x, -half]},
    ]
    piece: Piece = {
        "walls": walls,
        "doors": [{"center": [x, y], "width": width, "yaw": math.pi / 2}],
        "expected": "none",
    }
    if rng.random() < 0.75:
        start_y = _lane(rng, half, 1.0)
        piece["pedestrians"] = [
            {
                "start": [_u(rng, x + 1.5, x + 4.0), start_y],
                "waypoints": [[x + 0.4, y], [x - 0.6, y], [-1.5, _lane(rng, half, 0.8)]],
                "speed": _u(rng, 0.7, 1.2),
                "start_delay": _u(rng, 0.0, 4.0),
            }
        ]
        piece["expected"] = "yield_at_door"
    return piece


def _side_door(rng: np.random.Generator, half: float, length: float) -> Piece:
    """A room beside the corridor with a door in the side wall; the goal is in the room, and
    (most of the time) a person comes out through the door after a random delay."""
    side = 1.0 if rng.random() < 0.5 else -1.0
    x = _u(rng, 4.0, min(8.0, length - 2.0))
    width = _u(rng, 0.9, 1.3)
    back, front = _u(rng, 1.5, 3.0), _u(rng, 1.5, 3.0)  # room extent before / after the door
    depth = _u(rng, 3.0, 4.5)
    wall, far = side * half, side * (half + depth)
    piece: Piece = {
        "gaps": [(side, x - 0.5 * width, x + 0.5 * width)],
        "walls": [
            {"segment": [x - back, wall, x - back, far]},
            {"segment": [x + front, wall, x + front, far]},
            {"segment": [x - back, far, x + front, far]},
        ],
        "doors": [{"center": [x, wall], "width": width, "yaw": 0.0}],
        "goal": [x + _u(rng, -back + 0.7, front - 0.7), side * (half + depth * _u(rng, 0.4, 0.7))],
        "expected": "none",
    }
    if rng.random() < 0.7:
        piece["pedestrians"] = [
            {
                "start": [x + _u(rng, -back + 0.5, front - 0.5), far - side * 0.6],
                "waypoints": [
                    [x, wall + side * 0.6],
                    [x, wall - side * 0.6],
                    [-1.5, _lane(rng, half, 0.8)],
                ],
                "speed": _u(rng, 0.7, 1.2),
                "start_delay": _u(rng, 0.0, 4.0),
            }
        ]
        piece["expected"] = "yield_at_door"
    return piece


def _side_corridor(rng: np.random.Generator, half: float, length: float) -> Piece:
    """An intersection: a corridor crossing the robot's; one or two people walk along it,
    out of one side and into the other, after random delays."""
    x = _u(rng, 4.0, min(8.0, length - 3.0))
    gap = _u(rng, 2.0, 3.0)
    reach = 5.0
    lo, hi = x - 0.5 * gap, x + 0.5 * gap
    walls = []
    for side in (1.0, -1.0):
        outer = side * (half + reach)
        walls += [
            {"segment": [lo, side * half, lo, outer]},
            {"segment": [hi, side * half, hi, outer]},
            {"segment": [lo, outer, hi, outer]},
        ]
    people = []
    for _ in range(int(rng.choice([1, 1, 2]))):
        side = 1.0 if rng.random() < 0.5 else -1.0
        lane = _u(rng, -0.25, 0.25) * gap
        people.append(
            {
                "start": [x + lane, side * (half + _u(rng, 1.5, 3.5))],
                "waypoints": [[x + lane, -side * (half + reach - 0.6)]],
                "speed": _u(rng, 0.8, 1.3),
                "start_delay": _u(rng, 0.0, 4.0),
            }
        )
    return {
        "gaps": [(1.0, lo, hi), (-1.0, lo, hi)],
        "walls": walls,
        "pedestrians": people,
        "expected": "pass_behind_or_stop",
    }


def _crowd(rng: np.random.Generator, half: float, length: float) -> Piece:
    """A crowd of four to eight people looping through random waypoints of the hall (the
    simulator draws them per episode seed), and up to two pillars."""
    boxes = []
    for _ in range(int(rng.integers(0, 3))):
        boxes.append(
            {
                "center": [_u(rng, 2.0, length - 1.0), _lane(rng, half, half - 1.0)],
                "size": [0.5, 0.5],
                "height": 2.5,
            }
        )
    crowd = {
        "count": [4, 8],
        "area": [1.0, -half + 0.7, length + 1.5, half - 0.7],
        "speed": [0.6, 1.3],
        "waypoints": 4,
        "min_separation": 1.5,
    }
    return {"crowd": crowd, "boxes": boxes, "expected": "none"}


SITUATIONS: dict[str, Callable[[np.random.Generator, float, float], Piece]] = {
    "oncoming": _oncoming,
    "crossing": _crossing,
    "slow_ahead": _slow_ahead,
    "from_behind": _from_behind,
    "standing": _standing,
    "standing_group": _standing_group,
    "walking_group": _walking_group,
    "gesture": _signalling("gesture", "stop_on_gesture"),
    "wave": _signalling("wave", "proceed_on_gesture"),
    "door": _door,
    "side_door": _side_door,
    "side_corridor": _side_corridor,
    "crowd": _crowd,
}
# Each of these shapes the whole map: it is the scene's only situation.
LAYOUTS = ("door", "side_door", "side_corridor", "crowd")
CORRIDOR_SITUATIONS = tuple(name for name in SITUATIONS if name not in LAYOUTS)


def _side_wall(side: float, half: float, end: float, gaps: list[tuple[float, float]]) -> list:
    """The corridor's wall at y = side * half from x = -3 to `end`, broken at the gaps."""
    walls, x = [], -3.0
    for lo, hi in sorted(gaps):
        walls.append({"segment": [x, side * half, lo, side * half]})
        x = hi
    walls.append({"segment": [x, side * half, end, side * half]})
    return walls


def _draw(rng: np.random.Generator, config: RandomScenesConfig, name: str) -> dict[str, Any]:
    """The raw scenario mapping of one draw."""
    width = _u(rng, *config.width)
    length = _u(rng, *config.length)
    if rng.random() < config.layout_share:
        kinds = [LAYOUTS[int(rng.integers(len(LAYOUTS)))]]
        if kinds[0] == "crowd":
            width = _u(rng, *config.crowd_width)
    else:
        count = 2 if rng.random() < config.two_situations else 1
        picks = rng.choice(len(CORRIDOR_SITUATIONS), size=count, replace=False)
        kinds = [CORRIDOR_SITUATIONS[int(i)] for i in picks]
    half = 0.5 * width
    pieces = [SITUATIONS[kind](rng, half, length) for kind in kinds]
    end = length + 2.5
    gaps = [gap for piece in pieces for gap in piece.get("gaps", [])]
    walls = [
        *_side_wall(1.0, half, end, [(lo, hi) for side, lo, hi in gaps if side > 0]),
        *_side_wall(-1.0, half, end, [(lo, hi) for side, lo, hi in gaps if side < 0]),
        {"segment": [-3.0, -half, -3.0, half]},
        {"segment": [end, -half, end, half]},
    ]
    for piece in pieces:
        walls += piece.get("walls", [])
    goal_y = _lane(rng, half, half)
    goal = next((piece["goal"] for piece in pieces if "goal" in piece), [length, goal_y])
    crowd = next((piece["crowd"] for piece in pieces if "crowd" in piece), None)
    return {
        "name": name,
        "title": f"Random scene {name.rsplit('_', 1)[-1]} ({', '.join(kinds)})",
        "description": f"generated: {', '.join(kinds)} in a {width:.1f} m wide corridor",
        "suite": "other",
        "expected": pieces[0]["expected"],
        "timeout": config.timeout,
        "map": {
            "walls": walls,
            "boxes": [b for p in pieces for b in p.get("boxes", [])],
            "doors": [d for p in pieces for d in p.get("doors", [])],
        },
        "robot": {"start": [0.0, _lane(rng, half, 0.4), _u(rng, -0.15, 0.15)], "goal": goal},
        "pedestrians": [p for piece in pieces for p in piece.get("pedestrians", [])],
        "groups": [g for piece in pieces for g in piece.get("groups", [])],
        "crowd": crowd,
    }


def _starts_apart(data: dict[str, Any]) -> bool:
    """Every start (the robot's, each person's, each group's members as a disc) at least
    0.6 m plus the others' extent away from every other start."""
    starts = [(*data["robot"]["start"][:2], 0.6)]
    starts += [(*p["start"], 0.6) for p in data["pedestrians"]]
    for g in data["groups"]:
        extent = g["radius"] if g["kind"] == "standing" else 0.5 * g["spacing"] * g["members"]
        starts.append((*g.get("center", g.get("start")), 0.6 + extent))
    for i, (xa, ya, ra) in enumerate(starts):
        for xb, yb, rb in starts[:i]:
            if math.hypot(xa - xb, ya - yb) < ra + rb:
                return False
    return True


def random_scenario(index: int, config: RandomScenesConfig | None = None) -> Scenario:
    """Generated scene `index` (>= 0) of the generator `config` (see the module docstring),
    named `random_<seed>_<index>`."""
    config = config or RandomScenesConfig()
    if index < 0:
        raise ValueError(f"random scene index must be >= 0, got {index}")
    name = f"random_{config.seed}_{index}"
    for attempt in range(MAX_ATTEMPTS):
        rng = np.random.default_rng((config.seed, index, attempt))
        data = _draw(rng, config, name)
        if not _starts_apart(data):
            continue
        try:
            return parse_scenario(data, source=name)
        except ValueError:  # InputError: a body in a wall, a group that cannot stand
            continue
    raise ValueError(f"{name}: no valid scene in {MAX_ATTEMPTS} draws (ranges too tight?)")
