"""Proxemics critic: personal space around each tracked person and group space between the
members of a group, evaluated on the candidates' poses against the people's predicted centres
at the same steps. Zero without people (a planner without tracks scores as before).

Personal space (Kirby 2010, "Social Robot Navigation", CMU thesis, sec. 5: an asymmetric
Gaussian, longer in front of a walking person along the velocity):
    sigma_front = max(front_per_speed * speed, sigma_min)   (Kirby: max(2 v, 0.5) m)
    sigma_rear  = rear_ratio * sigma_front                   (Kirby: sigma_front / 2)
    sigma_side  = side_ratio * sigma_front                   (Kirby: 2/3 sigma_front)
    cost = exp(-(a^2 / (2 sigma_a^2) + s^2 / (2 sigma_side^2)))
with (a, s) the offset from the person along and across its direction of walking, sigma_a the
front sigma where a > 0, the rear one behind. Kirby's offset runs between centres (a point
robot); here it is scaled to the gap between the robot's disc and the person's body, so the
cost is 1 at contact and a larger person or robot keeps the same space around its body. A
standing person (speed < `groups.standing_speed`) has no direction the tracks can tell: a
circle of sigma_min (0.5 m, which is also Nav2's social costmap proxemic layer's default
covariance 0.25 m^2, social_navigation_layers).

Group space (planner.groups finds the groups): for each linked pair of a group, the segment
between the two predicted centres (for a standing group the o-space of its F-formation lies
between the members; for people walking abreast, the joint region moves with them):
    cost = exp(-g^2 / (2 group_sigma^2)),  g = distance from the robot's disc to the segment
and a candidate whose disc comes within `group_margin` of a segment (it would pass between
the members) is inadmissible, as long as some candidate keeps out of every group's space: then
a way around exists in this window (or waiting does); when every candidate crosses, crossing is
priced (1 + the depth of the crossing, in [1, 2]) instead of vetoed, so the group never leaves
the planner without a command of its own (the obstacle critic and the safe stop still keep it
off the bodies). The judge counts any pass between members as a failure, so between is never
cheaper than around.

C_prox = max over steps, people and group segments of those costs, about [0, 1].
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from vlm_social_nav.planner.critics.base import Critic, CriticConfig, register_critic, weight_field
from vlm_social_nav.planner.groups import Group, GroupConfig
from vlm_social_nav.planner.rollout import Trajectories


class ProxemicsConfig(CriticConfig):
    """The weight (0.7) was measured, not derived: a robot driving at a standing pair in
    corridors 4, 5 and 7 m wide (pairs 0.8, 1.1 and 1.4 m between bodies, 9 scenes) went
    around all 9 at 0.7 and 0.6, and stopped in front of 4 at 0.8 and of all at 1.0 (the
    personal space of the members outweighed the progress of the way around it)."""

    weight: float = weight_field(0.7)
    sigma_min: float = Field(
        0.5,
        gt=0,
        allow_inf_nan=False,
        description="least front sigma of the personal space, and a standing person's sigma "
        "(Kirby 2010: 0.5 m; Nav2 social layers: covariance 0.25 m^2) [m]",
    )
    front_per_speed: float = Field(
        2.0,
        ge=0,
        allow_inf_nan=False,
        description="front sigma per speed of walking (Kirby 2010: sigma_front = 2 v) [s]",
    )
    rear_ratio: float = Field(
        0.5, gt=0, allow_inf_nan=False, description="rear sigma / front sigma (Kirby 2010) [-]"
    )
    side_ratio: float = Field(
        2.0 / 3.0,
        gt=0,
        allow_inf_nan=False,
        description="side sigma / front sigma (Kirby 2010: 2/3) [-]",
    )
    group_sigma: float = Field(
        0.5,
        gt=0,
        allow_inf_nan=False,
        description="sigma of the group space around the segments between members: as a "
        "standing member's own (sigma_min) [m]",
    )
    group_margin: float = Field(
        0.2,
        ge=0,
        allow_inf_nan=False,
        description="a candidate whose disc comes within this of a segment between two "
        "members passes between them: inadmissible while a way around exists [m]",
    )
    cutoff: float = Field(
        0.01,
        gt=0,
        lt=1,
        allow_inf_nan=False,
        description="people whose space costs less than this everywhere within reach are "
        "skipped (at 3 sigma the Gaussian is 0.011) [-]",
    )
    v_rows: int = Field(
        5,
        ge=2,
        le=1000,
        description="personal space is evaluated on this many rows of the v x w grid (the "
        "window's least and most v and evenly between) and linear in v between them: along "
        "a w column the poses are linear in v and the window spans only 2 max_accel dt "
        "(0.06 m/s: 0.15 m at the horizon's end, rows <= 0.04 m apart); a grid with at "
        "most this many rows, or candidates that are no grid, are evaluated everywhere [-]",
    )
    groups: GroupConfig = Field(
        default_factory=GroupConfig, description="when tracks form a group (planner.groups)"
    )


@register_critic("proxemics")
class ProxemicsCritic(Critic):
    config_type = ProxemicsConfig
    config: ProxemicsConfig

    def score(self, trajectories: Trajectories) -> np.ndarray:
        ctx = self.context
        if not ctx.people:
            return np.zeros(len(trajectories))
        own = self.config
        grid = _grid_levels(trajectories.candidates)
        if grid is None or len(grid[0]) <= own.v_rows:
            cost = self._personal_space(trajectories)
        else:  # on `v_rows` rows of the grid, linear in v between them
            v_levels, n_w = grid
            rows = np.unique(np.linspace(0, len(v_levels) - 1, own.v_rows).round().astype(int))
            index = (rows[:, None] * n_w + np.arange(n_w)).ravel()
            evaluated = self._personal_space(trajectories.subset(index))
            cost = _interpolate_rows(evaluated.reshape(len(rows), n_w), v_levels[rows], v_levels)
        groups = ctx.groups(own.groups)
        if not groups:
            return cost
        return self._group_space(trajectories, groups, cost)

    def _personal_space(self, trajectories: Trajectories) -> np.ndarray:
        """(K,) the most personal-space cost along each rollout (module docstring)."""
        ctx, own = self.context, self.config
        radius = ctx.config.limits.radius
        tracks = ctx.people_tracks()
        centres = ctx.people_centres()
        x, y = trajectories.x, trajectories.y
        speeds = np.hypot(tracks[:, 2], tracks[:, 3])
        fronts = np.maximum(own.front_per_speed * speeds, own.sigma_min)
        # beyond sqrt(2 ln(1 / cutoff)) of its largest sigma a person costs below the cutoff
        reach = np.sqrt(2.0 * np.log(1.0 / own.cutoff)) * fronts
        cost = np.zeros(len(trajectories))
        near = np.flatnonzero(ctx.people_least_gap() <= reach)
        if len(near) == 0:
            return cost
        walking = speeds[near] >= own.groups.standing_speed
        headings = np.zeros((len(near), 2))
        headings[walking] = tracks[near][walking, 2:4] / speeds[near][walking, None]
        sigmas = np.stack(
            [fronts[near], own.rear_ratio * fronts[near], own.side_ratio * fronts[near]], axis=1
        )
        from vlm_social_nav.planner import kernels  # numba: imported by the first plan

        least = kernels.personal_space_exponents(
            x, y, np.ascontiguousarray(centres[near, :, 0]),
            np.ascontiguousarray(centres[near, :, 1]), radius, tracks[near, 4], walking,
            headings, sigmas, 2.0 * own.sigma_min**2,
        )  # fmt: skip
        # the least exponent along a rollout is its most cost: one exp per candidate
        for exponent in least:
            np.maximum(cost, np.exp(-exponent), out=cost)
        return cost

    def _group_space(
        self, trajectories: Trajectories, groups: tuple[Group, ...], cost: np.ndarray
    ) -> np.ndarray:
        """`cost` with the group space: priced around the segments between members, vetoed
        (or, when every candidate crosses, priced 1 + depth) between them."""
        ctx, own = self.context, self.config
        radius = ctx.config.limits.radius
        centres = ctx.people_centres()
        x, y = trajectories.x, trajectories.y
        nearest = np.full(len(trajectories), np.inf)  # least distance disc -> segment [m]
        for group in groups:
            for i, j in group.edges:
                distance = _segment_distance(x, y, centres[i], centres[j]).min(axis=1)
                np.minimum(nearest, distance - radius, out=nearest)
        gap = np.maximum(nearest, 0.0)
        cost = np.maximum(cost, np.exp(-(gap * gap) / (2.0 * own.group_sigma**2)))
        depth = np.maximum(own.group_margin - nearest, 0.0)  # intrusion past the margin [m]
        crossing = depth > 0.0
        if crossing.all():  # no way around in this window: price it
            return np.maximum(cost, 1.0 + np.minimum(depth / (own.group_margin + radius), 1.0))
        return np.where(crossing, np.inf, cost)


def _grid_levels(candidates: np.ndarray) -> tuple[np.ndarray, int] | None:
    """(the grid's increasing v levels, the number of w per level) when the candidates are a
    v-major grid with the same w column at every level (the planner's); else None."""
    v, w = candidates[:, 0], candidates[:, 1]
    n_w = int(np.argmax(v != v[0])) if np.any(v != v[0]) else len(v)
    if n_w == 0 or len(v) % n_w:
        return None
    v_grid, w_grid = v.reshape(-1, n_w), w.reshape(-1, n_w)
    levels = v_grid[:, 0]
    if not (np.all(v_grid == levels[:, None]) and np.all(w_grid == w_grid[0])):
        return None
    if len(levels) > 1 and not np.all(np.diff(levels) > 0):
        return None
    return levels, n_w


def _interpolate_rows(values: np.ndarray, at: np.ndarray, levels: np.ndarray) -> np.ndarray:
    """(len(levels) * W,) rows `values` (M, W) known at the increasing `at` (M,), linear in
    between, at every level (exact at the known ones)."""
    j = np.clip(np.searchsorted(at, levels, side="right") - 1, 0, len(at) - 2)
    t = ((levels - at[j]) / (at[j + 1] - at[j]))[:, None]
    return ((1.0 - t) * values[j] + t * values[j + 1]).ravel()


def _segment_distance(x: np.ndarray, y: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(K, T) distance from the poses (x, y) to the segment a(t) b(t); a, b: (T, 2) centres."""
    ax, ay = a[:, 0], a[:, 1]
    ex, ey = b[:, 0] - ax, b[:, 1] - ay
    length2 = np.maximum(ex * ex + ey * ey, 1e-12)
    s = np.clip(((x - ax) * ex + (y - ay) * ey) / length2, 0.0, 1.0)
    dx, dy = x - ax - s * ex, y - ay - s * ey
    return np.sqrt(dx * dx + dy * dy)
