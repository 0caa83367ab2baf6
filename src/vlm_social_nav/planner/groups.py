"""Groups from tracks: people who stand together (an F-formation) or walk abreast.

A pure function of one moment's tracks (`detect_groups`), so it is tested with numbers alone.
Two people are linked when their bodies are at most `max_gap` apart and either
- both stand (speed < `standing_speed`): a conversation, whose o-space (Kendon's F-formation,
  the space the members face into) lies between them; or
- both walk with nearly the same velocity (difference <= `max_velocity_difference`) side by
  side (the offset between them along their mean direction of walking <= `max_along_offset`):
  people walking abreast, whose joint region moves with them.
A group is a connected set of linked people (two or more); its `edges` are the linked pairs,
and the space between the members of each edge is the group's (`critics.proxemics` prices and
vetoes crossing it). A walking person is never linked to a standing one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydantic import ConfigDict, Field
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.types import TrackedPerson


class GroupConfig(FiniteModel):
    """When tracks form a group. Unknown fields are an error."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    standing_speed: float = Field(
        0.2,
        ge=0,
        allow_inf_nan=False,
        description="below this speed a person stands (a standing person's track carries "
        "about 0.1 m/s of velocity noise) [m/s]",
    )
    max_gap: float = Field(
        1.2,
        ge=0,
        allow_inf_nan=False,
        description="most distance between the two bodies of linked people: the outer edge of "
        "Hall's personal distance (1.2 m; Hall 1966, the zones HuNavSim's metrics use), "
        "within which people in conversation stand [m]",
    )
    max_velocity_difference: float = Field(
        0.3,
        ge=0,
        allow_inf_nan=False,
        description="most difference of the velocities of people walking together [m/s]",
    )
    max_along_offset: float = Field(
        0.6,
        ge=0,
        allow_inf_nan=False,
        description="most offset between people walking abreast along their mean direction "
        "of walking (more: one behind the other, a queue, not abreast) [m]",
    )


@dataclass(frozen=True)
class Group:
    """People who stand or walk together: indices into the tracks the detection was given."""

    members: tuple[int, ...]  # indices into `people`, ascending
    ids: tuple[int, ...]  # their track ids
    walking: bool  # walking abreast (else standing together)
    edges: tuple[tuple[int, int], ...]  # the linked pairs (indices), the spaces between members


def linked_pairs(people: Sequence[TrackedPerson], config: GroupConfig) -> np.ndarray:
    """(P, P) bool: which pairs of people stand or walk together (symmetric, no diagonal)."""
    n = len(people)
    if n < 2:
        return np.zeros((n, n), dtype=bool)
    xy = np.array([(p.x, p.y) for p in people], dtype=float)
    v = np.array([(p.vx, p.vy) for p in people], dtype=float)
    radius = np.array([p.radius for p in people], dtype=float)
    offset = xy[None, :, :] - xy[:, None, :]  # (P, P, 2) from i to j
    gap = np.hypot(offset[..., 0], offset[..., 1]) - radius[:, None] - radius[None, :]
    near = gap <= config.max_gap
    standing = np.hypot(v[:, 0], v[:, 1]) < config.standing_speed
    both_stand = standing[:, None] & standing[None, :]
    both_walk = ~standing[:, None] & ~standing[None, :]
    dv = v[None, :, :] - v[:, None, :]
    same_velocity = np.hypot(dv[..., 0], dv[..., 1]) <= config.max_velocity_difference
    mean_v = 0.5 * (v[None, :, :] + v[:, None, :])
    mean_speed = np.maximum(np.hypot(mean_v[..., 0], mean_v[..., 1]), 1e-12)
    along = np.abs(np.sum(offset * mean_v, axis=2)) / mean_speed
    abreast = both_walk & same_velocity & (along <= config.max_along_offset)
    linked = near & (both_stand | abreast)
    np.fill_diagonal(linked, False)
    return linked


def detect_groups(
    people: Sequence[TrackedPerson], config: GroupConfig | None = None
) -> tuple[Group, ...]:
    """The groups among `people` (see the module docstring), ordered by their first member."""
    config = config if config is not None else GroupConfig()
    linked = linked_pairs(people, config)
    if not linked.any():
        return ()
    rows, cols = np.nonzero(np.triu(linked))
    graph = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=linked.shape)
    _, label = connected_components(graph, directed=False)
    groups: list[Group] = []
    for name in dict.fromkeys(label.tolist()):  # labels in order of first appearance
        members = tuple(int(i) for i in np.flatnonzero(label == name))
        if len(members) < 2:
            continue
        edges = tuple((int(i), int(j)) for i, j in zip(rows, cols, strict=True) if label[i] == name)
        walking = people[members[0]].speed >= config.standing_speed  # members all walk or stand
        ids = tuple(int(people[i].id) for i in members)
        groups.append(Group(members=members, ids=ids, walking=walking, edges=edges))
    return tuple(groups)


def standing_group_walls(
    people: Sequence[TrackedPerson], groups: Sequence[Group], spacing: float = 0.05
) -> np.ndarray:
    """(M, 2) points along the linked pairs of the standing groups, from body to body.

    The planner adds them to the navigation grid's obstacles (only there), so the free-space
    path goes around a standing group instead of through the gap between its members: the
    local critics alone stop in front of the group, where every way around starts with a
    detour that looks like lost progress. Walking groups move too fast for the grid, which is
    rebuilt about once a second; the proxemics critic handles them.
    """
    walls: list[np.ndarray] = []
    for group in (g for g in groups if not g.walking):
        for i, j in group.edges:
            a = np.array([people[i].x, people[i].y])
            b = np.array([people[j].x, people[j].y])
            n = max(2, int(np.ceil(np.hypot(*(b - a)) / spacing)) + 1)
            t = np.linspace(0.0, 1.0, n)[:, None]
            walls.append(a + t * (b - a))
    return np.concatenate(walls) if walls else np.zeros((0, 2))
