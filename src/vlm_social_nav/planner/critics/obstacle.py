"""Obstacle critic (C_obst, paper eq. 1): clearance of the footprint along the candidate's path.

The path priced is the candidate's rollout over the horizon and, from its end, two straight
continuations, each `lookahead_length - |v| * horizon` long (empty for a fast candidate) and
never longer than the distance to the goal, where the robot will stop: one along the end
heading, one toward the goal (along the free-space path when `follow_path`). Like Fox et al.'s
dist(v, w) this looks as far whatever the speed, so creeping slowly toward an obstacle, or
turning on the spot, never looks cheaper than turning away from it; pricing the way to the goal
as well keeps a robot that approaches a gap at an angle aiming for the gap rather than veering
along the wall.

clearance_j = distance(p_j, nearest point) - radius - safety_margin - step_j / 2   [m]
    (step_j: path length between rollout samples; the path between two samples stays within
    step / 2 of one of them, so a positive clearance holds for the continuous path; the
    continuations, which only price and never veto, go without that margin)
ramp(path) = clip(1 - min_j clearance_j / obstacle_influence, 0, 1)
price(continuation) = ramp, or 1 + (1 - free / lookahead_length) in [1, 2] when it runs into an
    obstacle after `free` metres: among blocked directions the one that stays free longest is
    cheapest, which turns a robot facing a wall toward open space
C_obst = max(ramp(rollout), min(price(heading continuation), price(goal continuation)))
    and, when `follow_path` and a free-space path is known, at least ramp(walls along the goal
    continuation): a narrow passage on the way (a door) is priced for every candidate alike

Inadmissible (inf):
- colliding: a sample of the horizon's rollout has clearance_j < 0 (decided exactly);
  inside the margin (the robot already stands closer than radius + safety_margin + step / 2
  to a point, or closer than its people margin to a person: a person stepped up, a turn swung
  it near a wall), a sample may not come closer than the robot is now, and never closer than
  radius + step / 2 (contact stays vetoed): a rollout may not go deeper, but may leave.
  Without this relief every candidate is vetoed there and the robot cannot back out of its
  margin.
  People who will come closer whatever the robot does (walking into a robot that brakes)
  veto only the candidates that end up closer to them than the hardest straight braking
  does: what the robot cannot avoid is not its choice, and braking stays admissible;
- braking (classic DWA admissibility, `braking_check`): the distance needed to stop, one
  control period at v then full braking, |v| dt + v^2 / (2 max_accel), exceeds the free path
  length: up to the sample before the first colliding one along the rollout and the heading
  continuation, or, when none collides, that whole path plus its end clearance. Inside the
  rollout the collision veto implies it, so it binds only when the stop is longer than the
  rollout (short horizons, strong robots).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from pydantic import Field

from vlm_social_nav.planner import distance as distances
from vlm_social_nav.planner.critics.base import Critic, CriticConfig, PlanContext, register_critic
from vlm_social_nav.planner.distance import ObstacleField
from vlm_social_nav.planner.rollout import Trajectories, slowest

if TYPE_CHECKING:
    from vlm_social_nav.planner.config import DWAConfig
    from vlm_social_nav.planner.navigation import NavigationFunction


class ObstacleConfig(CriticConfig):
    """The weight is the paper's beta (eq. 1; `DWAConfig(beta=...)` sets it). The ramp's
    `obstacle_influence` is `DWAConfig`'s: it also caps the shared distance field."""

    lookahead: float | None = Field(
        None,
        gt=0,
        description="shortest path along which the critic looks, whatever the speed (the "
        "rollout continued straight); None: max_speed * horizon [m]",
    )
    lookahead_samples: int = Field(
        12, ge=1, le=1000, description="samples on each straight continuation [-]"
    )
    braking_check: bool = Field(
        True,
        description="classic DWA admissibility: the stopping distance must fit in the free space",
    )
    follow_path: bool = Field(
        True,
        description="aim the goal continuation along the free-space path and price the narrow "
        "passages on it (else the straight line to the goal); whether or not the path critic "
        "is listed",
    )

    def lookahead_length(self, config: DWAConfig) -> float:
        """`lookahead`, or the farthest the robot can drive in the horizon [m]."""
        if self.lookahead is not None:
            return self.lookahead
        return config.limits.max_speed * config.steps * config.dt


@register_critic("obstacle")
class ObstacleCritic(Critic):
    config_type = ObstacleConfig
    config: ObstacleConfig

    def score(self, trajectories: Trajectories) -> np.ndarray:
        from vlm_social_nav.planner import kernels  # numba: imported by the first plan

        ctx = self.context
        cfg = ctx.config
        own = self.config
        if not ctx.has_obstacles() and not ctx.people:  # nothing to hit, nothing to brake for
            return np.zeros(len(trajectories))
        lookahead = own.lookahead_length(cfg)
        steps, extra = trajectories.steps, own.lookahead_samples
        speed = np.abs(trajectories.v)
        step = speed * cfg.dt  # (K,) path length between rollout samples [m]
        horizon_length = step * steps
        # never look past the goal: the robot stops there
        to_goal = np.hypot(ctx.goal[0] - trajectories.x[:, -1], ctx.goal[1] - trajectories.y[:, -1])
        continuation = np.minimum(np.maximum(lookahead - horizon_length, 0.0), to_goal)
        step_c = continuation / extra

        # samples: the rollout (K, T) and two straight continuations (K, extra) from its end,
        # along the end heading and toward the goal (directions: their cos, sin)
        heading = trajectories.theta[:, -1:]
        bearing = ctx.end_goal_bearing(own.follow_path)[:, None]
        directions = np.concatenate(
            [np.cos(heading), np.sin(heading), np.cos(bearing), np.sin(bearing)], axis=1
        )
        box = kernels.sample_box(trajectories.x, trajectories.y, directions, step_c, extra)
        field = ctx.obstacle_field(box[:2], box[2:])
        base = cfg.limits.radius + cfg.safety_margin
        # (K,) collision threshold of each rollout sample [m]: base + step / 2, or, inside
        # that margin now, the current distance (not deeper), never below contact + step / 2
        here = _distance_here(ctx, field, base + 0.5 * float(step.max()))
        threshold = np.maximum(cfg.limits.radius + 0.5 * step, np.minimum(base + 0.5 * step, here))
        # the rollout's clearances (exact within the grid's error of the threshold), which
        # candidates collide, and the least (K,) along each rollout
        clearance, inadmissible, least = rollout_clearance(trajectories, threshold, field)
        near = people_in_reach(ctx) if ctx.people else np.zeros(0, dtype=int)
        if len(near):  # each pose against each person's predicted body at the same step
            least_people = people_least_clearance(ctx, trajectories, near)
            brake = _hardest_straight_braking(trajectories)
            floor = min(-people_relief(ctx, near), float(least_people[brake]))
            inadmissible |= least_people < floor
            np.minimum(least, least_people, out=least)
        nav = ctx.navigation() if own.follow_path else None
        # the rest prices, row by row, so only the admissible candidates (a vetoed one's cost
        # is inf whatever it would be): in clutter most are vetoed by now
        cost = np.full(len(trajectories), np.inf)
        keep = np.flatnonzero(~inadmissible)
        if len(keep) == 0:
            return cost
        # the continuations only price, so no sampling margin there; with `nav`, the walls
        # along the goal continuation too (below)
        walls, walls_box = _structure(nav)
        grid = field.grid if field.grid is not None else np.zeros(0)
        clearance_h, clearance_g, walls_least = kernels.continuation_clearances(
            trajectories.x[:, -1], trajectories.y[:, -1], directions, step_c, keep, extra,
            grid, field.origin[0], field.origin[1], 1.0 / field.resolution, field.shape[1],
            field.cap, base, people_ahead(ctx, near), walls, walls_box,
        )  # fmt: skip
        along = (horizon_length[keep], step_c[keep], cfg.obstacle_influence, lookahead)
        ahead_g = kernels.continuation_costs(clearance_g, *along)
        ahead = np.minimum(kernels.continuation_costs(clearance_h, *along), ahead_g)
        if nav is not None:
            # The way to the goal is known: a narrow passage between walls on it (a door) is
            # priced for every candidate alike; otherwise, with the cheaper of the two
            # continuations counting, facing away from a door looks cheaper than going
            # through it and the robot turns away. Walls only (the grid's structure, people
            # left out: a person is the other critics' and the advice's business).
            passage = _ramp(walls_least, cfg.obstacle_influence)
            ahead = np.maximum(ahead, passage)
        cost[keep] = np.maximum(_ramp(least[keep], cfg.obstacle_influence), ahead)

        if own.braking_check:
            # Within the rollout the collision veto already implies the braking rule; only
            # a stop longer than the rollout needs the continuation.
            stop_distance = step + speed**2 / (2.0 * cfg.limits.max_accel)
            long_kept = np.flatnonzero(stop_distance[keep] > horizon_length[keep] + 1e-12)
            if len(long_kept):
                long_stop = keep[long_kept]
                rollout = clearance[long_stop]
                if len(near):
                    rows = trajectories.subset(long_stop)
                    np.minimum(rollout, people_clearance_samples(ctx, rows, near), out=rollout)
                path = np.concatenate([rollout, clearance_h[long_kept]], axis=1)
                free = _free_length(path, step[long_stop], step_c[long_stop], steps, field.error)
                inadmissible[long_stop] |= stop_distance[long_stop] > free
        return np.where(inadmissible, np.inf, cost)


def people_in_reach(ctx: PlanContext) -> np.ndarray:
    """Indices of the people close enough to the rollout that their clearance can be below
    `obstacle_influence` (the others change neither a veto nor a cost)."""
    cfg = ctx.config
    tracks = ctx.people_tracks()
    stds = np.array([person.position_std for person in ctx.people])
    speeds = np.hypot(tracks[:, 2], tracks[:, 3])
    most_v = float(np.max(np.abs(ctx.trajectories.v)))
    margins = cfg.safety_margin + cfg.people_margin + stds + 0.5 * (most_v + speeds) * cfg.dt
    return np.flatnonzero(ctx.people_least_gap() <= cfg.obstacle_influence + margins)


def _distance_here(ctx: PlanContext, field: ObstacleField, outside: float) -> float:
    """Distance [m] from the robot's position to the nearest point: the grid's answer where it
    is surely beyond `outside` (then only "outside the margin" matters), else the exact one
    (also where the grid's box, the rollout's, leaves the robot's position out)."""
    x, y = ctx.state.x, ctx.state.y
    if field.grid_covers(x, y):
        grid = float(field.distance_xy(np.array([x]), np.array([y]))[0])
        if grid >= outside + field.error:
            return grid
    return field.exact_point(x, y)


def _hardest_straight_braking(trajectories: Trajectories) -> int:
    """Index of the candidate with the speed nearest 0 and, among those, the turn nearest 0."""
    row = slowest(trajectories.v)
    return int(row[np.argmin(np.abs(trajectories.w[row]))])


def people_relief(ctx: PlanContext, near: np.ndarray) -> float:
    """How far [m] the robot stands inside its margin from the people `near` now (0 outside;
    at most safety_margin + people_margin, so bodies never touch): see the module docstring."""
    cfg = ctx.config
    tracks = ctx.people_tracks()[near]
    gap = np.sqrt((tracks[:, 0] - ctx.state.x) ** 2 + (tracks[:, 1] - ctx.state.y) ** 2)
    gap -= tracks[:, 4] + cfg.limits.radius  # body to body
    margin = cfg.safety_margin + cfg.people_margin
    return float(min(max(margin - gap.min(), 0.0), margin))


def _body(ctx: PlanContext, p: int) -> float:
    """The clearance threshold of person p without the sampling margin [m]."""
    cfg = ctx.config
    person = ctx.people[p]
    return (
        cfg.limits.radius + cfg.safety_margin + cfg.people_margin + person.radius
        + person.position_std
    )  # fmt: skip


def people_least_clearance(
    ctx: PlanContext, trajectories: Trajectories, near: np.ndarray
) -> np.ndarray:
    """(K,) each candidate's least clearance [m] from the people `near` over the horizon:
    the pose at step k against each person's centre predicted at step k,

        clearance = |p_k - c_k| - radius - person radius - safety_margin - people_margin
            - position_std - (|v| + person speed) dt / 2

    The last term is the sampling margin with people: between two samples robot and person
    move at most (|v| + speed) dt relative to each other, so a positive clearance at the
    samples holds for the continuous motion. It and the rest are constant along a
    candidate, so the least clearance is sqrt(min_k |p_k - c_k|^2) less them: squared
    distances in float32 relative to the robot (exact to about 1e-6 m within the few metres
    of a rollout), one square root per candidate, no grid.
    """
    x, y = ctx.relative_rollout()
    centres = ctx.people_centres()[near]
    tracks = ctx.people_tracks()[near]
    from vlm_social_nav.planner import kernels  # numba: imported by the first plan

    return kernels.people_least_clearance(
        x,
        y,
        (centres[:, :, 0] - ctx.state.x).astype(np.float32),
        (centres[:, :, 1] - ctx.state.y).astype(np.float32),
        np.array([_body(ctx, p) for p in near]),
        np.abs(trajectories.v),
        np.hypot(tracks[:, 2], tracks[:, 3]),
        ctx.config.dt,
    )


def people_clearance_samples(
    ctx: PlanContext, trajectories: Trajectories, near: np.ndarray
) -> np.ndarray:
    """(K, T) the clearances of `people_least_clearance` at every sample (float64)."""
    cfg = ctx.config
    centres = ctx.people_centres()
    speed = np.abs(trajectories.v)
    out = np.full(trajectories.x.shape, np.inf)
    for p in near:
        distance = _distance(trajectories.x - centres[p, :, 0], trajectories.y - centres[p, :, 1])
        person_speed = float(np.hypot(*ctx.people_tracks()[p, 2:4]))
        distance -= (_body(ctx, p) + 0.5 * (speed + person_speed) * cfg.dt)[:, None]
        np.minimum(out, distance, out=out)
    return out


def people_ahead(ctx: PlanContext, near: np.ndarray) -> np.ndarray:
    """(P, 3) the people `near` as the continuations see them: x, y where each is predicted
    at the horizon's end [m] and the clearance threshold `_body` [m] (the continuations only
    price: no sampling margin); (0, 3) for nobody."""
    if len(near) == 0:
        return np.zeros((0, 3))
    centres = ctx.people_centres()
    out = np.empty((len(near), 3))
    out[:, :2] = centres[near, -1]
    out[:, 2] = [_body(ctx, p) for p in near]
    return out


def _distance(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """sqrt(dx^2 + dy^2), in place on dx: np.hypot is about 7x slower here (it guards
    against overflow, which distances of a few metres never reach)."""
    dx *= dx
    dy *= dy
    dx += dy
    return np.sqrt(dx, out=dx)


def _ramp(clearance: np.ndarray, influence: float) -> np.ndarray:
    """clip(1 - clearance / influence, 0, 1): 0 far from everything, 1 at contact."""
    return np.minimum(np.maximum(1.0 - clearance / influence, 0.0), 1.0)


def _free_length(
    clearance: np.ndarray, step: np.ndarray, step_c: np.ndarray, steps: int, error: float
) -> np.ndarray:
    """(k,) free path length [m]: up to the sample before the first with clearance < 0, or,
    when none is hit, the whole path plus the end sample's clearance (less the grid error):
    a disc of that radius around the end is free, and any rest of the stop lies inside it.

    Sample j < steps lies at (j + 1) * step on the rollout, sample j >= steps at
    steps * step + (j - steps + 1) * step_c on the continuation.
    """
    hit = clearance < 0.0  # exact on the rollout, within field.error on the continuation
    first = np.argmax(hit, axis=1)
    on_rollout = first < steps
    before = np.where(on_rollout, first * step, steps * step + (first - steps) * step_c)
    extra = clearance.shape[1] - steps
    whole = steps * step + extra * step_c + np.maximum(clearance[:, -1] - error, 0.0)
    return np.where(hit.any(axis=1), before, whole)


def rollout_clearance(
    trajectories: Trajectories, threshold: np.ndarray, field: ObstacleField
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(K, T) the rollout samples' clearances from `threshold` (K,), (K,) True where one
    collides (decided exactly), (K,) each rollout's least clearance (after the refinement).

    A cloud the grid holds, of at most `distance.LOCAL_TREE_POINTS` points (read at the
    call, so a test can lower it): one compiled loop
    (`kernels.rollout_clearance`, brute force for the exact distances). Otherwise the grid's
    clearances, refined by the field's tree (`_colliding`). Both decide every collision
    exactly and give admissible candidates the same clearances."""
    from vlm_social_nav.planner import kernels  # numba: imported by the first plan

    x, y = trajectories.x, trajectories.y
    if field.grid is not None and len(field.points) <= distances.LOCAL_TREE_POINTS:
        clearance = np.empty(x.shape, order="F")
        colliding, least, exact = kernels.rollout_clearance(
            x, y, field.grid, field.origin[0], field.origin[1], 1.0 / field.resolution,
            field.shape[1], threshold, field.error, np.ascontiguousarray(field.points),
            field.cap, clearance,
        )  # fmt: skip
        field.exact_queries += exact
        return clearance, colliding, least
    clearance = field.distance_xy(x, y, in_box=True)
    clearance -= threshold[:, None]
    colliding, least = _colliding(clearance, x, y, threshold, field)
    return clearance, colliding, least


def _structure(nav: NavigationFunction | None) -> tuple[np.ndarray, np.ndarray]:
    """The navigation grid's structure clearance, flat, and its box (lo_x, lo_y, cell, nx,
    ny), as `kernels.continuation_clearances` reads them; empty without `nav`."""
    if nav is None:
        return np.zeros(0), np.zeros(5)
    box = np.array([nav.lo[0], nav.lo[1], nav.cell, *nav.shape])
    return np.ascontiguousarray(nav.clearance).ravel(), box


def _colliding(
    clearance: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    threshold: np.ndarray,
    field: ObstacleField,
) -> tuple[np.ndarray, np.ndarray]:
    """(K,) True where a rollout sample has a negative exact clearance, and (K,) each
    candidate's least clearance along the rollout after the refinement.

    The grid decides where it can; the tree answers only the undecided samples (within the
    grid's error of 0) of candidates that are not surely colliding already (a sample below
    -error), in two rounds: first each candidate's undecided sample of least grid clearance
    (the likeliest to collide), then the other undecided samples of the candidates still
    admissible. Refined clearances are written back in place: exact for every sample of an
    admissible candidate within the grid's error of its threshold; a colliding candidate's
    other samples may keep their grid values (it is vetoed, so they price nothing). Only the
    rows whose least clearance lies within the error have undecided samples: a row with a
    sample below -error is surely colliding, one whose least is above +error is surely free.
    """
    error = field.error
    least = clearance.min(axis=1)
    colliding = least < -error
    open_rows = np.flatnonzero(np.abs(least) <= error)
    if len(open_rows):
        sub = clearance[open_rows]  # (k, T), every sample >= -error
        local, cols = np.nonzero(sub <= error)
        rows = open_rows[local]  # sorted, as np.nonzero's rows are
        values = sub[local, cols]
        exact_at = field.exact_batch(x[rows, cols], y[rows, cols])
        # round 1: per candidate, its first undecided sample of least clearance (rows are
        # sorted: each candidate's samples are one block)
        first = np.flatnonzero(np.r_[True, rows[1:] != rows[:-1]])
        row_least = np.minimum.reduceat(values, first)
        lowest = np.flatnonzero(values == np.repeat(row_least, np.diff(np.r_[first, len(rows)])))
        pick = lowest[np.r_[True, rows[lowest[1:]] != rows[lowest[:-1]]]]
        exact = exact_at(pick) - threshold[rows[pick]]
        clearance[rows[pick], cols[pick]] = exact
        colliding[rows[pick[exact < 0.0]]] = True
        # round 2: the rest of the candidates not found colliding
        rest = ~colliding[rows]
        rest[pick] = False
        rest = np.flatnonzero(rest)
        exact = exact_at(rest) - threshold[rows[rest]]
        clearance[rows[rest], cols[rest]] = exact
        colliding[rows[rest[exact < 0.0]]] = True
        least[open_rows] = clearance[open_rows].min(axis=1)
    return colliding, least
