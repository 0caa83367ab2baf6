"""linked_pairs' type for fewer than two people and the points of a standing group's wall:
the cases that tell the mutants of planner/groups.py apart (make mutants
MODULE=planner/groups.py). Expected values by hand."""

from __future__ import annotations

import numpy as np

from vlm_social_nav.planner.groups import Group, GroupConfig, linked_pairs, standing_group_walls
from vlm_social_nav.types import TrackedPerson


def test_no_pair_is_an_empty_bool_table() -> None:
    one = linked_pairs([TrackedPerson(1, 0.0, 0.0, 0.0, 0.0)], GroupConfig())
    assert one.dtype == bool and one.shape == (1, 1) and not one.any()
    assert linked_pairs([], GroupConfig()).dtype == bool


def test_a_wall_from_body_to_body_at_the_spacing() -> None:
    pair = Group(members=(0, 1), ids=(1, 2), walking=False, edges=((0, 1),))
    # 0.25 m apart at 0.125 m spacing: ceil(2) + 1 = 3 points, both ends included
    people = [TrackedPerson(1, 1.0, 0.0, 0.0, 0.0), TrackedPerson(2, 1.25, 0.0, 0.0, 0.0)]
    walls = standing_group_walls(people, [pair], spacing=0.125)
    np.testing.assert_allclose(walls, [[1.0, 0.0], [1.125, 0.0], [1.25, 0.0]])
    # 0.0625 m apart: ceil(0.5) + 1 = 2 points, the two bodies
    people = [TrackedPerson(1, 1.0, 0.0, 0.0, 0.0), TrackedPerson(2, 1.0625, 0.0, 0.0, 0.0)]
    walls = standing_group_walls(people, [pair], spacing=0.125)
    np.testing.assert_allclose(walls, [[1.0, 0.0], [1.0625, 0.0]])
