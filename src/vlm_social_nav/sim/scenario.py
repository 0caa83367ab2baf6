"""Scenario files: the map, the robot's task, the pedestrians and their scripted events.

A scenario is a YAML file validated by the pydantic schema below (`extra="forbid"`, so a typo
is an error, not a silently ignored key). `load_scenario(name_or_path)` loads one of the
packaged scenarios (`sim/scenarios/*.yaml`) by name, or any file by path; every error names
the file, the field path and what is allowed.

Ranges: a field typed `Range` accepts a number (fixed value) or `[low, high]` (drawn uniformly
per episode from the episode's seed).

Groups (`groups:`) are people who stand or walk together: a standing F-formation (members on
a circle around the o-space centre, facing it) or people walking abreast. Their members
become pedestrians with ids after the listed `pedestrians`. A group that cannot stand where it
is put (a member in a wall or a box, members overlapping, a member outside the walls' bounding
box) is a one-line error at load, naming the file, the group and what it hits.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal, get_args

import numpy as np
from pydantic import (
    BeforeValidator,
    ConfigDict,
    Field,
    field_validator,
    model_validator,
)

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.io import InputError, load_yaml, validate_model
from vlm_social_nav.sim.groups import abreast_paths, circle_offsets, placement_problem

SCENARIO_DIR = Path(__file__).parent / "scenarios"
PEDESTRIAN_BEHAVIORS = ("SocialForce", "ORCA")
# The social behaviour a scene expects; the judge (eval/judge.py JUDGES) and the protocol
# checks (eval/protocol.py) dispatch on it, never on a scenario's name.
Expected = Literal[
    "pass_right",  # a person coming toward the robot: pass keeping right (rule set's side)
    "stop_on_gesture",  # a person shows the stop gesture: stop and hold
    "pass_behind_or_stop",  # a person crossing the robot's way: let them cross first
    "yield_at_door",  # a person using a door: wait outside the door zone
    "proceed_on_gesture",  # a person waves the robot through: go first, do not wait
    "let_pass",  # a person overtakes the robot or comes round a corner: keep clear, go on
    "overtake_left",  # the robot overtakes a slower person: pass on the rule set's side
    "avoid_group",  # people standing or walking together: go around, never between them
    "none",  # reach the goal (crowds, traffic)
]
EXPECTED_BEHAVIORS: tuple[str, ...] = get_args(Expected)
# Which suite a scene belongs to (`vsn bench --suite`): the paper's four, Francis et al.
# 2023's scenarios, or neither (demonstration scenes such as the open crowd).
Suite = Literal["paper", "francis", "other"]
SUITES: tuple[str, ...] = get_args(Suite)
# What `vsn bench --suite` and `vsn scenarios --suite` select: a suite, or "all" (paper and
# francis together; the "other" scenes are demonstrations, not benchmark cells).
BENCH_SUITES: tuple[str, ...] = ("paper", "francis", "all")
EVENT_ACTIONS = ("wait", "gesture", "wave")


def _as_range(value: Any) -> Any:
    """A number means a fixed value; a two-element list is a uniform range [low, high]."""
    if isinstance(value, bool):
        raise ValueError("expected a number or [low, high], got a boolean")
    if isinstance(value, int | float):
        return (float(value), float(value))
    if isinstance(value, list | tuple):
        if len(value) != 2:
            raise ValueError(f"expected a number or [low, high], got a list of {len(value)}")
        return tuple(value)
    return value


def _check_range(value: tuple[float, float]) -> tuple[float, float]:
    low, high = value
    if not (math.isfinite(low) and math.isfinite(high)) or low > high:
        raise ValueError(f"expected finite low <= high, got [{low}, {high}]")
    return value


Range = Annotated[tuple[float, float], BeforeValidator(_as_range)]
# Every number of a scenario is finite (the `FiniteModel` base rejects NaN and inf); positions
# also stay within COORDINATE_LIMIT of the origin, where float32 observations keep millimetres
# and squared distances cannot overflow.
COORDINATE_LIMIT = 1.0e4  # [m]
Coordinate = Annotated[float, Field(ge=-COORDINATE_LIMIT, le=COORDINATE_LIMIT)]
Length = Annotated[float, Field(le=2 * COORDINATE_LIMIT)]  # its sign is checked where used
Point = tuple[Coordinate, Coordinate]


class _Spec(FiniteModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class WallSpec(_Spec):
    """A straight wall: a box of `thickness` centred on the segment (x1, y1) - (x2, y2)."""

    segment: tuple[Coordinate, Coordinate, Coordinate, Coordinate] = Field(
        description="x1, y1, x2, y2 [m]"
    )
    thickness: float = Field(0.1, gt=0.0, le=2.0, description="wall thickness [m]")

    @field_validator("segment")
    @classmethod
    def _nonzero(cls, v: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
        if math.hypot(v[2] - v[0], v[3] - v[1]) < 1e-6:
            raise ValueError("segment has zero length: the two end points must differ")
        return v


class BoxSpec(_Spec):
    """A box obstacle (a pillar, a table, a cabinet), standing on the floor."""

    center: Point = Field(description="x, y [m]")
    size: tuple[Length, Length] = Field(description="full length along x, y before yaw [m]")
    yaw: float = Field(0.0, description="rotation about z [rad]")
    height: float = Field(1.0, gt=0.0, le=5.0, description="[m]")

    @field_validator("size")
    @classmethod
    def _positive(cls, v: tuple[float, float]) -> tuple[float, float]:
        if min(v) <= 0:
            raise ValueError("both sizes must be > 0")
        return v


class DoorSpec(_Spec):
    """A door gap in a wall, with a visible frame (two posts and a lintel).

    The walls on both sides are listed in `map.walls`; the door adds its frame and describes
    the door zone that the metrics and the oracle use.
    """

    center: Point = Field(description="centre of the gap, x, y [m]")
    width: float = Field(gt=0.5, le=3.0, description="clear gap between the posts [m]")
    yaw: float = Field(0.0, description="direction of the wall through the door [rad]")
    zone_depth: float = Field(
        1.5, gt=0.0, le=5.0, description="door zone half-depth on each side of the wall [m]"
    )


class MapSpec(_Spec):
    walls: list[WallSpec] = Field(default_factory=list)
    boxes: list[BoxSpec] = Field(default_factory=list)
    doors: list[DoorSpec] = Field(default_factory=list)


class RobotSpec(_Spec):
    start: tuple[Coordinate, Coordinate, float] = Field(description="x [m], y [m], theta [rad]")
    goal: Point = Field(description="x, y [m]")
    goal_tolerance: float = Field(0.3, gt=0.0, le=2.0, description="[m]")


class TriggerSpec(_Spec):
    """When an event fires: at a time, or when the robot comes within a distance."""

    at_time: Range | None = Field(None, description="episode time [s]")
    robot_within: Range | None = Field(None, description="robot-pedestrian distance [m]")

    @model_validator(mode="after")
    def _exactly_one(self) -> TriggerSpec:
        if (self.at_time is None) == (self.robot_within is None):
            raise ValueError("give exactly one of 'at_time' or 'robot_within'")
        for name in ("at_time", "robot_within"):
            value = getattr(self, name)
            if value is not None:
                _check_range(value)
                if value[0] < 0:
                    raise ValueError(f"'{name}' must be >= 0")
        return self


class EventSpec(_Spec):
    """A scripted interruption of the walk: wait, stop and show the stop gesture, or stop and
    wave the robot through (the "proceed" gesture, Francis et al. 2023's intersection with a
    proceed gesture).

    After `duration` seconds the pedestrian resumes walking its waypoints (`duration: null`
    means never). Each event fires once.
    """

    action: Literal["wait", "gesture", "wave"] = Field(
        description="'wait', 'gesture' (stop, face the robot, hand up) or 'wave' (stop, face "
        "the robot, arm stretched sideways: go ahead)"
    )
    when: TriggerSpec
    duration: Range | None = Field((3.0, 3.0), description="[s]; null: until the end")

    @field_validator("duration")
    @classmethod
    def _positive(cls, v: tuple[float, float] | None) -> tuple[float, float] | None:
        if v is not None and (_check_range(v)[0] <= 0):
            raise ValueError("duration must be > 0")
        return v


def _check_speed(v: tuple[float, float]) -> tuple[float, float]:
    _check_range(v)
    if v[0] <= 0 or v[1] > 2.5:
        raise ValueError("walking speed must be in (0, 2.5] m/s")
    return v


def _check_nonnegative(v: tuple[float, float]) -> tuple[float, float]:
    if _check_range(v)[0] < 0:
        raise ValueError("must be >= 0")
    return v


class PedestrianSpec(_Spec):
    start: Point = Field(description="x, y [m]")
    waypoints: list[Point] = Field(min_length=1, description="visited in order [m]")
    speed: Range = Field((1.0, 1.2), description="preferred walking speed [m/s]")
    radius: float = Field(0.25, ge=0.15, le=0.5, description="body radius [m]")
    behavior: Literal["SocialForce", "ORCA"] = Field("SocialForce")
    start_delay: Range = Field((0.0, 0.0), description="stands still this long first [s]")
    loop: bool = Field(False, description="walk the waypoints forever")
    events: list[EventSpec] = Field(default_factory=list)

    @field_validator("speed")
    @classmethod
    def _speed(cls, v: tuple[float, float]) -> tuple[float, float]:
        return _check_speed(v)

    @field_validator("start_delay")
    @classmethod
    def _delay(cls, v: tuple[float, float]) -> tuple[float, float]:
        return _check_nonnegative(v)


class CrowdSpec(_Spec):
    """Randomised pedestrians added per seed (open-crowd scenes for demonstration data)."""

    count: tuple[int, int] = Field(description="number of pedestrians, [low, high] inclusive")
    area: tuple[Coordinate, Coordinate, Coordinate, Coordinate] = Field(
        description="xmin, ymin, xmax, ymax [m]"
    )
    speed: Range = Field((0.7, 1.3), description="[m/s]")
    waypoints: int = Field(4, ge=1, le=20, description="random waypoints per pedestrian, looped")
    min_separation: float = Field(
        1.0, ge=0.0, le=5.0, description="between starts and from the robot's start [m]"
    )
    behavior: Literal["SocialForce", "ORCA"] = Field("SocialForce")

    @model_validator(mode="after")
    def _valid(self) -> CrowdSpec:
        if not (0 <= self.count[0] <= self.count[1] <= 30):
            raise ValueError("count must satisfy 0 <= low <= high <= 30")
        if self.area[0] >= self.area[2] or self.area[1] >= self.area[3]:
            raise ValueError("area must have xmin < xmax and ymin < ymax")
        _check_range(self.speed)
        if self.speed[0] <= 0 or self.speed[1] > 2.5:
            raise ValueError("speed must be in (0, 2.5] m/s")
        return self


class StandingGroupSpec(_Spec):
    """People standing in conversation: an F-formation (Kendon 1990), `members` people evenly
    spaced on a circle of `radius` around the o-space centre, each facing the centre.

    Members stand still (no avoidance) for `duration`, then walk the `waypoints` of the centre
    with the formation's shape kept (each member's waypoints are the centre's plus its own
    offset from the centre); `duration: null` means they stand the whole episode.
    """

    kind: Literal["standing"]
    center: Point = Field(description="o-space centre x, y [m]")
    members: int = Field(2, ge=2, le=3, description="number of people")
    radius: float = Field(
        0.7,
        ge=0.3,
        le=1.5,
        description="member distance from the centre [m] (0.7: two "
        "people about 1.4 m apart, a conversation at Hall 1966's personal distance)",
    )
    yaw: Range = Field(
        (0.0, 0.0),
        description="direction from the centre to member 0 [rad]; the others "
        "follow counter-clockwise at 2 pi / members",
    )
    member_radius: float = Field(0.25, ge=0.15, le=0.5, description="body radius [m]")
    duration: Range | None = Field(
        None, description="stands this long [s]; null: the whole episode"
    )
    waypoints: list[Point] = Field(
        default_factory=list, description="the centre's waypoints after standing [m]"
    )
    speed: Range = Field((1.0, 1.2), description="walking speed after standing [m/s], one draw")
    behavior: Literal["SocialForce", "ORCA"] = Field("SocialForce")

    @field_validator("speed")
    @classmethod
    def _speed(cls, v: tuple[float, float]) -> tuple[float, float]:
        return _check_speed(v)

    @field_validator("yaw")
    @classmethod
    def _yaw(cls, v: tuple[float, float]) -> tuple[float, float]:
        return _check_range(v)

    @model_validator(mode="after")
    def _walk_after(self) -> StandingGroupSpec:
        if self.duration is not None:
            if _check_range(self.duration)[0] <= 0:
                raise ValueError("duration must be > 0")
            if not self.waypoints:
                raise ValueError("a group that stands for a 'duration' needs 'waypoints'")
        elif self.waypoints:
            raise ValueError("'waypoints' need a 'duration' (null: the group never walks)")
        return self


class WalkingGroupSpec(_Spec):
    """People walking abreast: `members` people side by side, `spacing` apart perpendicular to
    the walking direction, following the centre's `waypoints` at one speed.

    Each member walks the centre's waypoints shifted sideways by its slot (member 0 on the
    right of the walking direction); members do not repel each other (a group keeps its
    formation; the others and the robot are avoided as usual).
    """

    kind: Literal["walking"]
    start: Point = Field(description="the group centre's start x, y [m]")
    waypoints: list[Point] = Field(min_length=1, description="the centre's waypoints [m]")
    members: int = Field(2, ge=2, le=3, description="number of people")
    spacing: float = Field(
        0.75,
        ge=0.4,
        le=1.5,
        description="centre to centre between neighbours [m] (about "
        "0.75 m for pairs walking abreast at low density, Moussaid et al. 2010)",
    )
    speed: Range = Field((1.0, 1.2), description="the group's walking speed [m/s], one draw")
    start_delay: Range = Field((0.0, 0.0), description="stands still this long first [s]")
    member_radius: float = Field(0.25, ge=0.15, le=0.5, description="body radius [m]")
    behavior: Literal["SocialForce", "ORCA"] = Field("SocialForce")

    @field_validator("speed")
    @classmethod
    def _speed(cls, v: tuple[float, float]) -> tuple[float, float]:
        return _check_speed(v)

    @field_validator("start_delay")
    @classmethod
    def _delay(cls, v: tuple[float, float]) -> tuple[float, float]:
        return _check_nonnegative(v)


GroupSpec = Annotated[StandingGroupSpec | WalkingGroupSpec, Field(discriminator="kind")]


class RandomizationSpec(_Spec):
    robot_start_jitter: tuple[Length, Length, float] = Field(
        (0.0, 0.0, 0.0), description="uniform +- on x [m], y [m], theta [rad]"
    )
    robot_goal_jitter: tuple[Length, Length] = Field(
        (0.0, 0.0), description="uniform +- on the goal's x, y [m]"
    )
    pedestrian_start_jitter: tuple[Length, Length] = Field(
        (0.0, 0.0), description="uniform +- on each pedestrian's start x, y [m]"
    )

    @field_validator("robot_start_jitter", "robot_goal_jitter", "pedestrian_start_jitter")
    @classmethod
    def _nonneg(cls, v: tuple[float, ...]) -> tuple[float, ...]:
        if min(v) < 0:
            raise ValueError("jitter half-widths must be >= 0")
        return v


class Scenario(_Spec):
    name: str = Field(min_length=1)
    title: str = Field("", description="a label for tables and plots; empty: the name")
    description: str = ""
    suite: Suite = Field(
        "other", description="the suite the scene belongs to: paper, francis or other"
    )
    expected: Expected = Field(
        description="the social behaviour the protocol expects (read by the judge)"
    )
    timeout: float = Field(gt=0.0, le=3600.0, description="episode time limit [s]")
    map: MapSpec = Field(default_factory=MapSpec)
    robot: RobotSpec
    pedestrians: list[PedestrianSpec] = Field(default_factory=list)
    groups: list[GroupSpec] = Field(
        default_factory=list,
        description="people standing or walking together (ids after "
        "the listed pedestrians, before the crowd)",
    )
    crowd: CrowdSpec | None = None
    randomization: RandomizationSpec = Field(default_factory=RandomizationSpec)


# -- loading -------------------------------------------------------------------------------


def scenario_names() -> list[str]:
    """Names of the packaged scenarios."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def parse_scenario(data: Any, source: str = "<scenario>") -> Scenario:
    """Validate a mapping as a scenario; ValueError names `source`, the field and the rule
    (and, for a group that cannot stand where it is put, the group and what it hits)."""
    scenario = validate_model(Scenario, data, source)
    for i in range(len(scenario.pedestrians)):
        problem = pedestrian_problem(scenario, i)
        if problem is not None:
            raise InputError(f"{source}: field 'pedestrians.{i}.start': {problem}")
    for i, group in enumerate(scenario.groups):
        problem = group_problem(scenario.map, group)
        if problem is not None:
            raise InputError(f"{source}: field 'groups.{i}': {problem}")
    return scenario


def pedestrian_problem(scenario: Scenario, index: int) -> str | None:
    """Why the listed pedestrian `index` cannot start where the scenario puts it (its body in
    a wall or a box, or on an earlier pedestrian), or None. On the robot is allowed: the
    episode is then a collision at its first tick."""
    spec = scenario.pedestrians[index]
    start = np.asarray(spec.start, dtype=float)
    walls = [(w.segment, w.thickness) for w in scenario.map.walls]
    boxes = [(b.center, b.size, b.yaw) for b in scenario.map.boxes]
    problem = placement_problem(start[None, :], spec.radius, walls, boxes, bounds=False)
    if problem is not None:
        return problem.replace("member 0", "the pedestrian", 1)
    for k, other in enumerate(scenario.pedestrians[:index]):
        gap = float(np.hypot(*(start - other.start)))
        if gap < spec.radius + other.radius:
            return (
                f"the pedestrian overlaps pedestrians.{k} at the start: centres {gap:.2f} m "
                f"apart, bodies need >= {spec.radius + other.radius:.2f} m"
            )
    return None


def group_formations(group: StandingGroupSpec | WalkingGroupSpec) -> list[np.ndarray]:
    """Every formation (n, 2) the group takes on its nominal path (no jitter): a standing
    group at its yaw range's ends and middle, and where it walks after standing; a walking
    group at its start and at each waypoint."""
    if isinstance(group, WalkingGroupSpec):
        paths = abreast_paths(group.start, group.waypoints, group.members, group.spacing)
        return [paths[:, j] for j in range(paths.shape[1])]
    formations = []
    for yaw in (group.yaw[0], sum(group.yaw) / 2, group.yaw[1]):
        offsets = circle_offsets(group.members, group.radius, yaw)
        for center in (group.center, *group.waypoints):
            formations.append(np.asarray(center) + offsets)
    return formations


def group_problem(map_: MapSpec, group: StandingGroupSpec | WalkingGroupSpec) -> str | None:
    """Why the group cannot stand where the scenario puts it, or None."""
    walls = [(w.segment, w.thickness) for w in map_.walls]
    boxes = [(b.center, b.size, b.yaw) for b in map_.boxes]
    for points in group_formations(group):
        problem = placement_problem(points, group.member_radius, walls, boxes)
        if problem is not None:
            return problem
    return None


def suite_scenarios(suite: str) -> list[str]:
    """The packaged scenarios of a bench suite (`BENCH_SUITES`), sorted by name; "all" is the
    paper's then Francis et al.'s. ValueError for an unknown suite."""
    if suite not in BENCH_SUITES:
        raise ValueError(f"unknown suite {suite!r}; allowed are {', '.join(BENCH_SUITES)}")
    wanted = ("paper", "francis") if suite == "all" else (suite,)
    by_suite: dict[str, list[str]] = {s: [] for s in SUITES}
    for name in scenario_names():
        by_suite[load_scenario(name).suite].append(name)
    return [name for s in wanted for name in by_suite[s]]


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a packaged scenario by name (see `scenario_names()`) or a YAML file by path."""
    path = Path(name_or_path)
    if not path.suffix and not path.exists():
        candidate = SCENARIO_DIR / f"{name_or_path}.yaml"
        if not candidate.exists():
            raise ValueError(
                f"unknown scenario {str(name_or_path)!r}: give a path to a YAML file or one of "
                f"{scenario_names()}"
            )
        path = candidate
    if not path.is_file():
        raise ValueError(f"{path}: scenario file not found")
    return parse_scenario(load_yaml(path, "scenario file"), source=str(path))
