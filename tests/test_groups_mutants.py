"""linked_pairs at its thresholds, detect_groups past a lone person, and the points of a
standing group's wall: the cases that tell the mutants of planner/groups.py apart (make mutants
MODULE=planner/groups.py). Expected values by hand."""

from __future__ import annotations

import numpy as np

from vlm_social_nav.planner.groups import (
    Group,
    GroupConfig,
    detect_groups,
    linked_pairs,
    standing_group_walls,
)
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


def person(pid: int, x: float, y: float, vx: float = 0.0) -> TrackedPerson:
    return TrackedPerson(pid, x, y, vx, 0.0)  # radius 0.25


def linked(*people: TrackedPerson, **config: float) -> bool:
    return bool(linked_pairs(list(people), GroupConfig(**config))[0, 1])


def test_walking_and_standing_are_never_linked() -> None:
    # side by side, 1 m apart (gap 0.5 m), one walking at 0.25 m/s and one standing; their
    # velocities differ by 0.25 <= 0.3, so only the walk/stand rule keeps them apart
    assert not linked(person(1, 0.0, 0.0, vx=0.25), person(2, 0.0, 1.0))
    # at exactly standing_speed a person walks: not linked to one standing
    assert not linked(person(1, 0.0, 0.0, vx=0.25), person(2, 1.0, 0.0), standing_speed=0.25)


def test_walking_abreast_edges() -> None:
    # velocities exactly max_velocity_difference apart: together
    a, b = person(1, 0.0, 0.0, vx=0.5), person(2, 0.0, 1.0, vx=0.75)
    assert linked(a, b, max_velocity_difference=0.25)
    # along the walking direction 0.75 m apart (mean speed 0.5 m/s: along = 0.375 / 0.5):
    # one behind the other, not abreast; 0.5 m is exactly max_along_offset 0.5: abreast
    a = person(1, 0.0, 0.0, vx=0.5)
    assert not linked(a, person(2, 0.75, 0.5, vx=0.5))
    assert linked(a, person(2, 0.5, 1.0, vx=0.5), max_along_offset=0.5)


def test_a_lone_person_before_a_group_does_not_hide_it() -> None:
    lone, a, b = person(7, -9.0, 0.0), person(8, 0.0, 0.0), person(9, 0.0, 1.0)
    (group,) = detect_groups([lone, a, b])
    assert group.members == (1, 2) and group.ids == (8, 9) and not group.walking
