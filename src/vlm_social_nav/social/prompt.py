"""The paper's prompt (Fig. 3): task, live ego state, "Remember" rules, answer format.

The ego state is filled at every query from the robot's current velocity (the public port froze
it at start-up). Rule sets are YAML files: the bundled ones are named (`right-hand`, the
default, and `left-hand`, its mirror, in `social/rules/`); a user file is given by path:

    extends: right-hand      # optional: start from this rule set and append `rules`
    rules:                   # without `extends` these rules replace the bundled ones
      - Keep at least one metre from people.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, model_validator

from vlm_social_nav.io import load_yaml
from vlm_social_nav.types import DIRECTIONS, SPEEDS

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


class PromptConfig(BaseModel):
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


def build_prompt(
    v: float, w: float, config: PromptConfig | None = None, rules: Sequence[str] | None = None
) -> str:
    """The prompt for the robot's current linear velocity `v` [m/s] and angular velocity `w`
    [rad/s] (paper, Fig. 3). `rules` overrides the config's rule lines."""
    config = config or PromptConfig()
    lines = config.rule_lines() if rules is None else tuple(rules)
    return "\n".join(
        [
            "Task:",
            config.task,
            "",
            "Ego state:",
            f"- heading direction: {heading_word(w, config.heading_threshold)}",
            f"- linear velocity: {v:.{config.velocity_decimals}f}",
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
