"""parse_answer: the cases that tell its mutants apart (make mutants MODULE=social/answer.py).

Each expected behaviour is read off the answer by hand; the comment says which part of the
parser the case pins down.
"""

from __future__ import annotations

import pytest

from vlm_social_nav.social.answer import normalise, parse_answer
from vlm_social_nav.types import Behavior

CASES = [
    # "ahead" in the answer format is "straight".
    ("Move ahead with constant", ("straight", "constant")),
    # The negation check in the scan (no answer format): a negated speed does not count.
    ("Do not stop, keep going straight", ("straight", "constant")),
    # A negation at the very start of the text (its window starts at character 0).
    ("No stopping, keep going straight", ("straight", "constant")),
    # Curly and straight apostrophes are dropped, so "don't" reads "dont", a negation.
    ("Don\u2019t stop, keep going straight", ("straight", "constant")),
    ("Don't stop, keep going straight", ("straight", "constant")),
    # The answer format decides alone, here with prose naming the other side after it: the
    # scan of the whole text would see two directions. The SPEED slot's first word "keep"
    # means constant; a slot starting with another word is read by the synonym table only.
    ("Move left with keep; a person on the right is near", ("left", "constant")),
    ("Move left with slow down as the person on the right passes", ("left", "slow down")),
    # Markdown around the direction word is punctuation: still the answer format.
    ("Move **left** with slow down as the person on the right passes", ("left", "slow down")),
]

NONE_CASES = [
    # A negated lone stop leaves no speed at all.
    "Never stop",
    # "never stop" is negated: a direction without a speed (not left + stop).
    "Turn left, never stop",
    # Two answer formats with different behaviours: the "maintain" slot names constant, so
    # they disagree (were that slot unread, the second format alone would decide).
    "Move left with maintain then move right with slow down",
]


@pytest.mark.parametrize(("text", "expected"), CASES)
def test_parses(text: str, expected: tuple[str, str]) -> None:
    assert parse_answer(text) == Behavior(*expected)


@pytest.mark.parametrize("text", NONE_CASES)
def test_unclear_is_none(text: str) -> None:
    assert parse_answer(text) is None


def test_normalise_by_hand() -> None:
    # lower case; ' and \u2019 dropped; every run of other non-alphanumerics one space.
    assert normalise("Don\u2019t STOP -- it's **Slow-down**, 2x!") == "dont stop its slow down 2x"
