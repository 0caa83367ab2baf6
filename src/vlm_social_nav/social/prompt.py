"""The paper's prompt (Fig. 3): task, live ego state, "Remember" rules, answer format.

The ego state is filled at every query from the robot's current velocity (the public port froze
it at start-up). Beyond the paper, a "People around you" section lists the tracked people in
the robot's frame, in words ("1.8 m ahead, slightly left, walking toward you"), nearest first,
so the VLM knows how many there are and where, also those outside the camera's view
(`PromptConfig.describe_people`; off gives the paper's prompt exactly).

Rule sets are YAML files: the bundled ones are named (`right-hand`, the
default, and `left-hand`, its mirror, in `social/rules/`); a user file is given by path:

    extends: right-hand      # optional: start from this rule set and append `rules`
    rules:                   # without `extends` these rules replace the bundled ones
      - Keep at least one metre from people.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from pydantic import ConfigDict, Field, PrivateAttr, model_validator

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.io import load_yaml
from vlm_social_nav.types import DIRECTIONS, SPEEDS, RobotState, TrackedPerson

RULES_DIR = Path(__file__).with_name("rules")
PAPER_TASK = (
    "How will you navigate concerning the person in your view? "
    "You will need to follow general walking etiquette."
)


def rule_set_names() -> list[str]:
    """The bundled rule sets, by name."""
    return sorted(p.stem for p in RULES_DIR.glob("*.yaml"))


def _read_rule_file(path: Path) -> dict:
    data = load_yaml(path, "rule file")
    if not isinstance(data, dict):
        raise ValueError(f"rule file {str(path)!r}: expected a mapping with a 'rules' list")
    rules = data.get("rules")
    if not (
        isinstance(rules, list) and rules and all(isinstance(r, str) and r.strip() for r in rules)
    ):
        raise ValueError(
            f"rule file {str(path)!r}: field 'rules' must be a non-empty list of non-empty strings"
        )
    return data


def load_rules(rules: str, _seen: tuple[str, ...] = ()) -> list[str]:
    """The rule lines of a bundled rule set (by name) or of a YAML file (by path)."""
    if rules in rule_set_names():
        path = RULES_DIR / f"{rules}.yaml"
    else:
        path = Path(rules).expanduser()
        if not path.is_file():
            raise ValueError(
                f"rules {rules!r} is neither a bundled rule set {rule_set_names()} "
                "nor an existing YAML file"
            )
    if str(path.resolve()) in _seen:
        raise ValueError(f"rule file {str(path)!r}: 'extends' forms a cycle")
    data = _read_rule_file(path)
    lines = [r.strip() for r in data["rules"]]
    base = data.get("extends")
    if base is None:
        return lines
    if not isinstance(base, str):
        raise ValueError(f"rule file {str(path)!r}: field 'extends' must be a rule-set name")
    return load_rules(base, (*_seen, str(path.resolve()))) + lines


class PromptConfig(FiniteModel):
    """What goes into the prompt besides the live ego state."""

    model_config = ConfigDict(extra="forbid")

    rules: str = Field(
        "right-hand",
        description="walking etiquette: a bundled rule set name ('right-hand', 'left-hand') "
        "or the path of a YAML rule file",
    )
    extra_rules: list[str] = Field(
        default_factory=list, description="rule lines appended after the rule set's"
    )
    task: str = Field(PAPER_TASK, description="the Task paragraph (paper, Fig. 3)")
    heading_threshold: float = Field(
        0.05,
        ge=0.0,
        description="|w| [rad/s] at or below which the heading word is 'straight'; above it "
        "w > 0 is 'left', w < 0 is 'right'",
    )
    velocity_decimals: int = Field(2, ge=0, le=6, description="decimals of the linear velocity")
    describe_people: bool = Field(
        True,
        description="add the 'People around you' section (tracked people in words, beyond the "
        "paper); False: the paper's prompt exactly",
    )
    people_range: float = Field(
        8.0, gt=0, description="people farther than this are not described [m]"
    )
    max_people: int = Field(6, ge=1, le=50, description="at most this many people, nearest first")
    standing_speed: float = Field(
        0.2, ge=0, description="a person slower than this is 'standing' [m/s]"
    )
    _rule_lines: tuple[str, ...] = PrivateAttr(default=())

    @model_validator(mode="after")
    def _load(self) -> PromptConfig:
        self._rule_lines = (*load_rules(self.rules), *(r.strip() for r in self.extra_rules))
        return self

    def rule_lines(self) -> tuple[str, ...]:
        """The "Remember" lines, read once when the config is made."""
        return self._rule_lines


def heading_word(w: float, threshold: float) -> str:
    """The paper's heading categories: positive w 'left', near zero 'straight', negative 'right'."""
    if abs(w) <= threshold:
        return "straight"
    return "left" if w > 0 else "right"


# Bearing sectors [deg, upper bound of |bearing|] and their words, left / right of the robot.
_SECTORS = (
    (15.0, "ahead", "ahead"),
    (60.0, "ahead, slightly left", "ahead, slightly right"),
    (120.0, "to your left", "to your right"),
    (165.0, "behind you, on the left", "behind you, on the right"),
    (180.0, "behind you", "behind you"),
)


def bearing_words(x: float, y: float) -> str:
    """Where a robot-frame point (x forward, y left) lies, in words ("ahead, slightly left")."""
    bearing = math.degrees(math.atan2(y, x))
    for limit, left, right in _SECTORS:
        if abs(bearing) <= limit:
            return left if bearing >= 0 else right
    return "behind you"


def motion_words(x: float, y: float, vx: float, vy: float, standing_speed: float) -> str:
    """How a person at robot-frame (x, y) with robot-frame velocity (vx, vy) moves, in words.

    Mostly along the line to the robot: toward / away from you; mostly across it: crossing.
    """
    if math.hypot(vx, vy) < standing_speed:
        return "standing"
    distance = math.hypot(x, y)
    ux, uy = (x / distance, y / distance) if distance > 0 else (1.0, 0.0)
    radial = vx * ux + vy * uy  # > 0: moving away from the robot
    lateral = -vx * uy + vy * ux  # > 0: moving counter-clockwise around the robot
    if abs(radial) >= abs(lateral):
        return "walking away from you" if radial > 0 else "walking toward you"
    # seen from the robot, counter-clockwise motion of a person ahead goes right to left
    leftward = lateral > 0 if x >= 0 else lateral < 0
    return (
        "crossing from your right to your left"
        if leftward
        else ("crossing from your left to your right")
    )


def describe_people(
    people: Sequence[TrackedPerson], state: RobotState, config: PromptConfig | None = None
) -> list[str]:
    """The prompt's lines about the tracked people (world frame) seen from the robot at `state`:
    a count, then one line per person within `people_range`, nearest first."""
    config = config or PromptConfig()
    if not people:
        return ["- no people tracked"]
    near = []
    for p in people:
        x, y, vx, vy = p.seen_from(state)
        distance = math.hypot(x, y)
        if distance <= config.people_range:
            near.append((distance, x, y, vx, vy))
    if not near:
        return ["- no people tracked"]
    near.sort()
    count = len(near)
    lines = [f"- {count} {'person' if count == 1 else 'people'}"]
    for distance, x, y, vx, vy in near[: config.max_people]:
        where = bearing_words(x, y)
        how = motion_words(x, y, vx, vy, config.standing_speed)
        lines.append(f"- {distance:.1f} m {where}, {how}")
    return lines


def build_prompt(
    v: float,
    w: float,
    config: PromptConfig | None = None,
    rules: Sequence[str] | None = None,
    people: Sequence[str] | None = None,
) -> str:
    """The prompt for the robot's current linear velocity `v` [m/s] and angular velocity `w`
    [rad/s] (paper, Fig. 3). `rules` overrides the config's rule lines; `people` are the lines
    of `describe_people` (None, or `describe_people` off: no people section)."""
    config = config or PromptConfig()
    lines = config.rule_lines() if rules is None else tuple(rules)
    people_section: list[str] = []
    if people is not None and config.describe_people:
        people_section = ["", "People around you:", *people]
    return "\n".join(
        [
            "Task:",
            config.task,
            "",
            "Ego state:",
            f"- heading direction: {heading_word(w, config.heading_threshold)}",
            f"- linear velocity: {v:.{config.velocity_decimals}f}",
            *people_section,
            "",
            "Remember:",
            *(f"- {line}" for line in lines),
            "",
            "Answer Format:",
            "Move DIRECTION with SPEED",
            f"- options for DIRECTION: {', '.join(DIRECTIONS)}",
            f"- options for SPEED: {', '.join(SPEEDS)}",
        ]
    )
