"""The planner's inner loops, compiled: plain loops over candidates and samples (numba).

The obstacle critic asks the same few questions of tens of thousands of rollout samples in
every plan. Written as numpy expressions each question is a dozen array passes of about 10 us
each, and that overhead, not the arithmetic, was most of a plan's time (docs/planner.md,
"Speed"). Here each is one loop, compiled once by numba (`cache=True`: to the package's
`__pycache__`, so later processes load it in milliseconds). Every loop computes exactly what
the numpy expressions before it did, operation for operation in the same order and the same
precision (float64, float32 where they were), so the planner's commands are unchanged bit for
bit (tested against the numpy formulas and a brute-force reference).

Imports numpy and numba only. The critics import this module inside the functions that call
it, so importing the planner does not import numba (about 0.45 s); the first plan does.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


def _nearest(x: float, y: float, points: np.ndarray, cap: float) -> float:
    """Distance [m] from (x, y) to the nearest of `points` (N, 2), capped at `cap`: the
    squares compared, one square root (`nearest_distance_brute`'s arithmetic)."""
    best = np.inf
    for j in range(points.shape[0]):
        dx = x - points[j, 0]
        dy = y - points[j, 1]
        squared = dx * dx + dy * dy
        if squared < best:
            best = squared
    return min(math.sqrt(best), cap)


def _grid_value(
    grid: np.ndarray, x: float, y: float, origin_x: float, origin_y: float, inverse_cell: float,
    columns: int,
) -> float:
    """The distance grid's value at (x, y) in its box (`ObstacleField.distance_xy` with
    `in_box`): cell (int((x - origin_x) / h), int((y - origin_y) / h)) of the flat `grid`,
    `columns` cells per row."""
    u = np.int32((x - origin_x) * inverse_cell)
    w = np.int32((y - origin_y) * inverse_cell)
    return grid[u * columns + w]


def rollout_clearance(
    x: np.ndarray,
    y: np.ndarray,
    grid: np.ndarray,
    origin_x: float,
    origin_y: float,
    inverse_cell: float,
    columns: int,
    threshold: np.ndarray,
    error: float,
    points: np.ndarray,
    cap: float,
    clearance: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Clearances of the rollout samples (x, y) (K, T) against their row's `threshold`
    (K,), written into `clearance` (K, T); returns (colliding (K,), least (K,), the number
    of exact distances computed).

    A sample's clearance is first the distance grid's value (`_grid_value`) less the
    threshold. The grid is within `error` of the truth, so a
    row with a sample below -error surely collides and one whose least is above +error surely
    does not; in the rows between, every sample within `error` of 0 gets its exact distance
    (brute force over `points`, capped at `cap`, as `nearest_distance_brute`), so a row
    collides exactly when an exact clearance is below 0. `least` is each row's least
    clearance after that: exact wherever a sample of an admissible row was within `error`.
    A row's sample of least grid clearance is tried first, and a row stops at its first
    exact collision (its other samples may keep their grid values: it is vetoed, so they
    price nothing).
    """
    rows, steps = x.shape
    least = np.full(rows, np.inf)
    for k in range(steps):
        for i in range(rows):
            cell = _grid_value(grid, x[i, k], y[i, k], origin_x, origin_y, inverse_cell, columns)
            value = cell - threshold[i]
            clearance[i, k] = value
            if value < least[i]:
                least[i] = value
    colliding = np.zeros(rows, dtype=np.bool_)
    exact = 0
    for i in range(rows):
        if least[i] < -error:
            colliding[i] = True
            continue
        if least[i] > error:
            continue
        # the sample of least grid clearance first (the likeliest to collide), then, if the
        # row is still free, every other one within the error: all exact in a free row
        first = 0
        for k in range(steps):
            if clearance[i, k] < clearance[i, first]:
                first = k
        value = _nearest(x[i, first], y[i, first], points, cap) - threshold[i]
        clearance[i, first] = value
        exact += 1
        colliding[i] = value < 0.0
        for k in range(steps):
            if colliding[i]:
                break
            if k != first and clearance[i, k] <= error:
                value = _nearest(x[i, k], y[i, k], points, cap) - threshold[i]
                clearance[i, k] = value
                exact += 1
                colliding[i] = value < 0.0
        row_least = np.inf
        for k in range(steps):
            row_least = min(row_least, clearance[i, k])
        least[i] = row_least
    return colliding, least, exact


def people_least_clearance(
    x: np.ndarray,
    y: np.ndarray,
    centres_x: np.ndarray,
    centres_y: np.ndarray,
    margins: np.ndarray,
    speed: np.ndarray,
    speeds: np.ndarray,
    dt: float,
) -> np.ndarray:
    """(K,) each rollout's least clearance from the people: x, y (K, T) float32 relative to
    the robot, each person p's predicted centres centres_x[p], centres_y[p] (T,) float32 in
    the same frame, margins[p] their clearance threshold without the sampling margin, speed
    (K,) the candidates' |v|, speeds[p] the people's: sqrt(min_k |p_k - c_k|^2) (the squares
    in float32) less margins[p] + 0.5 (speed + speeds[p]) dt, least over the people."""
    rows, steps = x.shape
    least = np.full(rows, np.inf)
    for p in range(centres_x.shape[0]):
        nearest = np.full(rows, np.float32(np.inf))
        for k in range(steps):
            cx = centres_x[p, k]
            cy = centres_y[p, k]
            for i in range(rows):
                dx = x[i, k] - cx
                dy = y[i, k] - cy
                squared = dx * dx + dy * dy
                if squared < nearest[i]:
                    nearest[i] = squared
        for i in range(rows):
            distance = math.sqrt(np.float64(nearest[i]))
            distance -= margins[p] + 0.5 * (speed[i] + speeds[p]) * dt
            if distance < least[i]:
                least[i] = distance
    return least


def continuation_clearances(
    x_end: np.ndarray,
    y_end: np.ndarray,
    directions: np.ndarray,
    step_c: np.ndarray,
    rows: np.ndarray,
    samples: int,
    grid: np.ndarray,
    origin_x: float,
    origin_y: float,
    inverse_cell: float,
    columns: int,
    cap: float,
    base: float,
    people: np.ndarray,
    walls: np.ndarray,
    walls_box: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The clearances along the two straight continuations of the candidates `rows`:
    returns (heading (k, samples), goal (k, samples), walls (k,)).

    From the end (x_end, y_end) of each row, along directions[row, 0:2] (cos, sin of the end
    heading) and directions[row, 2:4] (of the bearing to the goal), sample s = 1 ... samples
    lies at x_end + (step_c s) cos. Its clearance is the distance grid's value
    (`_grid_value`; `cap` where `grid` is empty) less `base`, and no more than
    the least over `people` (rows x, y, threshold: where each is predicted at the horizon's
    end) of the distance less the threshold. `walls`: along the goal continuation, the least
    of the navigation grid's structure clearance (`NavigationFunction.structure_clearance`:
    `walls` flat, box (lo_x, lo_y, cell, nx, ny) in `walls_box`, inf outside it) less
    `base`; inf when `walls` is empty.
    """
    count = rows.shape[0]
    heading = np.empty((count, samples))
    goal = np.empty((count, samples))
    walls_least = np.full(count, np.inf)
    has_grid = grid.shape[0] > 0
    has_walls = walls.shape[0] > 0
    walls_columns = np.intp(walls_box[4])
    for n in range(count):
        r = rows[n]
        for c in range(2):
            out = heading if c == 0 else goal
            cos_c = directions[r, 2 * c]
            sin_c = directions[r, 2 * c + 1]
            for s in range(samples):
                along = step_c[r] * (s + 1)
                px = x_end[r] + along * cos_c
                py = y_end[r] + along * sin_c
                if has_grid:
                    cell = _grid_value(grid, px, py, origin_x, origin_y, inverse_cell, columns)
                    value = cell - base
                else:
                    value = cap - base
                for p in range(people.shape[0]):
                    dx = px - people[p, 0]
                    dy = py - people[p, 1]
                    person = math.sqrt(dx * dx + dy * dy) - people[p, 2]
                    if person < value:
                        value = person
                out[n, s] = value
                if c == 1 and has_walls:
                    fx = (px - walls_box[0]) / walls_box[2]
                    fy = (py - walls_box[1]) / walls_box[2]
                    if 0.0 <= fx < walls_box[3] and 0.0 <= fy < walls_box[4]:
                        wall = walls[np.intp(fx) * walls_columns + np.intp(fy)] - base
                        if wall < walls_least[n]:
                            walls_least[n] = wall
    return heading, goal, walls_least


def continuation_costs(
    clearance: np.ndarray,
    horizon_length: np.ndarray,
    step: np.ndarray,
    influence: float,
    lookahead: float,
) -> np.ndarray:
    """(k,) price of each straight continuation (k, samples): the clearance ramp
    clip(1 - least / influence, 0, 1) if it stays free (no sample below 0), else
    1 + the share of the look-ahead lost before it runs into something,
    2 - min((horizon_length + step j) / lookahead, 1), j the first sample below 0."""
    count, samples = clearance.shape
    cost = np.empty(count)
    for n in range(count):
        least = np.inf
        first_hit = -1
        for s in range(samples):
            value = clearance[n, s]
            if value < least:
                least = value
            if value < 0.0 and first_hit < 0:
                first_hit = s
        if first_hit >= 0:
            free = horizon_length[n] + step[n] * first_hit
            cost[n] = 2.0 - min(free / lookahead, 1.0)
        else:  # least >= 0 here, so the ramp is at most 1
            cost[n] = max(1.0 - least / influence, 0.0)
    return cost


def personal_space_exponents(
    x: np.ndarray,
    y: np.ndarray,
    centres_x: np.ndarray,
    centres_y: np.ndarray,
    radius: float,
    person_radii: np.ndarray,
    walking: np.ndarray,
    headings: np.ndarray,
    sigmas: np.ndarray,
    standing_scale: float,
) -> np.ndarray:
    """(P, K) the least exponent of the personal-space Gaussian along each rollout (x, y)
    (K, T), per person (the proxemics critic's module docstring): its cost is exp(-least).

    Person p is predicted at centres_x[p], centres_y[p] (T,), has the radius
    person_radii[p]; walking[p] with the unit direction of walking headings[p] = (ux, uy) and
    sigmas[p] = (front, rear, side) [m]. At a sample, with the offset (dx, dy) from the
    centre, its length d and the gap g = max(d - radius - person radius, 0): a standing
    person, g^2 / standing_scale (2 sigma_min^2); a walking one, along = dx ux + dy uy,
    side = dy ux - dx uy, ((along / sigma_a)^2 + (side / side sigma)^2) * (0.5 s) s with
    s = g / max(d, 1e-9), sigma_a the front sigma where along > 0, the rear one behind.
    """
    rows, steps = x.shape
    people = centres_x.shape[0]
    least = np.full((people, rows), np.inf)
    for p in range(people):
        ux = headings[p, 0]
        uy = headings[p, 1]
        for k in range(steps):
            cx = centres_x[p, k]
            cy = centres_y[p, k]
            for i in range(rows):
                dx = x[i, k] - cx
                dy = y[i, k] - cy
                distance = math.sqrt(dx * dx + dy * dy)
                gap = max(distance - radius - person_radii[p], 0.0)
                if walking[p]:
                    along = dx * ux + dy * uy
                    side = dy * ux - dx * uy
                    sigma_along = sigmas[p, 0] if along > 0.0 else sigmas[p, 1]
                    shrink = gap / max(distance, 1e-9)
                    a = along / sigma_along
                    b = side / sigmas[p, 2]
                    exponent = (a * a + b * b) * (0.5 * shrink * shrink)
                else:
                    exponent = gap * gap / standing_scale
                if exponent < least[p, i]:
                    least[p, i] = exponent
    return least


def sample_box(
    x: np.ndarray, y: np.ndarray, directions: np.ndarray, step_c: np.ndarray, samples: int
) -> np.ndarray:
    """(4,) [x_lo, x_hi, y_lo, y_hi] of every sample the obstacle critic looks at: the
    rollouts (x, y) (K, T) and both continuations from their ends (as
    `continuation_clearances` places them). A continuation's coordinates are monotone along
    it (fl(a + s c) is monotone in s), so its first and last samples bound it."""
    rows, steps = x.shape
    box = np.array([np.inf, -np.inf, np.inf, -np.inf])
    for i in range(rows):
        for k in range(steps):
            box[0] = min(box[0], x[i, k])
            box[1] = max(box[1], x[i, k])
            box[2] = min(box[2], y[i, k])
            box[3] = max(box[3], y[i, k])
        for c in range(2):
            for s in (1, samples):
                along = step_c[i] * s
                px = x[i, steps - 1] + along * directions[i, 2 * c]
                py = y[i, steps - 1] + along * directions[i, 2 * c + 1]
                box[0] = min(box[0], px)
                box[1] = max(box[1], px)
                box[2] = min(box[2], py)
                box[3] = max(box[3], py)
    return box


# Compiled here rather than by decorators, once per process on the first call (numba's cache
# makes that milliseconds after the first run): mutation testing (mutmut) leaves decorated
# functions alone, and with NUMBA_DISABLE_JIT=1 (`make mutants`) these names stay the plain
# Python functions above, which mutmut can then reach.
_grid_value = njit(cache=True)(_grid_value)
_nearest = njit(cache=True)(_nearest)
rollout_clearance = njit(cache=True)(rollout_clearance)
people_least_clearance = njit(cache=True)(people_least_clearance)
continuation_clearances = njit(cache=True)(continuation_clearances)
continuation_costs = njit(cache=True)(continuation_costs)
personal_space_exponents = njit(cache=True)(personal_space_exponents)
sample_box = njit(cache=True)(sample_box)
