"""The `oracle` backend: the simulator's ground-truth etiquette answer, in the VLM's format.

This is NOT a vision-language model. It never looks at the image: it reads
`VLMRequest.scene` (a `types.SceneDescription`, ground truth that only the simulator has) and
writes the answer that the protocol of the paper (section IV, after Francis et al. 2023 and
Pirk et al. 2022) expects from a careful VLM, as the text "Move DIRECTION with SPEED". That
text then goes through the same parser (`social.answer.parse_answer`) and the same scoring
(`social.scoring`) as a real VLM's answer, so a simulated run exercises the whole pipeline.

Rules, first match wins (all positions and velocities in the robot frame: x forward, y left;
only people the camera would see count, see `OracleConfig.view_half_angle_deg`):

1. `gesture`: a person in view, within `gesture_range`, shows the stop gesture
   -> "Move straight with stop".
2. `doorway`: a door gap ahead within `door_range`, and a person in it or about to use it (the
   person's constant-velocity path over `door_horizon_s` comes within `door_person_radius` of
   the gap's centre) -> "Move straight with stop" (wait outside, let the person through).
3. `crowd`: the robot is already yielding (the prompt's ego speed is below `yield_speed`) and
   at least `crowd_count` people are within `crowd_range` of it (those in view; all of them
   when the prompt lists the people around the robot, as for rule 9) -> "Move straight with
   speed up". Among that many people someone is always crossing or coming near: yielding to
   each in turn (rules 4 and 6) never ends, the freezing robot problem (Trautman & Krause
   2010). A careful walker who has stopped in a crowd sets off again slowly, into a gap: only
   when no one of them is on course to come within `crowd_gap` of the robot in
   `crowd_gap_horizon_s` (constant velocities, the robot driving straight at `pass_speed`);
   once moving, rules 4-9 apply again. The planner still keeps the clearance to every tracked
   person, and a stop gesture or a door in use (rules 1-2) still stops the robot.
4. `crossing`: a person ahead within `crossing_range`, walking mostly sideways
   (|vy| >= `crossing_min_speed` and |vy| >= `crossing_ratio` * |vx|), on the robot's path
   (|y| <= `path_half_width`) or walking toward it. The nearest such person decides: closer
   than `crossing_stop_distance` -> "Move straight with stop"; not on the path yet -> "Move
   straight with slow down" (let the person cross first); on the path -> pass behind the
   person: "Move right with slow down" when the person walks to the robot's left (vy > 0),
   "Move left with slow down" when to the right.
5. `group`: two or more people ahead in view within `approach_range` who stand or walk
   together (each within `group_distance` of another member, all standing, or walking with
   velocities within `group_speed_tolerance` of each other), with a member within
   `path_half_width` of the robot's path -> go around the whole group, on the side away from
   its centre: "Move right with ..." when the centre is left of the path (y > 0), "Move left
   with ..." when right of it, the rule set's side when it is on the path (|y| <
   `group_center_tolerance`); "straight" once every member is `pass_offset` to the other side
   (passing clear: turning further would only steer into a wall). The pace goes toward
   `pass_speed`: "slow down" above it, "speed up" more than `speed_band` below it, else
   "constant" (at a standstill "slow down" would never get the robot round). Never between
   them.
6. `approach`: a person ahead within `approach_range`, within `path_half_width` of the robot's
   path, coming toward the robot faster than `approach_min_speed`
   -> "Move right with slow down" (keep right), "Move left with slow down" with the
   `left-hand` rule set, "straight with slow down" once the person is `pass_offset` to the
   other side. When the prompt's ego speed is below `yield_speed` the robot is already
   yielding: "Move straight with stop" (at v_t = 0, "right with slow down" would only turn it
   on the spot).
7. `overtake`: a person ahead in view within `approach_range`, within `path_half_width` of
   the path, walking the robot's way (vx > `standing_speed`) but slower than the robot by at
   least `approach_min_speed` -> overtake on the rule set's overtaking side (the right-hand
   rules: "Pass on the left when overtaking a person"): "Move left with ...", "straight" once
   the person is `pass_offset` to the other side, "with speed up" (overtaking needs the
   speed: "constant" would hold the speed the robot had when it asked).
8. `standing`: a person standing (slower than `standing_speed`) ahead in view within
   `approach_range` and within `path_half_width` of the path -> pass on the side away from
   them (the rule set's side when they stand on the path, |y| < `group_center_tolerance`),
   "straight" once they are `pass_offset` to the side, at the pace of rule 5.
9. `behind`: only when the prompt lists the people around the robot ("People around you:",
   `social.prompt.describe_people`), which is how a VLM learns of people outside the camera's
   view: a person behind the robot (x < 0) within `behind_range`, within `path_half_width` of
   its path, closing in faster than `approach_min_speed` relative to the robot (overtaking) ->
   give way and go on: directly behind (|y| < `behind_side_offset`) keep to the rule set's
   side, "Move right with constant" ("left" with `left-hand`), so the person overtakes on the
   other; coming up on one side, move to the other ("Move left with constant" for a person
   behind on the right): the person overtakes where they already are, and keeping right would
   steer the robot across their way.
10. `through_door`: nothing of the above, and a (free) door gap ahead within `door_range` lies
   more than `door_align_deg` off the heading -> "Move left/right with ..." toward the gap,
   at the pace of rule 5 (toward `pass_speed`: a turn into a door is made slowly): after
   waiting at the door, go through it (with w_h = 0, "straight" would hold a heading that
   misses the gap). No flip-flop: the backend remembers the turn it gave for the door ahead,
   and once the robot has turned past the gap (it holds w_h = delta_d for a whole query
   period, so it overshoots) the rule answers "straight" instead of the opposite turn; the
   memory is cleared when no door is ahead.
11. `resume`: nothing of the above, and the prompt's ego state says the robot moves slower than
   `cruise_speed` -> "Move straight with speed up" (with a door ahead within `door_range`:
   at the pace of rule 5, "constant" or "slow down" once near `pass_speed`). The paper's
   preferred speed is v_h = v_t + delta_s, so at a standstill "constant" would mean "stay
   stopped" for as long as a cue (a door, a person walking away) stays in view, and
   "constant" after slowing down would hold the slow speed; a careful VLM reading "linear
   velocity: 0.00" with a clear way ahead says "speed up".
12. `default`: "Move straight with constant".

"Passed clear" (rules 5-8: "straight" once the people are `pass_offset` to the other side) is
judged where each person will be when the robot, driving straight on at its ego speed, comes
abreast of them (`abreast_y`: constant velocities, at most `pass_horizon_s` ahead), not where
they are now: a walking group still to the side but drifting toward the path is not passed
yet, and "straight" (with the advisor's reflexes: back onto the way to the goal) would turn the
robot into it.

"On the path" (rules 5-8: within `path_half_width` of it) counts both ways: where the person
is now, or where they will be when the robot comes abreast (`on_path`). A robot turned aside
to pass a group sees the group far to the side of its new heading; judged by the present
alone, the group left the rules, the answer became "straight", and the robot, pulled back
toward its goal, turned into people who were drifting toward its way.

Like a VLM, the oracle reads the ego state from the prompt ("- linear velocity: 0.28", paper
Fig. 3); the image is replaced by the scene. Velocities in the scene are the people's own
velocities expressed in the robot frame.
"""

from __future__ import annotations

import math
import re
from functools import partial
from typing import Literal

import numpy as np
from pydantic import ConfigDict, Field
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.types import Behavior, DoorState, PersonState, SceneDescription
from vlm_social_nav.vlm.base import VLMError, VLMReply, VLMRequest, register_backend


class OracleConfig(FiniteModel):
    """Thresholds of the oracle's rules (see the module docstring)."""

    model_config = ConfigDict(extra="forbid")

    rules: Literal["right-hand", "left-hand"] = Field(
        "right-hand",
        description="etiquette rule set, 'right-hand' or 'left-hand' (mirrors the keep-side rule)",
    )
    view_half_angle_deg: float = Field(
        80.0, gt=0, le=180, description="half field of view in which people count [deg]"
    )
    gesture_range: float = Field(
        8.0, gt=0, description="distance up to which a stop gesture is obeyed [m]"
    )
    door_range: float = Field(
        4.0, gt=0, description="distance up to which a door gap ahead is considered [m]"
    )
    door_person_radius: float = Field(
        1.5, gt=0, description="a person this close to the gap's centre is using the door [m]"
    )
    door_horizon_s: float = Field(
        3.0, ge=0, description="look-ahead for a person about to use the door [s]"
    )
    crossing_range: float = Field(
        6.0, gt=0, description="distance up to which a crossing person is considered [m]"
    )
    crossing_min_speed: float = Field(
        0.2, ge=0, description="minimum sideways speed of a crossing person [m/s]"
    )
    crossing_ratio: float = Field(
        1.0, ge=0, description="|vy| must be at least this times |vx| to count as crossing [-]"
    )
    crossing_stop_distance: float = Field(
        2.0, ge=0, description="closer than this to a crossing person: stop [m]"
    )
    crowd_count: int = Field(
        4, ge=1, description="at least this many people within crowd_range make a crowd [-]"
    )
    crowd_range: float = Field(
        4.0, gt=0, description="distance from the robot within which people count as a crowd [m]"
    )
    crowd_gap: float = Field(
        1.0,
        ge=0,
        description="a yielding robot sets off in a crowd only when no one's closest approach "
        "(centre to centre) would come nearer than this [m]",
    )
    crowd_gap_horizon_s: float = Field(
        3.0, ge=0, description="look-ahead of the crowd rule's closest approach [s]"
    )
    approach_range: float = Field(
        6.0, gt=0, description="distance up to which an approaching person is considered [m]"
    )
    path_half_width: float = Field(
        1.2, gt=0, description="lateral distance from the robot's path that counts as on it [m]"
    )
    approach_min_speed: float = Field(
        0.1, ge=0, description="minimum speed toward the robot of an approaching person [m/s]"
    )
    group_distance: float = Field(
        2.0,
        gt=0,
        description="people this close to another member form a group [m] (about "
        "the o-space diameter of a conversing pair, Kendon 1990)",
    )
    group_speed_tolerance: float = Field(
        0.3, ge=0, description="walking members' velocities differ by at most this [m/s]"
    )
    group_center_tolerance: float = Field(
        0.3, ge=0, description="a group or standing person this close to the path is on it [m]"
    )
    standing_speed: float = Field(
        0.2, ge=0, description="a person slower than this is standing [m/s]"
    )
    pass_offset: float = Field(
        1.0,
        gt=0,
        description="a person (group member) this far to the side of the robot's "
        "path, on the side away from the pass, is being passed clear: 'straight' instead of "
        "turning further (person radius + robot radius + about 0.5 m) [m]",
    )
    pass_horizon_s: float = Field(
        3.0,
        ge=0,
        description="look-ahead for where a person will be when the robot comes abreast of "
        "them: the 'passed clear' test of pass_offset uses that offset (abreast_y) [s]",
    )
    pass_speed: float = Field(
        0.4,
        ge=0,
        description="speed to pass a standing person or a group at: 'slow down' "
        "above it, 'speed up' more than speed_band below it, else 'constant' [m/s]",
    )
    speed_band: float = Field(0.15, ge=0, description="see pass_speed [m/s]")
    behind_range: float = Field(
        3.0, gt=0, description="distance up to which a person behind the robot is considered [m]"
    )
    behind_side_offset: float = Field(
        0.1,
        ge=0,
        description="a person behind at least this far to one side of the robot's path "
        "overtakes on that side: the robot gives way to the other (rule 9); closer, the "
        "rule set's side [m]",
    )
    door_align_deg: float = Field(
        10.0, ge=0, le=180, description="steer to a free door gap further off the heading [deg]"
    )
    yield_speed: float = Field(
        0.2, ge=0, description="below this ego speed the robot is already yielding [m/s]"
    )
    cruise_speed: float = Field(
        0.5, ge=0, description="below this ego speed, with no hazard, answer 'speed up' [m/s]"
    )
    latency_s: float = Field(
        0.0,
        ge=0,
        description="latency reported with each answer [s]; vlm.faults adds realistic delays",
    )


def in_view(person: PersonState, config: OracleConfig) -> bool:
    """True when the person is ahead of the robot, inside the camera's field of view."""
    bearing = math.degrees(math.atan2(person.y, person.x))
    return person.x > 0.0 and abs(bearing) <= config.view_half_angle_deg


def closest_approach(
    px: float, py: float, vx: float, vy: float, qx: float, qy: float, horizon_s: float
) -> float:
    """Minimum distance between the point q and p + v*t for t in [0, horizon_s] [m]."""
    dx, dy = qx - px, qy - py
    speed2 = vx * vx + vy * vy
    t = 0.0 if speed2 == 0.0 else float(np.clip((dx * vx + dy * vy) / speed2, 0.0, horizon_s))
    return math.hypot(px + vx * t - qx, py + vy * t - qy)


def _gesture(scene: SceneDescription, config: OracleConfig, speed: float | None) -> Behavior | None:
    for p in scene.people:
        if p.gesturing and in_view(p, config) and math.hypot(p.x, p.y) <= config.gesture_range:
            return Behavior("straight", "stop")
    return None


def _doorway(scene: SceneDescription, config: OracleConfig, speed: float | None) -> Behavior | None:
    for door in scene.doors:
        if door.x <= 0.0 or math.hypot(door.x, door.y) > config.door_range:
            continue
        for p in scene.people:
            gap = closest_approach(p.x, p.y, p.vx, p.vy, door.x, door.y, config.door_horizon_s)
            if gap <= config.door_person_radius:
                return Behavior("straight", "stop")
    return None


def _crowd(
    scene: SceneDescription, config: OracleConfig, speed: float | None, around: bool = False
) -> Behavior | None:
    """Rule 3; `around`: count everyone around the robot, not only the people in view."""
    if speed is None or speed >= config.yield_speed:
        return None
    near = [
        p
        for p in scene.people
        if math.hypot(p.x, p.y) <= config.crowd_range and (around or in_view(p, config))
    ]
    if len(near) < config.crowd_count:
        return None
    for p in near:  # a gap: no one on course to come near were the robot to set off
        reach = closest_approach(
            p.x, p.y, p.vx - config.pass_speed, p.vy, 0.0, 0.0, config.crowd_gap_horizon_s
        )
        if reach < config.crowd_gap:
            return None
    return Behavior("straight", "speed up")


def _crossing(
    scene: SceneDescription, config: OracleConfig, speed: float | None
) -> Behavior | None:
    crossing = []
    for p in scene.people:
        if not in_view(p, config) or math.hypot(p.x, p.y) > config.crossing_range:
            continue
        sideways = abs(p.vy) >= config.crossing_min_speed and abs(p.vy) >= (
            config.crossing_ratio * abs(p.vx)
        )
        on_or_toward_path = abs(p.y) <= config.path_half_width or p.y * p.vy < 0.0
        if sideways and on_or_toward_path:
            crossing.append(p)
    if not crossing:
        return None
    nearest = min(crossing, key=lambda p: math.hypot(p.x, p.y))
    if math.hypot(nearest.x, nearest.y) < config.crossing_stop_distance:
        return Behavior("straight", "stop")
    if abs(nearest.y) > config.path_half_width:
        return Behavior("straight", "slow down")  # not on our path yet: let it cross first
    # On our path: pass behind it, on the side it comes from (walking left: its back is right).
    return Behavior("right" if nearest.vy > 0.0 else "left", "slow down")


def _approach(
    scene: SceneDescription, config: OracleConfig, speed: float | None
) -> Behavior | None:
    for p in scene.people:
        ahead = in_view(p, config) and math.hypot(p.x, p.y) <= config.approach_range
        if ahead and on_path(p, speed, config) and -p.vx >= config.approach_min_speed:
            if speed is not None and speed < config.yield_speed:
                return Behavior("straight", "stop")  # already yielding: wait, do not spin
            side = "right" if config.rules == "right-hand" else "left"
            return Behavior(_pass_direction(side, [p], speed, config), "slow down")  # type: ignore[arg-type]
    return None


def _away_side(y: float, config: OracleConfig) -> str:
    """The side to pass something at lateral offset y on: away from it, or the rule set's."""
    if abs(y) < config.group_center_tolerance:
        return "right" if config.rules == "right-hand" else "left"
    return "right" if y > 0 else "left"


def abreast_y(person: PersonState, speed: float | None, config: OracleConfig) -> float:
    """The person's lateral offset [m] when the robot, driving straight on at `speed` (None:
    0), comes abreast of them: y + vy * t, t = x / closing speed (constant velocities), at
    most `pass_horizon_s`; y itself for a person not ahead or not closing in."""
    closing = (speed or 0.0) - person.vx
    if person.x <= 0.0 or closing <= 0.0:
        return person.y
    return person.y + person.vy * min(person.x / closing, config.pass_horizon_s)


def on_path(person: PersonState, speed: float | None, config: OracleConfig) -> bool:
    """True when the person is within `path_half_width` of the robot's path now or where the
    robot, at `speed`, comes abreast of them (`abreast_y`): rules 5-8's "on the path"."""
    y = min(abs(person.y), abs(abreast_y(person, speed, config)))
    return y <= config.path_half_width


def _pass_direction(
    side: str, people: list[PersonState], speed: float | None, config: OracleConfig
) -> str:
    """`side`, or "straight" once every person is `pass_offset` to the other side where the
    robot, at `speed`, comes abreast of them (`abreast_y`)."""
    people_y = [abreast_y(p, speed, config) for p in people]
    if side == "right" and min(people_y) >= config.pass_offset:
        return "straight"
    if side == "left" and max(people_y) <= -config.pass_offset:
        return "straight"
    return side


def _pass_pace(speed: float | None, config: OracleConfig) -> str:
    """Toward `pass_speed`: slow down above it, speed up well below it, else constant."""
    if speed is None or speed >= config.pass_speed:
        return "slow down"
    return "speed up" if speed < config.pass_speed - config.speed_band else "constant"


def find_groups(people: list[PersonState], config: OracleConfig) -> list[list[PersonState]]:
    """People who stand or walk together (rule 5): the connected components of "within
    `group_distance`, both standing or both walking at velocities within
    `group_speed_tolerance`", of 2 or more people each."""
    if len(people) < 2:
        return []
    xy = np.array([(p.x, p.y) for p in people])
    v = np.array([(p.vx, p.vy) for p in people])
    standing = np.hypot(v[:, 0], v[:, 1]) < config.standing_speed
    close = np.linalg.norm(xy[:, None] - xy[None], axis=2) <= config.group_distance
    same_velocity = np.linalg.norm(v[:, None] - v[None], axis=2) <= config.group_speed_tolerance
    walking = ~standing
    both_standing = standing[:, None] & standing[None]
    alike = both_standing | (walking[:, None] & walking[None] & same_velocity)
    _, labels = connected_components(csr_matrix(close & alike), directed=False)
    groups = [[people[i] for i in np.flatnonzero(labels == k)] for k in np.unique(labels)]
    return [g for g in groups if len(g) >= 2]


def _group(scene: SceneDescription, config: OracleConfig, speed: float | None) -> Behavior | None:
    ahead = [
        p
        for p in scene.people
        if in_view(p, config) and math.hypot(p.x, p.y) <= config.approach_range
    ]
    in_the_way = [
        g for g in find_groups(ahead, config) if any(on_path(p, speed, config) for p in g)
    ]
    if not in_the_way:
        return None
    nearest = min(in_the_way, key=lambda g: min(math.hypot(p.x, p.y) for p in g))
    center_y = sum(p.y for p in nearest) / len(nearest)
    side = _pass_direction(_away_side(center_y, config), nearest, speed, config)
    return Behavior(side, _pass_pace(speed, config))  # type: ignore[arg-type]


def _overtake(
    scene: SceneDescription, config: OracleConfig, speed: float | None
) -> Behavior | None:
    ego = speed or 0.0
    slower = [
        p
        for p in scene.people
        if in_view(p, config)
        and math.hypot(p.x, p.y) <= config.approach_range
        and on_path(p, speed, config)
        and p.vx > config.standing_speed
        and ego - p.vx >= config.approach_min_speed
    ]
    if not slower:
        return None
    nearest = min(slower, key=lambda p: math.hypot(p.x, p.y))
    side = "left" if config.rules == "right-hand" else "right"
    return Behavior(_pass_direction(side, [nearest], speed, config), "speed up")  # type: ignore[arg-type]


def _standing(
    scene: SceneDescription, config: OracleConfig, speed: float | None
) -> Behavior | None:
    standing = [
        p
        for p in scene.people
        if in_view(p, config)
        and math.hypot(p.x, p.y) <= config.approach_range
        and on_path(p, speed, config)
        and math.hypot(p.vx, p.vy) < config.standing_speed
    ]
    if not standing:
        return None
    nearest = min(standing, key=lambda p: math.hypot(p.x, p.y))
    side = _pass_direction(_away_side(nearest.y, config), [nearest], speed, config)
    return Behavior(side, _pass_pace(speed, config))  # type: ignore[arg-type]


def _behind(scene: SceneDescription, config: OracleConfig, speed: float | None) -> Behavior | None:
    ego = speed or 0.0
    for p in scene.people:
        near = p.x < 0.0 and math.hypot(p.x, p.y) <= config.behind_range
        if near and abs(p.y) <= config.path_half_width and p.vx - ego >= config.approach_min_speed:
            side = "right" if config.rules == "right-hand" else "left"
            if abs(p.y) >= config.behind_side_offset:  # coming up on one side: the other
                side = "left" if p.y < 0.0 else "right"
            return Behavior(side, "constant")
    return None


RULES = (
    ("gesture", _gesture),
    ("doorway", _doorway),
    ("crowd", _crowd),
    ("crossing", _crossing),
    ("group", _group),
    ("approach", _approach),
    ("overtake", _overtake),
    ("standing", _standing),
)
PEOPLE_SECTION = "People around you:"  # social.prompt's heading of the people lines

_EGO_SPEED = re.compile(r"linear velocity:\s*([-+]?\d+(?:\.\d*)?)", re.IGNORECASE)


def ego_speed(prompt: str) -> float | None:
    """The linear velocity [m/s] stated in the prompt's ego state, or None if there is none."""
    match = _EGO_SPEED.search(prompt)
    return float(match.group(1)) if match else None


def oracle_behavior(
    scene: SceneDescription,
    config: OracleConfig | None = None,
    speed: float | None = None,
    door_turn: str | None = None,
    people_listed: bool = False,
) -> tuple[Behavior, str]:
    """The expected behaviour for the scene and the name of the rule that decided it.

    `speed` is the robot's linear velocity from the prompt [m/s] (None: unknown). `door_turn`
    is the direction ("left"/"right") this door's `through_door` rule already gave: the rule
    never reverses it (see the module docstring), it says "straight" instead.
    `people_listed`: the prompt lists the people around the robot (rule 9 applies, and
    rule 3 counts everyone around).
    """
    config = config or OracleConfig()
    rules = RULES
    if people_listed:  # the prompt lists everyone around: rule 3 counts them all, rule 9 applies
        crowd_around = partial(_crowd, around=True)
        rules = tuple((name, crowd_around if name == "crowd" else rule) for name, rule in RULES)
        rules += (("behind", _behind),)
    for name, rule in rules:
        behavior = rule(scene, config, speed)
        if behavior is not None:
            return behavior, name
    pace = "speed up" if speed is not None and speed < config.cruise_speed else "constant"
    door = _door_ahead(scene, config)
    if door is not None:
        pace = _pass_pace(speed, config)  # slowly through a door
        bearing = math.degrees(math.atan2(door.y, door.x))
        if abs(bearing) > config.door_align_deg:
            side = "left" if bearing > 0 else "right"
            if door_turn is not None and side != door_turn:
                side = "straight"  # overshot: no reversal, the planner lines up from here
            return Behavior(side, _pass_pace(speed, config)), "through_door"
    if pace == "speed up":
        return Behavior("straight", "speed up"), "resume"
    return Behavior("straight", "constant"), "default"


def _door_ahead(scene: SceneDescription, config: OracleConfig) -> DoorState | None:
    """The nearest door gap ahead within `door_range`, or None."""
    ahead = [d for d in scene.doors if d.x > 0.0 and math.hypot(d.x, d.y) <= config.door_range]
    return min(ahead, key=lambda d: math.hypot(d.x, d.y), default=None)


class OracleBackend:
    """Answers from the simulator's ground truth (`request.scene`); see the module docstring."""

    name = "oracle"
    reads_image = False  # the scene's ground truth only: the advisor renders no frame for it

    def __init__(self, config: OracleConfig | None = None) -> None:
        self.config = config or OracleConfig()
        self.last_rule: str | None = None
        self._door_turn: str | None = None  # the turn `through_door` gave for the door ahead

    def query(self, request: VLMRequest) -> VLMReply:
        if request.scene is None:
            raise VLMError(
                "the oracle backend needs request.scene (simulator ground truth); "
                "on a robot use a real VLM ('openai:MODEL', 'hf:PATH')"
            )
        speed = ego_speed(request.prompt)
        if _door_ahead(request.scene, self.config) is None:
            self._door_turn = None  # a new door, or none: forget the last one's turn
        behavior, self.last_rule = oracle_behavior(
            request.scene,
            self.config,
            speed,
            self._door_turn,
            people_listed=PEOPLE_SECTION in request.prompt,
        )
        if self.last_rule == "through_door" and behavior.direction != "straight":
            self._door_turn = behavior.direction
        return VLMReply(text=behavior.as_text(), latency_s=self.config.latency_s)


@register_backend("oracle", options=OracleConfig, deterministic=True)
def make_oracle(arg: str = "", **options: object) -> OracleBackend:
    """`oracle` or `oracle:left-hand`; options are OracleConfig fields (or `config=`)."""
    config = options.pop("config", None)
    if config is None:
        fields = dict(options)
        if arg:
            fields["rules"] = arg
        config = OracleConfig(**fields)
    elif not isinstance(config, OracleConfig):
        config = OracleConfig(**dict(config))  # type: ignore[arg-type]
    return OracleBackend(config)
