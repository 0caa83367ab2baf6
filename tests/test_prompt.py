"""The paper's prompt (Fig. 3): live ego state, rule sets, answer format."""

from __future__ import annotations

import pytest

from vlm_social_nav.social.prompt import (
    PromptConfig,
    build_prompt,
    heading_word,
    load_rules,
    rule_set_names,
)

ANSWER_FORMAT = (
    "Answer Format:\n"
    "Move DIRECTION with SPEED\n"
    "- options for DIRECTION: left, straight, right\n"
    "- options for SPEED: slow down, speed up, constant, stop"
)


def test_prompt_has_the_papers_sections_and_answer_format():
    prompt = build_prompt(0.28, 0.0)
    assert prompt.startswith("Task:\nHow will you navigate concerning the person in your view?")
    assert "Ego state:\n- heading direction: straight\n- linear velocity: 0.28\n" in prompt
    assert "\nRemember:\n- Move to the right when passing by a person.\n" in prompt
    assert prompt.endswith(ANSWER_FORMAT)


@pytest.mark.parametrize(
    "w, word",
    [
        (0.5, "left"),
        (0.06, "left"),
        (0.05, "straight"),
        (0.0, "straight"),
        (-0.04, "straight"),
        (-0.3, "right"),
    ],
)
def test_heading_word_from_angular_velocity(w, word):
    assert heading_word(w, 0.05) == word
    assert f"- heading direction: {word}\n" in build_prompt(0.3, w)


def test_ego_state_is_live_not_frozen():
    config = PromptConfig()
    first = build_prompt(0.10, 0.4, config)
    second = build_prompt(0.45, -0.4, config)
    assert "- linear velocity: 0.10" in first and "- heading direction: left" in first
    assert "- linear velocity: 0.45" in second and "- heading direction: right" in second


def test_threshold_is_a_config_field():
    assert "heading direction: straight" in build_prompt(
        0.3, 0.2, PromptConfig(heading_threshold=0.25)
    )
    assert "heading direction: left" in build_prompt(0.3, 0.2, PromptConfig(heading_threshold=0.1))


def test_bundled_rule_sets_are_mirrors():
    assert {"right-hand", "left-hand"} <= set(rule_set_names())
    right, left = load_rules("right-hand"), load_rules("left-hand")
    assert len(right) == len(left) >= 5
    assert "Move to the right when passing by a person." in right
    assert "Move to the left when passing by a person." in left
    assert "Pass on the left when overtaking a person." in right
    assert "Pass on the right when overtaking a person." in left
    for rules in (right, left):
        text = " ".join(rules).lower()
        assert "obstruct" in text and "perpendicular" in text and "doorway" in text
    prompt = build_prompt(0.3, 0.0, PromptConfig(rules="left-hand"))
    assert "Move to the left when passing by a person." in prompt


def test_user_rule_file_replaces_or_extends(tmp_path):
    replace = tmp_path / "mine.yaml"
    replace.write_text("rules:\n  - Keep one metre from people.\n")
    prompt = build_prompt(0.3, 0.0, PromptConfig(rules=str(replace)))
    assert "- Keep one metre from people.\n\nAnswer Format:" in prompt
    assert "passing by a person" not in prompt

    extend = tmp_path / "more.yaml"
    extend.write_text("extends: left-hand\nrules:\n  - Yield to wheelchairs.\n")
    lines = PromptConfig(rules=str(extend), extra_rules=["Never enter lifts."]).rule_lines()
    assert lines[: len(load_rules("left-hand"))] == tuple(load_rules("left-hand"))
    assert lines[-2:] == ("Yield to wheelchairs.", "Never enter lifts.")


def test_bad_rules_are_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="neither a bundled rule set"):
        PromptConfig(rules="middle-hand")
    bad = tmp_path / "bad.yaml"
    bad.write_text("rules: not-a-list\n")
    with pytest.raises(ValueError, match=r"bad\.yaml.*'rules'"):
        PromptConfig(rules=str(bad))
    loop = tmp_path / "loop.yaml"
    loop.write_text(f"extends: {loop}\nrules: [a]\n")
    with pytest.raises(ValueError, match="cycle"):
        PromptConfig(rules=str(loop))
