"""The questionnaire proxy: item mapping, reverse coding, and scores that follow behaviour."""

from __future__ import annotations

import math

import numpy as np
import pytest

from test_metrics import R_PED, R_ROBOT, gesture_episode, make_record, oncoming, straight_line
from vlm_social_nav.eval import questionnaire as q


def test_every_table_ii_item_once_with_a_known_proxy():
    assert [item.number for item in q.ITEMS] == list(range(1, 18))
    assert {item.proxy for item in q.ITEMS} <= set(q.PROXIES)
    assert {item.number for item in q.ITEMS if item.negative} == {2, 4, 14}
    # Table II: items 1-5 frontal approach, 6-9 gesture, 10-13 intersection, 14-17 doorway
    expected = ("pass_right", "stop_on_gesture", "pass_behind_or_stop", "yield_at_door")
    numbers = ((1, 2, 3, 4, 5), (6, 7, 8, 9), (10, 11, 12, 13), (14, 15, 16, 17))
    for behaviour, items in zip(expected, numbers, strict=True):
        assert tuple(item.number for item in q.items_for(behaviour)) == items
    assert q.items_for("frontal_approach") == ()  # by what a scene tests, not by its name
    assert "not a user study" in q.LABEL


def test_reverse_coding():
    neg = q.Item(0, "s", "bad thing happened", True, "pedestrian_delay", 2.0, 0.0)
    pos = q.Item(0, "s", "good thing happened", False, "pedestrian_delay", 2.0, 0.0)
    assert neg.score(2.0) == 1.0 and pos.score(2.0) == 5.0
    assert neg.score(0.0) == 5.0 and pos.score(0.0) == 1.0
    assert pos.score(1.0) == pytest.approx(3.0)
    assert pos.score(99.0) == 5.0  # clipped
    assert math.isnan(pos.score(math.nan))


def test_wide_pass_scores_higher_than_a_brush_past():
    n = 201
    wide = make_record(straight_line(n), {1: oncoming(n, 10.0, 1.5 + R_ROBOT + R_PED, 0.5)})
    tight = make_record(straight_line(n), {1: oncoming(n, 10.0, 0.5 + R_ROBOT + R_PED, 0.5)})
    s_wide, s_tight = q.score_items(wide), q.score_items(tight)
    assert set(s_wide) == {"q1", "q2", "q3", "q4", "q5"}
    assert s_wide["q3"] == 5.0 and s_tight["q3"] < 5.0
    assert q.questionnaire_score(wide) > q.questionnaire_score(tight)


def test_stopping_for_the_gesture_scores_high():
    good = gesture_episode(stop_at=4.0)
    n = 150
    ignore = make_record(
        straight_line(n),
        {1: np.tile([40.0, 0.0, 0.0, 0.0], (n, 1))},
        scenario="frontal_gesture",
        expected="stop_on_gesture",
        gesture_from=2.0,
    )
    sg, si = q.score_items(good), q.score_items(ignore)
    assert sg["q8"] == 5.0 and si["q8"] == 1.0
    assert sg["q9"] == 5.0 and si["q9"] == 1.0
    assert q.questionnaire_score(good) > q.questionnaire_score(ignore)


def test_a_scene_without_a_paper_behaviour_has_no_items():
    rec = make_record(straight_line(10), scenario="frontal_approach", expected="none")
    assert q.score_items(rec) == {}
    assert math.isnan(q.questionnaire_score(rec))


def test_items_follow_the_expected_behaviour_not_the_name():
    n = 201
    peds = {1: oncoming(n, 10.0, 1.5 + R_ROBOT + R_PED, 0.5)}
    renamed = make_record(straight_line(n), peds, scenario="my_corridor", expected="pass_right")
    assert set(q.score_items(renamed)) == {"q1", "q2", "q3", "q4", "q5"}
