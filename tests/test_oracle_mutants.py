"""The oracle's rules at their boundaries, who decides among several people or doors, and the
backend's door memory: the cases that tell its mutants apart (make mutants MODULE=vlm/oracle.py).

Robot frame: x forward, y left. Distances chosen exact in binary (3-4-5 triangles; hypot(2.4,
3.2) = 4.0 and hypot(3.6, 4.8) = 6.0 to the last bit); each expected answer is read off the
module docstring's rules by hand, as the comment beside it says.
"""

from __future__ import annotations

import math

import pytest

from vlm_social_nav.types import DoorState, PersonState, SceneDescription
from vlm_social_nav.vlm.base import VLMError, VLMRequest
from vlm_social_nav.vlm.oracle import (
    OracleBackend,
    OracleConfig,
    closest_approach,
    find_groups,
    in_view,
    oracle_behavior,
)


def person(x, y, vx=0.0, vy=0.0, pid=0, gesturing=False):
    return PersonState(x=x, y=y, vx=vx, vy=vy, radius=0.25, person_id=pid, gesturing=gesturing)


def door(x, y):
    return DoorState(x, y, 0.9)


def answer(*people, doors=(), speed=None, listed=False, **config) -> tuple[str, str, str]:
    """(direction, speed word, rule) of the oracle for these people and doors."""
    scene = SceneDescription(people=tuple(people), doors=tuple(doors))
    b, rule = oracle_behavior(scene, OracleConfig(**config), speed, people_listed=listed)
    return b.direction, b.speed, rule


DEFAULT = ("straight", "constant", "default")

# -- geometry helpers -------------------------------------------------------------------------


def test_closest_approach_by_hand() -> None:
    # p = (0, 1) moving (1, 1) toward q = (4, 3): t = (4*1 + 2*1) / 2 = 3 -> (3, 4), 1.414 away
    assert closest_approach(0.0, 1.0, 1.0, 1.0, 4.0, 3.0, 10.0) == pytest.approx(math.sqrt(2))
    # moving away from q = (3, 4): t clipped to 0 -> the start, 5 m away
    assert closest_approach(0.0, 0.0, -1.0, 0.0, 3.0, 4.0, 10.0) == 5.0
    # q = (4, 5): t = (4 + 4) / 2 = 4 s, clipped to the 2 s horizon: (2, 3), hypot(2, 2) away
    assert closest_approach(0.0, 1.0, 1.0, 1.0, 4.0, 5.0, 2.0) == pytest.approx(math.hypot(2, 2))


def test_in_view_edges() -> None:
    assert in_view(person(0.5, 0.0), OracleConfig())  # just ahead counts
    assert in_view(person(1.0, 1.0), OracleConfig(view_half_angle_deg=45.0))  # 45 deg exactly
    assert not in_view(person(1.0, 1.0), OracleConfig(view_half_angle_deg=44.0))


# -- doorway (rule 2) -------------------------------------------------------------------------


def test_doorway_which_doors_count() -> None:
    stop = ("straight", "stop", "doorway")
    assert answer(person(-1.0, 0.5), doors=[door(-1.0, 0.0)]) == DEFAULT  # a door behind
    assert answer(person(0.0, 1.5), doors=[door(0.0, 1.0)]) == DEFAULT  # x = 0: not ahead
    assert answer(person(0.5, 0.5), doors=[door(0.5, 0.0)]) == stop  # 0.5 m ahead counts
    # (3, 3) is 4.24 m away, beyond door_range 4: neither the doorway nor a door ahead
    assert answer(person(3.0, 3.0), doors=[door(3.0, 3.0)]) == DEFAULT
    # (3, 4) is 5.0 m away: within a 5.0 m door_range
    assert answer(person(3.0, 4.0), doors=[door(3.0, 4.0)], door_range=5.0) == stop
    # the first door behind the robot does not hide the second, ahead
    assert answer(person(2.0, 0.5), doors=[door(-1.0, 0.0), door(2.0, 0.0)]) == stop


def test_doorway_looks_only_door_horizon_s_ahead() -> None:
    # walking (0, -1) from (2, 5) toward the door at (2, 0): in 3 s at (2, 2), 2 m from it
    # (> door_person_radius 1.5): no doorway stop; the person crosses toward the path
    # (|y| = 5 > 1.2 but y * vy < 0, 5.39 m away): "straight with slow down" by rule 4
    walker = person(2.0, 5.0, vy=-1.0)
    assert answer(walker, doors=[door(2.0, 0.0)]) == ("straight", "slow down", "crossing")
    assert answer(walker, doors=[door(2.0, 0.0)], door_horizon_s=5.0)[2] == "doorway"


# -- crossing (rule 4) ------------------------------------------------------------------------


def test_the_nearest_crossing_person_decides() -> None:
    near_right = person(3.0, 0.0, vy=1.0)  # 3 m, walking left -> pass behind: right
    far_left = person(5.0, 0.0, vy=-1.0)  # 5 m, walking right -> would say left
    assert answer(far_left, near_right) == ("right", "slow down", "crossing")
    assert answer(near_right, far_left) == ("right", "slow down", "crossing")
    # nearest by distance, not by |y|: (3, 1) is 3.16 m away, (5, 0) 5 m
    assert answer(far_left, person(3.0, 1.0, vy=1.0)) == ("right", "slow down", "crossing")
    # nearest by distance, not by x: (2.125, 0) is 2.125 m away, (2, 1) 2.236 m
    a = person(2.0, 1.0, vy=1.0)  # would say right
    b = person(2.125, 0.0, vy=-1.0)  # says left
    assert answer(a, b) == ("left", "slow down", "crossing")


def test_crossing_range_view_and_stop_distance() -> None:
    # behind the robot, 1 m away, crossing: not in view, no stop
    assert answer(person(-1.0, 0.0, vy=1.0)) == DEFAULT
    # (5, 4) is 6.4 m away (x and y alone are within 6): beyond crossing_range
    assert answer(person(5.0, 4.0, vy=-1.0)) == DEFAULT
    # (3.6, 4.8) is 6.0 m away: within, toward the path, not on it -> straight slow down
    assert answer(person(3.6, 4.8, vy=-1.0)) == ("straight", "slow down", "crossing")
    # out of range first in the list does not hide the crossing person after it
    assert answer(person(5.0, 4.0), person(3.0, 0.0, vy=1.0)) == ("right", "slow down", "crossing")
    # exactly crossing_stop_distance (2 m) is not closer: pass behind
    assert answer(person(2.0, 0.0, vy=1.0)) == ("right", "slow down", "crossing")
    # (1.5, 1.5) is 2.12 m away (x alone 1.5 < 2): no stop; toward the path: slow down
    assert answer(person(1.5, 1.5, vy=-1.0)) == ("straight", "slow down", "crossing")


def test_crossing_speed_thresholds_are_inclusive() -> None:
    exact = person(3.0, 0.0, vy=0.25)
    assert answer(exact, crossing_min_speed=0.25) == ("right", "slow down", "crossing")
    diagonal = person(3.0, 0.0, vx=1.0, vy=1.0)  # |vy| = 1 * |vx|
    assert answer(diagonal) == ("right", "slow down", "crossing")


def test_crossing_path_edges() -> None:
    # |y| exactly path_half_width (1.0): on the path; walking left -> right, right -> left
    assert answer(person(3.0, 1.0, vy=1.0), path_half_width=1.0) == (
        "right",
        "slow down",
        "crossing",
    )
    assert answer(person(3.0, 1.0, vy=-1.0), path_half_width=1.0) == (
        "left",
        "slow down",
        "crossing",
    )
    # off the path and walking away from it (y * vy = 0.5 > 0): not crossing
    assert answer(person(3.0, 2.0, vy=0.25)) == DEFAULT
    # with no speed thresholds a standing person off the path (y * vy = 0) is not crossing,
    # and one on the path with vy = 0 is passed on the left (vy > 0 is false)
    free = {"crossing_min_speed": 0.0, "crossing_ratio": 0.0}
    assert answer(person(3.0, 3.0), **free) == DEFAULT
    assert answer(person(3.0, 0.0), **free) == ("left", "slow down", "crossing")


# -- groups (rule 5) and find_groups ----------------------------------------------------------


def names(groups) -> list[list[int]]:
    return sorted(sorted(p.person_id for p in g) for g in groups)


def test_find_groups_edges() -> None:
    config = OracleConfig()  # group_distance 2.0, group_speed_tolerance 0.3, standing 0.2
    a, b = person(3.0, 0.0, pid=1), person(3.0, 2.0, pid=2)  # 2.0 m apart: close
    far = person(3.0, 7.0, pid=3)
    assert names(find_groups([a, b, far], config)) == [[1, 2]]
    # walking together: the same velocity; a third far away walks the other way
    wa, wb = person(3.0, 0.0, vx=0.5, pid=1), person(3.0, 1.0, vx=0.5, pid=2)
    assert names(find_groups([wa, wb, person(3.0, 5.0, vx=-0.5, pid=3)], config)) == [[1, 2]]
    # velocities 0.25 apart with a 0.25 tolerance: together
    wc = person(3.0, 1.0, vx=0.75, pid=2)
    assert names(find_groups([wa, wc], OracleConfig(group_speed_tolerance=0.25))) == [[1, 2]]
    # one standing, one walking at 0.25 m/s (within the velocity tolerance): not alike
    assert find_groups([a, person(3.0, 1.0, vx=0.25, pid=2)], config) == []
    # 0.25 m/s is walking when standing_speed is 0.25 (standing is strictly slower)
    slow = OracleConfig(standing_speed=0.25)
    assert find_groups([a, person(3.0, 1.0, vx=0.25, pid=2)], slow) == []


def test_group_members_must_be_ahead_and_in_range() -> None:
    # two people standing behind the robot, on its path: no group, nothing in view
    assert answer(person(-2.0, 0.5), person(-2.0, -0.5)) == DEFAULT
    # (4.5, 2.5) is 5.15 m away, beyond approach_range 5 (x and y alone are within): no
    # group; the other alone stands at y = 1.0 = pass_offset: standing, passed already
    lone = person(4.5, 1.0)
    assert answer(lone, person(4.5, 2.5), approach_range=5.0) == (
        "straight",
        "slow down",
        "standing",
    )


def test_group_centre_with_the_left_hand_rules() -> None:
    # centre y = (0.125 + 0.25) / 2 = 0.1875 < 0.3: on the path -> the rule set's side (left)
    pair = (person(3.0, 0.125), person(3.0, 0.25))
    assert answer(*pair, rules="left-hand") == ("left", "slow down", "group")


# -- approach (rule 6) ------------------------------------------------------------------------


def test_approach_edges() -> None:
    wide = {"approach_range": 5.0, "path_half_width": 3.0}
    # (4, 3) is exactly 5.0 m away: within; y = 3 >= pass_offset: already passed -> straight
    assert answer(person(4.0, 3.0, vx=-1.0), **wide) == ("straight", "slow down", "approach")
    # (4.5, 3) is 5.41 m away (x alone 4.5 <= 5): beyond
    assert answer(person(4.5, 3.0, vx=-1.0), **wide) == DEFAULT
    # |y| exactly path_half_width 1.0: on the path
    assert answer(person(3.0, 0.5, vx=-1.0), path_half_width=0.5) == (
        "right",
        "slow down",
        "approach",
    )
    # coming at exactly approach_min_speed counts
    assert answer(person(3.0, 0.0, vx=-0.125), approach_min_speed=0.125) == (
        "right",
        "slow down",
        "approach",
    )
    # ego speed exactly yield_speed is not yet yielding
    assert answer(person(3.0, 0.0, vx=-1.0), speed=0.25, yield_speed=0.25) == (
        "right",
        "slow down",
        "approach",
    )


# -- overtake (rule 7) ------------------------------------------------------------------------


def test_overtake_needs_a_known_ego_speed_and_the_nearest_decides() -> None:
    walker = person(3.0, 0.0, vx=0.5)
    assert answer(walker) == DEFAULT  # ego speed unknown: 0, not faster than the walker
    assert answer(walker, speed=1.0) == ("left", "speed up", "overtake")
    # nearest (2, -1), 2.24 m: already 1 m to the right -> straight; (4, 0) would say left
    a, b = person(2.0, -1.0, vx=0.5), person(4.0, 0.0, vx=0.5)
    assert answer(b, a, speed=1.0) == ("straight", "speed up", "overtake")
    # nearest by distance, not by x: (1, 2.5) is 2.69 m away, (2, -1) 2.24 m
    c = person(1.0, 2.5, vx=0.5)
    assert answer(c, a, speed=1.0, path_half_width=3.0) == ("straight", "speed up", "overtake")


def test_overtake_edges() -> None:
    wide = {"approach_range": 5.0, "path_half_width": 3.0}
    assert answer(person(4.0, 3.0, vx=0.5), speed=1.0, **wide)[2] == "overtake"  # 5.0 m
    assert answer(person(4.5, 3.0, vx=0.5), speed=1.0, **wide) == DEFAULT  # 5.41 m
    assert answer(person(3.0, 0.5, vx=0.5), speed=1.0, path_half_width=0.5)[2] == "overtake"
    # walking at exactly standing_speed (0.25) is neither walking the robot's way nor standing
    assert answer(person(3.0, 0.0, vx=0.25), speed=1.0, standing_speed=0.25) == DEFAULT
    # slower by exactly approach_min_speed counts
    assert answer(person(3.0, 0.0, vx=0.5), speed=0.75, approach_min_speed=0.25)[2] == "overtake"


# -- standing (rule 8) ------------------------------------------------------------------------


def test_standing_edges_and_the_nearest_decides() -> None:
    wide = {"approach_range": 5.0, "path_half_width": 3.0}
    assert answer(person(4.0, 3.0), **wide) == ("straight", "slow down", "standing")  # 5.0 m
    assert answer(person(4.5, 3.0), **wide) == DEFAULT  # 5.41 m
    assert answer(person(3.0, 0.5), path_half_width=0.5)[2] == "standing"
    # moving at (0.125, 0.125): 0.177 < 0.2 is standing; (0, 0.25), vx alone 0, is not (and
    # not crossing below a 0.5 m/s crossing speed)
    assert answer(person(3.0, 0.0, vx=0.125, vy=0.125))[2] == "standing"
    assert answer(person(3.0, 0.0, vx=0.0, vy=0.25), crossing_min_speed=0.5) == DEFAULT
    assert answer(person(3.0, 0.0, vx=0.25), standing_speed=0.25) == DEFAULT  # not slower
    # nearest (2, -1) 2.24 m, on the right -> pass left; (4, 1) 4.12 m would say right
    a, b = person(2.0, -1.0), person(4.0, 0.5)
    assert answer(b, a) == ("straight", "slow down", "standing")  # -1 <= -pass_offset
    c = person(1.0, 2.5)  # 2.69 m, x 1 < 2
    assert answer(c, a, path_half_width=3.0) == ("straight", "slow down", "standing")


def test_away_side_edges() -> None:
    # y = 0.25 exactly at a 0.25 centre tolerance: off centre, pass away from it (right)
    edge = {"group_center_tolerance": 0.25, "rules": "left-hand"}
    assert answer(person(3.0, 0.25), **edge) == ("right", "slow down", "standing")
    assert answer(person(3.0, -0.5)) == ("left", "slow down", "standing")  # away: left
    assert answer(person(3.0, 0.0), rules="left-hand") == ("left", "slow down", "standing")
    # no centre tolerance: y = 0 is not left of the path (y > 0): pass on the left
    assert answer(person(3.0, 0.0), group_center_tolerance=0.0) == ("left", "slow down", "standing")


# -- "on the path" now or when abreast (rules 5-8) --------------------------------------------


def test_on_path_counts_where_the_person_will_be_when_abreast() -> None:
    # (4, 1.5) at (-0.6, -0.5), the robot at 0.4: closing 1.0 m/s, abreast at min(4 s, 3 s):
    # y = 1.5 - 0.5 * 3 = 0.0, on the path although 1.5 m > path_half_width 1.2 now
    assert answer(person(4.0, 1.5, vx=-0.6, vy=-0.5), speed=0.4) == (
        "right",
        "slow down",
        "approach",
    )
    # vy -0.1: 1.5 - 0.3 = 1.2 (<= 1.2, on it); vy -0.09: 1.23 (not): the pace rule resumes
    assert answer(person(4.0, 1.5, vx=-0.6, vy=-0.1), speed=0.4)[2] == "approach"
    assert answer(person(4.0, 1.5, vx=-0.6, vy=-0.09), speed=0.4) == (
        "straight",
        "speed up",
        "resume",
    )
    # on the path now (0.5) and drifting off (abreast at 2.0): it still counts, passed clear
    assert answer(person(4.0, 0.5, vx=-0.6, vy=0.5), speed=0.4) == (
        "straight",
        "slow down",
        "approach",
    )
    # a walking pair at y 1.6 and 2.35 drifting at -0.3 m/s: abreast at 0.7 and 1.45, the
    # nearer on the path: around the group on the side away from its centre (1.975 > 0)
    pair = (person(5.0, 1.6, vx=-0.6, vy=-0.3, pid=1), person(5.0, 2.35, vx=-0.6, vy=-0.3, pid=2))
    assert answer(*pair, speed=0.4) == ("right", "slow down", "group")
    # a slower person ahead walking the robot's way (0.3 m/s, the robot 0.6), drifting in:
    # closing 0.3 m/s, abreast capped at 3 s: 1.5 - 0.2 * 3 = 0.9, on the path: overtake
    assert answer(person(3.0, 1.5, vx=0.3, vy=-0.2), speed=0.6) == ("left", "speed up", "overtake")
    assert answer(person(3.0, 1.5, vx=0.3), speed=0.6) == DEFAULT
    # the ego speed sets when the robot comes abreast: (2, 1.5) at (-0.5, -0.14), the robot at
    # 0.5: closing 1.0 m/s, abreast at 2 s, y = 1.22 (off the path); at speed 0 it would be
    # 3 s and 1.08 (on it)
    drifting = person(2.0, 1.5, vx=-0.5, vy=-0.14)
    assert answer(drifting, speed=0.5) == DEFAULT
    assert answer(drifting, person(2.0, 2.25, vx=-0.5, vy=-0.14, pid=1), speed=0.5) == DEFAULT
    assert answer(drifting, speed=0.0) == ("straight", "stop", "approach")
    # a standing person (0.15 m/s) at (3, 1.5) drifting in: the robot at 0.6 comes abreast at
    # min(5 s, 3 s), y = 1.05: on the path, and >= pass_offset 1.0 to the left: passed clear
    assert answer(person(3.0, 1.5, vy=-0.15), speed=0.6) == ("straight", "slow down", "standing")


# -- behind (rule 9) --------------------------------------------------------------------------


def test_behind_edges() -> None:
    behind = ("right", "constant", "behind")
    assert answer(person(-2.0, 0.0, vx=0.5), listed=True) == behind  # ego speed unknown: 0
    assert answer(person(0.0, 0.0, vx=0.5), listed=True) == DEFAULT  # x = 0 is not behind
    assert answer(person(0.5, 0.0, vx=0.5), listed=True) == DEFAULT  # ahead, walking away
    near = {"behind_range": 2.0, "path_half_width": 2.0}
    assert answer(person(-1.5, 2.0, vx=0.5), listed=True, **near) == DEFAULT  # 2.5 m
    exact = {"behind_range": 5.0, "path_half_width": 4.0}
    assert answer(person(-3.0, 4.0, vx=0.5), listed=True, **exact) == behind  # 5.0 m
    assert answer(person(-2.0, 1.0, vx=0.5), listed=True, path_half_width=1.0) == behind
    assert answer(person(-2.0, 0.0, vx=0.25), speed=0.0, listed=True, approach_min_speed=0.25) == (
        behind
    )


def test_behind_gives_way_to_the_side_the_person_is_not_on() -> None:
    # coming up at least behind_side_offset (0.1 m) to one side: the robot takes the other
    right, left = ("right", "constant", "behind"), ("left", "constant", "behind")
    assert answer(person(-2.0, -0.5, vx=0.5), listed=True) == left  # behind on the right
    assert answer(person(-2.0, 0.5, vx=0.5), listed=True) == right  # behind on the left
    assert answer(person(-2.0, -0.1, vx=0.5), listed=True) == left  # exactly the offset
    assert answer(person(-2.0, -0.09, vx=0.5), listed=True) == right  # directly behind
    assert answer(person(-2.0, -0.5, vx=0.5), listed=True, behind_side_offset=0.6) == right
    assert answer(person(-2.0, -0.5, vx=0.5), listed=True, behind_side_offset=0.5) == left
    # with no offset, y = 0 is not to the right (y < 0): the rule set's side
    assert answer(person(-2.0, 0.0, vx=0.5), listed=True, behind_side_offset=0.0) == right
    # the left-hand rules keep left when the person is directly behind, and mirror the rest
    assert answer(person(-2.0, 0.05, vx=0.5), listed=True, rules="left-hand") == left
    assert answer(person(-2.0, 0.5, vx=0.5), listed=True, rules="left-hand") == right
    assert answer(person(-2.0, -0.5, vx=0.5), listed=True, rules="left-hand") == left


# -- doors ahead (rule 10) ---------------------------------------------------------------------


def test_which_door_is_ahead() -> None:
    # speed 0.2 < cruise 0.5, no door: resume
    assert answer(doors=[door(-1.0, 0.0)], speed=0.2) == ("straight", "speed up", "resume")
    assert answer(doors=[door(0.0, 2.0)], speed=0.2) == ("straight", "speed up", "resume")
    # a door 0.5 m ahead, 2 m to the left: turn left toward it (pace at 0.2: speed up)
    assert answer(doors=[door(0.5, 2.0)], speed=0.2) == ("left", "speed up", "through_door")
    assert answer(doors=[door(3.0, 3.0)], speed=0.2) == ("straight", "speed up", "resume")
    assert answer(doors=[door(3.0, 4.0)], speed=0.2, door_range=5.0)[2] == "through_door"


def test_the_nearest_door_decides_the_turn() -> None:
    # (2, -1) 2.24 m: right; (4, 3) 5 m: left
    assert answer(doors=[door(4.0, 3.0), door(2.0, -1.0)], door_range=10.0)[0] == "right"
    # nearest by distance, not |y|: (2, -1) 2.24 m vs (4, 0.5) 4.03 m (aligned: no turn)
    assert answer(doors=[door(4.0, 0.5), door(2.0, -1.0)], door_range=10.0)[0] == "right"
    # nearest by distance, not x: (2, -1) 2.24 m vs (1.5, 2.5) 2.92 m (left)
    assert answer(doors=[door(1.5, 2.5), door(2.0, -1.0)], door_range=10.0)[0] == "right"


# -- the backend ------------------------------------------------------------------------------


def ask(backend: OracleBackend, *doors_: DoorState, speed: float = 0.3) -> str:
    prompt = f"Ego state:\n- linear velocity: {speed:.2f}\n"
    scene = SceneDescription(doors=tuple(doors_))
    return backend.query(VLMRequest(prompt=prompt, image=None, scene=scene)).text


def test_the_backend_remembers_its_door_turn_and_never_reverses_it() -> None:
    backend = OracleBackend()
    assert backend.last_rule is None
    # 26.6 deg left / right of the heading; at 0.3 m/s the pace toward pass_speed is constant
    left, right = door(2.0, 1.0), door(2.0, -1.0)
    assert ask(backend, left) == "Move left with constant"
    assert ask(backend, right) == "Move straight with constant"  # overshot: no reversal
    assert backend.last_rule == "through_door"
    assert ask(backend, left) == "Move left with constant"  # still the same door's turn
    assert ask(backend) == "Move straight with speed up"  # no door (resume): turn forgotten
    assert ask(backend, right) == "Move right with constant"


def test_another_rules_turn_is_not_a_door_turn() -> None:
    backend = OracleBackend()
    approach = SceneDescription(people=(person(3.0, 0.0, vx=-1.0),), doors=(door(3.5, 1.5),))
    prompt = "- linear velocity: 0.30"
    reply = backend.query(VLMRequest(prompt=prompt, image=None, scene=approach))
    assert reply.text == "Move right with slow down" and backend.last_rule == "approach"
    assert ask(backend, door(3.5, 1.5)) == "Move left with constant"  # not "straight"


def test_the_backend_uses_its_config() -> None:
    backend = OracleBackend(OracleConfig(rules="left-hand"))
    scene = SceneDescription(people=(person(3.0, 0.0),))
    reply = backend.query(VLMRequest(prompt="- linear velocity: 0.30", image=None, scene=scene))
    # standing on the path, pace at 0.3 m/s: constant; right-hand rules would say right
    assert reply.text == "Move left with constant"


def test_no_scene_is_a_clear_error() -> None:
    with pytest.raises(VLMError) as error:
        OracleBackend().query(VLMRequest(prompt="x", image=None, scene=None))
    assert str(error.value) == (
        "the oracle backend needs request.scene (simulator ground truth); "
        "on a robot use a real VLM ('openai:MODEL', 'hf:PATH')"
    )


# -- more edges: the gesture range, a door person at the radius, groups, door bearings --------


def test_gesture_range_is_inclusive_and_a_distance() -> None:
    stop = ("straight", "stop", "gesture")
    assert answer(person(4.8, 6.4, gesturing=True)) == stop  # hypot = 8.0 = gesture_range
    assert answer(person(6.0, 6.0, gesturing=True)) == DEFAULT  # 8.49 m (x, y alone 6)


def test_a_person_exactly_door_person_radius_from_the_gap_counts() -> None:
    assert answer(person(2.0, 1.5), doors=[door(2.0, 0.0)]) == ("straight", "stop", "doorway")


def test_group_edges() -> None:
    # a member exactly at approach_range (hypot(3.6, 4.8) = 6.0) is in the group
    wide = {"path_half_width": 5.0}
    pair = (person(3.6, 4.8), person(3.6, 3.8))
    assert answer(*pair, **wide) == ("straight", "slow down", "group")
    # a member exactly path_half_width (1.0) from the path puts the group on it
    pair = (person(3.0, 1.0), person(3.0, 2.0))
    assert answer(*pair, path_half_width=1.0)[2] == "group"


def test_the_nearest_group_decides() -> None:
    # G1 (2, 0.5) + (2, 1.5): centre left of the path -> right; G2 (5, -0.25) + (5, -1.25):
    # centre right -> left; G1 is nearer (2.06 m vs 5.0 m) wherever it is listed
    g1 = (person(2.0, 0.5), person(2.0, 1.5))
    g2 = (person(5.0, -0.25), person(5.0, -1.25))
    assert answer(*g2, *g1)[0] == "right"
    assert answer(*g1, *g2)[0] == "right"
    # nearest by distance, not x: G1 (1.5, 0) + (1.5, 1) at 1.5 m -> right; G2 (1.25, -1.25) +
    # (1.25, -2.25) at 1.77 m (x 1.25 < 1.5) would say straight (already passed on the left)
    g1 = (person(1.5, 0.0), person(1.5, 1.0))
    g2 = (person(1.25, -1.25), person(1.25, -2.25))
    # (four people within 4 m would be a crowd, rule 3: this is about groups)
    config = {"group_distance": 1.0, "path_half_width": 1.25, "crowd_count": 5}
    assert answer(*g2, *g1, **config) == ("right", "slow down", "group")
    assert answer(*g2, **config) == ("straight", "slow down", "group")  # G2 alone


def test_the_nearest_standing_person_by_distance_not_x() -> None:
    # (2, 0.5) at 2.06 m -> pass right; (1, 2) at 2.24 m (x 1 < 2) would say straight; 1.8 m
    # apart, more than a 1.0 m group distance: no group
    near, far = person(2.0, 0.5), person(1.0, 2.0)
    config = {"path_half_width": 2.5, "group_distance": 1.0}
    assert answer(far, near, **config) == ("right", "slow down", "standing")


def test_x_zero_is_not_in_view() -> None:
    assert not in_view(person(0.0, 1.0), OracleConfig(view_half_angle_deg=90.0))


def test_door_bearing_edges() -> None:
    # exactly door_align_deg (45 deg for (1, 1)) off the heading: aligned, no turn
    assert answer(doors=[door(1.0, 1.0)], speed=0.2, door_align_deg=45.0)[2] == "resume"
    # 0.72 deg to the left with a 0.5 deg alignment: turn left (any bearing > 0 is left)
    assert answer(doors=[door(2.0, 0.025)], speed=0.2, door_align_deg=0.5)[0] == "left"
