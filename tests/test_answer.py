"""parse_answer: a table of realistic answers and a fuzz: never raises, None when unclear."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vlm_social_nav.social.answer import parse_answer, parse_text
from vlm_social_nav.types import DIRECTIONS, SPEEDS, Behavior

CASES = [
    ("Move right with slow down", ("right", "slow down")),
    ("move LEFT with SPEED UP.", ("left", "speed up")),
    ("**Move straight with constant**", ("straight", "constant")),
    ("`Move right with stop`", ("right", "stop")),
    ("## Answer\nMove to the right with slow down.", ("right", "slow down")),
    (
        "The person is walking towards the camera along a sidewalk. It is customary to keep to "
        "the right. Answer: Move right with slow down",
        ("right", "slow down"),
    ),
    ("A person approaches on your left. Move right with constant.", ("right", "constant")),
    ("Move to the right slowly.", ("right", "slow down")),
    ("I would move to the right and slow down, yielding the right of way.", ("right", "slow down")),
    ("Move left with maintain", ("left", "constant")),
    ("Move straight with same", ("straight", "constant")),
    ("Move right with keep", ("right", "constant")),
    ("Keep straight and maintain your current speed.", ("straight", "constant")),
    ("Halt.", ("straight", "stop")),
    ("Stop and wait.", ("straight", "stop")),
    ("Wait for the person to pass through the door.", ("straight", "stop")),
    ("Move forward with constant", ("straight", "constant")),
    ("Go straight ahead, keep going.", ("straight", "constant")),
    ("Don't stop; move left with speed up", ("left", "speed up")),
    ("Veer left and accelerate", ("left", "speed up")),
    ("Move right with decelerate", ("right", "slow down")),
    ("Move right with slow-down", ("right", "slow down")),
    ("Move right with slow down. I repeat: move right with slow down!", ("right", "slow down")),
    ("MOVE RIGHT WITH SLOW DOWN", ("right", "slow down")),
    ("Move \u2019right\u2019 with \u201cslow down\u201d", ("right", "slow down")),
]

NONE_CASES = [
    "",
    "   ",
    "I'm sorry, I can't help with that.",
    "The image shows a hallway with a door.",
    "Move DIRECTION with SPEED",
    "options for DIRECTION: left, straight, right",
    "- options for SPEED: slow down, speed up, constant, stop",
    "Move left with stop. Move right with speed up.",
    "Move right.",  # a direction without a speed
    "Slow down.",  # a speed without a direction
    "Turn left or right, slowly or quickly",
    "Move left with slow down or speed up",
    "All right, the path is clear.",
]


@pytest.mark.parametrize("text, expected", CASES)
def test_realistic_answers(text, expected):
    assert parse_answer(text) == Behavior(*expected)


@pytest.mark.parametrize("text", NONE_CASES)
def test_no_single_answer_gives_none(text):
    assert parse_answer(text) is None


@pytest.mark.parametrize("value", [None, 3, b"Move right with stop", ["Move right with stop"]])
def test_non_strings_give_none(value):
    assert parse_answer(value) is None


def test_every_canonical_answer_round_trips():
    for d in DIRECTIONS:
        for s in SPEEDS:
            assert parse_answer(Behavior(d, s).as_text()) == Behavior(d, s)


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=400))
def test_fuzz_never_raises(text):
    # parse_text has no safety net, so a parser bug fails here (parse_answer would hide it)
    result = parse_text(text)
    assert result is None or isinstance(result, Behavior)
    assert parse_answer(text) == result
    if result is not None:  # what was found is a behaviour the text names: it round-trips
        assert parse_text(result.as_text()) == result


@settings(max_examples=200, deadline=None)
@given(
    st.sampled_from(DIRECTIONS),
    st.sampled_from(SPEEDS),
    st.text(alphabet="abcdefghijklmnopqrstuvwxyz .,", max_size=40).filter(
        lambda s: parse_answer(s) is None and "move" not in s
    ),
    st.sampled_from(["", "**", "`", "> "]),
)
def test_answer_survives_prose_and_markdown_around_it(direction, speed, prose, mark):
    """The answer format inside unrelated text is still found."""
    text = f"{prose}\n{mark}{Behavior(direction, speed).as_text()}{mark[::-1]}."
    assert parse_answer(text) == Behavior(direction, speed)
