"""Parse a VLM's answer "Move DIRECTION with SPEED" (paper, Fig. 3) into a `Behavior`.

`parse_answer(text)` never raises and returns None unless the text names exactly one
behaviour. It works in two passes on a normalised copy of the text (lower case, markdown and
punctuation removed, apostrophes dropped so "don't" reads "dont"):

1. The answer format itself: "move [to the] DIRECTION [side] with SPEED" where SPEED may be
   any speed synonym below or the bare words "maintain", "keep", "same". When the text holds
   one or more such phrases they decide alone (prose around them is ignored); two different
   ones give None.
2. Otherwise a scan of the whole text with the synonym table below. Exactly one direction and
   exactly one speed must be named; a lone "stop" (or "halt", "wait") means
   `Behavior("straight", "stop")`, since stopping needs no direction. A direction without a
   speed, a speed without a direction (other than stop), or two different directions or
   speeds give None. Words after a negation ("do not stop", "dont slow down") are ignored.

Synonym table (regular expressions on the normalised text):
"""

from __future__ import annotations

import re

from vlm_social_nav.types import Behavior, Direction, Speed

MAX_TEXT_CHARS = 20_000  # longer answers are cut: no real VLM answer is this long

DIRECTION_SYNONYMS: dict[Direction, tuple[str, ...]] = {
    "left": (r"\bleft(?:wards?)?\b",),
    # "right of way", "right away", "right now", "all right" are not directions.
    "right": (r"(?<!all )\bright(?:wards?)?\b(?!\s+(?:of\s+way|away|now|there|here))",),
    "straight": (
        r"\bstraight\b",
        r"\b(?:go|move|continue|drive|head|proceed)(?:s|ing)?\s+(?:straight\s+)?(?:forwards?|ahead)\b",
    ),
}

SPEED_SYNONYMS: dict[Speed, tuple[str, ...]] = {
    "slow down": (
        r"\bslow(?:s|ly|er|ing|ed)?\b",
        r"\bdecelerat\w*",
        r"\b(?:reduce|lower|decrease)\w*\s+(?:the\s+|your\s+|its\s+|my\s+)?(?:speed|velocity|pace)\b",
    ),
    "speed up": (
        r"\bspeed(?:s|ing)?\s+up\b",
        r"\bfaster\b",
        r"\baccelerat\w*",
        r"\b(?:increase|raise)\w*\s+(?:the\s+|your\s+|its\s+|my\s+)?(?:speed|velocity|pace)\b",
    ),
    "constant": (
        r"\bconstant\b",
        r"\bsteady\b",
        r"\bunchanged\b",
        r"\b(?:same|current|present)\s+(?:speed|pace|velocity)\b",
        r"\b(?:maintain|keep)(?:s|ing)?\s+(?:the\s+|your\s+|a\s+|my\s+|its\s+)?"
        r"(?:current\s+|same\s+|present\s+)?(?:speed|pace|velocity)\b",
        r"\bkeep(?:s|ing)?\s+(?:going|moving)\b",
        r"\bwith\s+(?:maintain|keep|same)\b",
    ),
    "stop": (
        r"\bstop(?:s|ped|ping)?\b",
        r"\bhalt\w*",
        r"\bwait\w*",
        r"\bstand(?:ing)?\s+still\b",
        r"\bstay(?:ing)?\s+(?:still|put)\b",
    ),
}

# The bare words that mean "constant" inside the SPEED slot of the answer format only.
SLOT_CONSTANT_WORDS = ("maintain", "keep", "same")

_DIRECTION_WORD = r"(left|straight|right|forwards?|ahead)"
_FORMAT = re.compile(
    r"\bmove\s+(?:to\s+(?:the|your)\s+)?" + _DIRECTION_WORD + r"\b(?:\s+side)?"
    r"\s+(?:with|and|while|at)\s+((?:(?!move\b)[a-z]+\s*){1,6})"
)
_NEGATION_BEFORE = re.compile(r"\b(?:not|dont|never|no|without)\s+(?:to\s+)?$")
_COMPILED_DIRECTIONS = {k: [re.compile(p) for p in v] for k, v in DIRECTION_SYNONYMS.items()}
_COMPILED_SPEEDS = {k: [re.compile(p) for p in v] for k, v in SPEED_SYNONYMS.items()}

__doc__ += "\n".join(
    [f"- direction {k!r}: {', '.join(v)}" for k, v in DIRECTION_SYNONYMS.items()]
    + [f"- speed {k!r}: {', '.join(v)}" for k, v in SPEED_SYNONYMS.items()]
    + [f"- speed 'constant' in the answer format's SPEED slot: {', '.join(SLOT_CONSTANT_WORDS)}"]
)


def normalise(text: str) -> str:
    """Lower case, apostrophes dropped, everything but letters and digits turned into spaces."""
    text = text[:MAX_TEXT_CHARS].lower().replace("\u2019", "'").replace("'", "")
    return " ".join(re.sub(r"[^a-z0-9]+", " ", text).split())


def _found(text: str, table: dict[str, list[re.Pattern[str]]]) -> set[str]:
    """The keys of `table` whose patterns occur in `text`, ignoring negated occurrences."""
    found = set()
    for key, patterns in table.items():
        for pattern in patterns:
            for match in pattern.finditer(text):
                before = text[max(0, match.start() - 24) : match.start()]
                if not _NEGATION_BEFORE.search(before):
                    found.add(key)
    return found


def _slot_speed(slot: str) -> Speed | None:
    """The one speed named in the SPEED slot of the answer format, or None."""
    speeds = _found(slot, _COMPILED_SPEEDS)
    first_word = slot.split()[0] if slot.split() else ""
    if first_word in SLOT_CONSTANT_WORDS:
        speeds.add("constant")
    return speeds.pop() if len(speeds) == 1 else None  # type: ignore[return-value]


def _format_answers(text: str) -> set[Behavior]:
    answers = set()
    for match in _FORMAT.finditer(text):
        word, slot = match.group(1), match.group(2)
        direction = "straight" if word.startswith(("forward", "ahead")) else word
        speed = _slot_speed(slot)
        if speed is not None:
            answers.add(Behavior(direction, speed))  # type: ignore[arg-type]
    return answers


def _scan_answer(text: str) -> Behavior | None:
    directions = _found(text, _COMPILED_DIRECTIONS)
    speeds = _found(text, _COMPILED_SPEEDS)
    if len(speeds) != 1 or len(directions) > 1:
        return None
    speed = speeds.pop()
    if not directions:
        return Behavior("straight", "stop") if speed == "stop" else None
    return Behavior(directions.pop(), speed)  # type: ignore[arg-type]


def parse_text(text: str) -> Behavior | None:
    """`parse_answer` without its safety net: a parser bug raises here (the fuzz test's
    target)."""
    clean = normalise(text)
    answers = _format_answers(clean)
    if answers:
        return answers.pop() if len(answers) == 1 else None
    return _scan_answer(clean)


def parse_answer(text: object) -> Behavior | None:
    """The behaviour a VLM answer names, or None for none or several. Never raises."""
    try:
        return parse_text(text) if isinstance(text, str) else None
    except Exception:  # a parser bug must never reach the control loop
        return None
