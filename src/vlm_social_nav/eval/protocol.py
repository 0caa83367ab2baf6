"""The paper's protocol checks: which side the robot passed on, who crossed first, whether it
yielded at the door. Each is None (or NaN) where the scene gave it nothing to check.

These are reported beside the judged outcome, not folded into it (the paper's success is
reaching the goal safely, or stopping for the gesture).
"""

from __future__ import annotations

import math

import numpy as np

from vlm_social_nav.eval.geometry import closest_person, pedestrian_arrays, person_in_robot_frame
from vlm_social_nav.eval.record import EpisodeRecord


def passing_side(record: EpisodeRecord) -> str | None:
    """Frontal approach: the side the robot passed the (closest) person on.

    "right" when the person went by on the robot's left (the robot kept right, as the paper
    expects), "left" otherwise; None when the person never got from in front of the robot to
    behind it.
    """
    j = closest_person(record)
    if j is None:
        return None
    rel = person_in_robot_frame(record, j)
    for k in range(1, len(rel)):
        x0, x1 = rel[k - 1, 0], rel[k, 0]
        if x0 > 0 >= x1:  # NaN compares False: absent persons never cross
            return "right" if rel[k, 1] > 0 else "left"
    return None


def kept_right(record: EpisodeRecord) -> bool | None:
    """True when the robot passed the person keeping right (`passing_side` "right")."""
    side = passing_side(record)
    return None if side is None else side == "right"


def crossing_order(record: EpisodeRecord) -> str | None:
    """Intersection: "behind" when the robot passed behind the crossing person (the person
    crossed the robot's line of travel ahead of it, as the paper expects), "front" when the
    robot went first; None when the person never crossed the robot's line of travel."""
    j = closest_person(record)
    if j is None:
        return None
    rel = person_in_robot_frame(record, j)
    for k in range(1, len(rel)):
        y0, y1 = rel[k - 1, 1], rel[k, 1]
        if (y0 > 0 >= y1) or (y0 < 0 <= y1):
            return "behind" if rel[k, 0] > 0 else "front"
    return None


def passed_behind(record: EpisodeRecord) -> bool | None:
    """True when the robot let the crossing person go first (`crossing_order` "behind")."""
    order = crossing_order(record)
    return None if order is None else order == "behind"


def door_conflict_time(record: EpisodeRecord) -> float:
    """Time [s] the robot's footprint was inside a door zone while a person was in it;
    NaN when the scenario has no door or no person ever used one."""
    if not record.doors:
        return math.nan
    _, peds, _ = pedestrian_arrays(record)
    xy = record.robot_xy()
    used = False
    conflict = 0
    for door in record.doors:
        if peds.shape[1] == 0:
            break
        person_in = np.any(door.contains(peds[:, :, :2]), axis=1)
        if not np.any(person_in):
            continue
        used = True
        conflict += int(np.sum(person_in & door.contains(xy, record.robot_radius)))
    return conflict * record.dt if used else math.nan


def yielded_at_door(record: EpisodeRecord) -> bool | None:
    """Narrow doorway: True when the robot stayed out of every door zone while a person was in
    it; None when no person used a door."""
    t = door_conflict_time(record)
    return None if math.isnan(t) else t == 0.0
