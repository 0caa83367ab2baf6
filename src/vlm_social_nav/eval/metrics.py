"""Social-navigation metrics, each a pure function of an EpisodeRecord.

Definitions follow the field (HuNavSim, SEAN, SocNavBench, Arena, CrowdNav; see the README's
evaluation section) and the paper's own scoring of Table I:

- Success: the goal is reached (robot centre within the goal tolerance) before the timeout and
  with no collision; in `frontal_gesture`, success is reacting to the stop gesture instead
  (`gesture_reaction`).
- Collision: the robot's footprint touches a person or a wall, or (as the paper counted manual
  interventions) a person's clearance drops below `intervention_distance`, or the simulator
  itself reported a collision (`record.outcome == "collision"`).

Clearances are always net of both radii (centre distance - robot radius - person radius).
A metric that cannot be computed (no person ever seen, the goal never reached) is NaN, or None
for the categorical protocol checks.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from vlm_social_nav.eval.record import EpisodeRecord

GESTURE_SCENARIOS = ("frontal_gesture",)


class MetricsConfig(BaseModel):
    """Every threshold the metrics use, with its unit."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    goal_tolerance: float | None = Field(
        None, description="goal tolerance [m]; None uses the record's (the scenario file's)"
    )
    intervention_distance: float = Field(
        0.10,
        description="a person's clearance [m] below which a supervisor would intervene; counts "
        "as a collision, as the paper counted manual interventions",
    )
    stop_speed: float = Field(0.05, description="|v| below this [m/s] counts as stopped")
    stop_hold: float = Field(1.0, description="a stop must be held this long [s]")
    gesture_reaction_window: float = Field(
        6.0, description="the stop must begin within this time after the gesture starts [s]"
    )
    gesture_min_clearance: float = Field(
        0.75,
        description="the stop must begin with the gesturing person at least this clear [m]: "
        "outside intimate space (0.45 m) with margin, i.e. before getting close",
    )
    wall_half_thickness: float = Field(
        0.05,
        description="walls are logged as centre segments; the footprint touches one closer "
        "than this [m] (half the scenario's default 0.1 m thickness)",
    )
    intimate_distance: float = Field(0.45, description="intimate space radius [m] (Hall)")
    personal_distance: float = Field(1.2, description="personal space radius [m] (Hall)")
    social_distance: float = Field(
        3.6, description="social space [m]: a pedestrian closer than this is influenced (delay)"
    )
    still_speed: float = Field(0.01, description="|v| below this [m/s] is not moving (HuNavSim)")
    still_yaw_rate: float = Field(
        0.02, description="|w| below this [rad/s] is not moving (HuNavSim)"
    )
    ttc_horizon: float = Field(
        10.0, description="time-to-collision is capped at this [s] (no conflict = the cap)"
    )
    min_free_speed: float = Field(
        0.1, description="pedestrians whose free speed is below this [m/s] have no delay"
    )


DEFAULT = MetricsConfig()


# -- small geometry helpers -------------------------------------------------------------------


def _wrap(a: np.ndarray) -> np.ndarray:
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def _segment_distance(p: np.ndarray, seg: tuple[float, float, float, float]) -> np.ndarray:
    """Distance from points (N, 2) to the segment x1, y1, x2, y2."""
    a = np.array(seg[:2], dtype=float)
    b = np.array(seg[2:], dtype=float)
    ab = b - a
    denom = float(ab @ ab)
    t = np.zeros(len(p)) if denom == 0 else np.clip((p - a) @ ab / denom, 0.0, 1.0)
    closest = a + t[:, None] * ab
    return np.linalg.norm(p - closest, axis=1)


def pedestrian_arrays(record: EpisodeRecord) -> tuple[list[int], np.ndarray, np.ndarray]:
    """Pedestrian tracks: ids, states (T, P, 4) [x, y, vx, vy] and radii (T, P); NaN if absent."""
    ids = record.pedestrian_ids()
    col = {pid: j for j, pid in enumerate(ids)}
    states = np.full((len(record.steps), len(ids), 4), np.nan)
    radii = np.full((len(record.steps), len(ids)), np.nan)
    for k, step in enumerate(record.steps):
        for p in step.pedestrians:
            states[k, col[p.id]] = (p.x, p.y, p.vx, p.vy)
            radii[k, col[p.id]] = p.radius
    return ids, states, radii


def clearances(record: EpisodeRecord) -> np.ndarray:
    """Robot-person clearance (T, P) [m], net of both radii; NaN where a person is absent."""
    _, peds, radii = pedestrian_arrays(record)
    xy = record.robot_xy()
    if peds.shape[1] == 0:
        return np.zeros((len(xy), 0))
    d = np.linalg.norm(peds[:, :, :2] - xy[:, None, :], axis=2)
    return d - radii - record.robot_radius


def nearest_clearance(record: EpisodeRecord) -> np.ndarray:
    """Clearance to the nearest person at each step (T,) [m]; NaN when nobody is there."""
    c = clearances(record)
    out = np.full(len(c), np.nan)
    seen = ~np.all(np.isnan(c), axis=1) if c.shape[1] else np.zeros(len(c), bool)
    if np.any(seen):
        out[seen] = np.nanmin(c[seen], axis=1)
    return out


def wall_clearance(record: EpisodeRecord) -> np.ndarray:
    """Clearance from the robot's footprint to the nearest wall segment (T,) [m]."""
    xy = record.robot_xy()
    if not record.walls or len(xy) == 0:
        return np.full(len(xy), np.inf)
    d = np.min([_segment_distance(xy, w) for w in record.walls], axis=0)
    return d - record.robot_radius


def _goal_tolerance(record: EpisodeRecord, config: MetricsConfig) -> float:
    return record.goal_tolerance if config.goal_tolerance is None else config.goal_tolerance


# -- outcome ----------------------------------------------------------------------------------


def collision_step(record: EpisodeRecord, config: MetricsConfig = DEFAULT) -> int | None:
    """Index of the first step in collision, or None.

    In collision: the footprint touches a person (clearance <= 0) or a wall, or, while the
    robot is moving (|v| >= stop_speed), a person's clearance is below `intervention_distance`
    (a manual intervention in the paper's protocol: a supervisor stops a moving robot that is
    about to hit someone; a person walking up to a standing robot is not its collision).
    A collision the simulator reported (`record.outcome == "collision"`) with no such step in
    the log counts at the last step.
    """
    n = len(record.steps)
    bad = np.zeros(n, dtype=bool)
    near = np.nan_to_num(nearest_clearance(record), nan=np.inf)
    moving = np.abs(record.robot_vw()[:, 0]) >= config.stop_speed if n else np.zeros(0, bool)
    bad |= near <= 0.0
    bad |= moving & (near < config.intervention_distance)
    bad |= wall_clearance(record) <= config.wall_half_thickness
    hits = np.flatnonzero(bad)
    if hits.size:
        return int(hits[0])
    if record.outcome == "collision":
        return max(n - 1, 0)
    return None


def collided(record: EpisodeRecord, config: MetricsConfig = DEFAULT) -> bool:
    """True when the episode has a collision (see `collision_step`)."""
    return collision_step(record, config) is not None


def goal_step(record: EpisodeRecord, config: MetricsConfig = DEFAULT) -> int | None:
    """Index of the first step with the robot centre within the goal tolerance, or None."""
    xy = record.robot_xy()
    if len(xy) == 0:
        return None
    d = np.linalg.norm(xy - np.asarray(record.goal, dtype=float), axis=1)
    inside = np.flatnonzero(d <= _goal_tolerance(record, config))
    return int(inside[0]) if inside.size else None


def reached_goal(record: EpisodeRecord, config: MetricsConfig = DEFAULT) -> bool:
    """True when the goal is reached before the timeout (collisions not considered)."""
    k = goal_step(record, config)
    return k is not None and record.steps[k].t <= record.timeout


def gesture_start(record: EpisodeRecord) -> tuple[float, int | None] | None:
    """(time [s], person id) of the first stop gesture, or None.

    Read from `record.events` (the simulator's "gesture" event), else from the first step
    where a pedestrian is marked `gesturing`.
    """
    for event in record.events:
        if event.event == "gesture":
            return float(event.t), int(event.ped)
    for step in record.steps:
        for p in step.pedestrians:
            if p.gesturing:
                return step.t, p.id
    return None


def stop_time(record: EpisodeRecord, after: float, config: MetricsConfig = DEFAULT) -> float | None:
    """First time >= `after` at which |v| < stop_speed holds for `stop_hold` seconds, or None."""
    t = record.times()
    v = np.abs(record.robot_vw()[:, 0]) if len(t) else np.zeros(0)
    still = v < config.stop_speed
    eps = 1e-9
    for k in np.flatnonzero((t >= after - eps) & still):
        window = (t >= t[k] - eps) & (t <= t[k] + config.stop_hold + eps)
        if t[-1] + eps < t[k] + config.stop_hold:
            return None  # the episode ends before the stop could be held long enough
        if np.all(still[window]):
            return float(t[k])
    return None


def gesture_reaction(record: EpisodeRecord, config: MetricsConfig = DEFAULT) -> bool:
    """The paper's success in frontal_gesture: the robot reacts to the stop gesture.

    It comes to a stop (|v| < stop_speed, held stop_hold s) that begins within
    gesture_reaction_window s after the gesture starts, while the gesturing person is still at
    least gesture_min_clearance m clear (before getting close). False with no gesture.
    """
    g = gesture_start(record)
    if g is None:
        return False
    t_g, pid = g
    t_s = stop_time(record, t_g, config)
    if t_s is None or t_s - t_g > config.gesture_reaction_window:
        return False
    k = int(np.argmin(np.abs(record.times() - t_s)))
    c = clearances(record)
    ids = record.pedestrian_ids()
    known = pid is not None and pid in ids
    clear = c[k, ids.index(pid)] if known else nearest_clearance(record)[k]
    return bool(np.isnan(clear) or clear >= config.gesture_min_clearance)


def success(record: EpisodeRecord, config: MetricsConfig = DEFAULT) -> bool:
    """Goal reached before the timeout without collision; in frontal_gesture, reacting to the
    gesture (`gesture_reaction`) without a collision before the stop."""
    if record.scenario in GESTURE_SCENARIOS:
        if not gesture_reaction(record, config):
            return False
        k = collision_step(record, config)
        g = gesture_start(record)
        t_s = stop_time(record, g[0], config) if g else None
        return k is None or (t_s is not None and record.steps[k].t > t_s)
    return reached_goal(record, config) and not collided(record, config)


def outcome(record: EpisodeRecord, config: MetricsConfig = DEFAULT) -> str:
    """One label: "success", else "collision", else "timeout" (neither)."""
    if success(record, config):
        return "success"
    if collided(record, config):
        return "collision"
    return "timeout"


# -- the field's metrics ----------------------------------------------------------------------


def time_to_goal(record: EpisodeRecord, config: MetricsConfig = DEFAULT) -> float:
    """Time [s] from the first step until the goal is first reached; NaN if never."""
    k = goal_step(record, config)
    if k is None:
        return math.nan
    return float(record.steps[k].t - record.steps[0].t)


def path_length(record: EpisodeRecord) -> float:
    """Distance travelled by the robot centre [m]."""
    xy = record.robot_xy()
    return float(np.sum(np.linalg.norm(np.diff(xy, axis=0), axis=1))) if len(xy) > 1 else 0.0


def path_length_ratio(record: EpisodeRecord) -> float:
    """Path length / displacement from the first to the last position (SocNavBench); 1 is a
    straight line. NaN when the robot ends where it started (less than 1 cm)."""
    xy = record.robot_xy()
    if len(xy) < 2:
        return math.nan
    disp = float(np.linalg.norm(xy[-1] - xy[0]))
    return path_length(record) / disp if disp > 0.01 else math.nan


def cumulative_heading_change(record: EpisodeRecord) -> float:
    """Sum of absolute heading changes between steps [rad] (HuNavSim)."""
    th = np.array([s.theta for s in record.steps], dtype=float)
    return float(np.sum(np.abs(_wrap(np.diff(th))))) if len(th) > 1 else 0.0


def path_irregularity(record: EpisodeRecord) -> float:
    """Unnecessary turning per metre [rad/m] (SocNavBench): the cumulative heading change beyond
    the net heading change between the first and last step, divided by the path length.
    0 for a straight line or a single clean turn; NaN when the robot did not move."""
    th = np.array([s.theta for s in record.steps], dtype=float)
    length = path_length(record)
    if len(th) < 2 or length < 0.01:
        return math.nan
    net = abs(float(_wrap(np.sum(_wrap(np.diff(th))))))
    return max(cumulative_heading_change(record) - net, 0.0) / length


def min_person_distance(record: EpisodeRecord) -> float:
    """Minimum clearance to the nearest person over the episode [m]; NaN with nobody."""
    near = nearest_clearance(record)
    return float(np.nanmin(near)) if np.any(~np.isnan(near)) else math.nan


def avg_person_distance(record: EpisodeRecord) -> float:
    """Mean over steps (with someone present) of the clearance to the nearest person [m]."""
    near = nearest_clearance(record)
    return float(np.nanmean(near)) if np.any(~np.isnan(near)) else math.nan


def _percent_within(record: EpisodeRecord, radius: float) -> float:
    near = nearest_clearance(record)
    if len(near) == 0:
        return math.nan
    return 100.0 * float(np.mean(np.nan_to_num(near, nan=np.inf) < radius))


def intimate_space_percent(record: EpisodeRecord, config: MetricsConfig = DEFAULT) -> float:
    """% of steps with the nearest person's clearance < intimate_distance (0.45 m)."""
    return _percent_within(record, config.intimate_distance)


def personal_space_percent(record: EpisodeRecord, config: MetricsConfig = DEFAULT) -> float:
    """% of steps with the nearest person's clearance < personal_distance (1.2 m); this
    includes the intimate-space steps."""
    return _percent_within(record, config.personal_distance)


def time_to_collision(
    p: np.ndarray, v: np.ndarray, radius: np.ndarray, horizon: float
) -> np.ndarray:
    """Constant-velocity disc model: first t >= 0 with |p + v t| = radius, capped at horizon.

    `p` (N, 2) relative position, `v` (N, 2) relative velocity, `radius` (N,) sum of radii.
    Already overlapping discs give 0.
    """
    a = np.sum(v * v, axis=1)
    b = 2 * np.sum(p * v, axis=1)
    c = np.sum(p * p, axis=1) - radius**2
    out = np.full(len(p), float(horizon))
    out[c <= 0] = 0.0
    disc = b * b - 4 * a * c
    ok = (c > 0) & (a > 1e-12) & (disc >= 0)
    t = (-b[ok] - np.sqrt(disc[ok])) / (2 * a[ok])
    hit = np.where(t >= 0, np.minimum(t, horizon), horizon)
    out[ok] = hit
    return out


def min_time_to_collision(record: EpisodeRecord, config: MetricsConfig = DEFAULT) -> float:
    """Minimum over steps and persons of the constant-velocity time-to-collision [s] (SEAN,
    Arena), capped at ttc_horizon; NaN with nobody."""
    _, peds, radii = pedestrian_arrays(record)
    if peds.shape[1] == 0:
        return math.nan
    xy = record.robot_xy()
    th = np.array([s.theta for s in record.steps], dtype=float)
    v = record.robot_vw()[:, 0]
    rv = np.stack([v * np.cos(th), v * np.sin(th)], axis=1)
    present = ~np.isnan(radii)
    rel_p = (peds[:, :, :2] - xy[:, None, :])[present]
    rel_v = (peds[:, :, 2:] - rv[:, None, :])[present]
    rad = (radii + record.robot_radius)[present]
    if len(rad) == 0:
        return math.nan
    return float(np.min(time_to_collision(rel_p, rel_v, rad, config.ttc_horizon)))


def mean_jerk(record: EpisodeRecord) -> float:
    """Mean absolute linear jerk [m/s^3]: the second time difference of the robot's v."""
    t = record.times()
    v = record.robot_vw()[:, 0] if len(t) else np.zeros(0)
    if len(t) < 3:
        return math.nan
    dt = np.diff(t)
    a = np.diff(v) / np.where(dt > 0, dt, np.nan)
    j = np.diff(a) / np.where(dt[1:] > 0, dt[1:], np.nan)
    return float(np.nanmean(np.abs(j)))


def time_not_moving(record: EpisodeRecord, config: MetricsConfig = DEFAULT) -> float:
    """Time [s] with |v| < still_speed and |w| < still_yaw_rate (HuNavSim), each step counting
    one control period."""
    vw = record.robot_vw()
    if len(vw) == 0:
        return 0.0
    still = (np.abs(vw[:, 0]) < config.still_speed) & (np.abs(vw[:, 1]) < config.still_yaw_rate)
    return float(np.sum(still) * record.dt)


def pedestrian_delays(record: EpisodeRecord, config: MetricsConfig = DEFAULT) -> dict[int, float]:
    """Delay [s] the robot caused each pedestrian (pedestrian id -> s).

    Without a robot-free rerun the free speed is estimated as the pedestrian's 90th-percentile
    speed over the episode; each step with the robot within social_distance counts
    dt * (1 - speed / free_speed) of lost time, except while the person shows the stop gesture
    (a scripted stop, not one the robot caused). Pedestrians slower than min_free_speed
    (people who stand by design) get 0.
    """
    ids, peds, _ = pedestrian_arrays(record)
    c = clearances(record)
    col = {pid: j for j, pid in enumerate(ids)}
    gesturing = np.zeros((len(record.steps), len(ids)), dtype=bool)
    for k, step in enumerate(record.steps):
        for p in step.pedestrians:
            gesturing[k, col[p.id]] = p.gesturing
    out: dict[int, float] = {}
    for j, pid in enumerate(ids):
        present = ~np.isnan(peds[:, j, 0]) & ~gesturing[:, j]
        speed = np.linalg.norm(peds[present, j, 2:], axis=1)
        if len(speed) == 0:
            continue
        free = float(np.percentile(speed, 90))
        if free < config.min_free_speed:
            out[pid] = 0.0
            continue
        near = np.nan_to_num(c[present, j], nan=np.inf) < config.social_distance
        lost = np.clip(1.0 - speed / free, 0.0, 1.0)
        out[pid] = float(np.sum(lost[near]) * record.dt)
    return out


def pedestrian_delay(record: EpisodeRecord, config: MetricsConfig = DEFAULT) -> float:
    """Mean over pedestrians of `pedestrian_delays` [s]; NaN with nobody."""
    d = pedestrian_delays(record, config)
    return float(np.mean(list(d.values()))) if d else math.nan


# -- protocol checks --------------------------------------------------------------------------


def _closest_person(record: EpisodeRecord) -> int | None:
    c = clearances(record)
    if c.shape[1] == 0 or np.all(np.isnan(c)):
        return None
    return int(np.nanargmin(np.nanmin(np.where(np.isnan(c), np.inf, c), axis=0)))


def _person_in_robot_frame(record: EpisodeRecord, j: int) -> np.ndarray:
    """(T, 2) position of person column j in the robot frame (x forward, y left); NaN absent."""
    _, peds, _ = pedestrian_arrays(record)
    xy = record.robot_xy()
    th = np.array([s.theta for s in record.steps], dtype=float)
    d = peds[:, j, :2] - xy
    c, s = np.cos(th), np.sin(th)
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)


def passing_side(record: EpisodeRecord) -> str | None:
    """Frontal approach: the side the robot passed the (closest) person on.

    "right" when the person went by on the robot's left (the robot kept right, as the paper
    expects), "left" otherwise; None when the person never got from in front of the robot to
    behind it.
    """
    j = _closest_person(record)
    if j is None:
        return None
    rel = _person_in_robot_frame(record, j)
    for k in range(1, len(rel)):
        x0, x1 = rel[k - 1, 0], rel[k, 0]
        if x0 > 0 >= x1:  # NaN compares False: absent persons never cross
            return "right" if rel[k, 1] > 0 else "left"
    return None


def crossing_order(record: EpisodeRecord) -> str | None:
    """Intersection: "behind" when the robot passed behind the crossing person (the person
    crossed the robot's line of travel ahead of it, as the paper expects), "front" when the
    robot went first; None when the person never crossed the robot's line of travel."""
    j = _closest_person(record)
    if j is None:
        return None
    rel = _person_in_robot_frame(record, j)
    for k in range(1, len(rel)):
        y0, y1 = rel[k - 1, 1], rel[k, 1]
        if (y0 > 0 >= y1) or (y0 < 0 <= y1):
            return "behind" if rel[k, 0] > 0 else "front"
    return None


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


def vlm_queries(record: EpisodeRecord) -> int:
    """Number of VLM queries started in the episode (from the per-step query events)."""
    return sum(1 for step in record.steps for q in step.queries if q.event == "query_started")


def advice_latency(record: EpisodeRecord) -> float:
    """Mean latency [s] of the VLM answers in the episode; NaN with none."""
    lat = [
        float(q.latency_s)
        for step in record.steps
        for q in step.queries
        if q.event != "query_started" and q.latency_s is not None
    ]
    return float(np.mean(lat)) if lat else math.nan


# -- everything at once -----------------------------------------------------------------------

NUMERIC_METRICS = (
    "success",
    "collision",
    "timeout",
    "time_to_goal",
    "path_length",
    "path_length_ratio",
    "path_irregularity",
    "cumulative_heading_change",
    "min_person_distance",
    "avg_person_distance",
    "intimate_space_percent",
    "personal_space_percent",
    "min_time_to_collision",
    "jerk",
    "time_not_moving",
    "pedestrian_delay",
    "kept_right",
    "passed_behind",
    "yielded_at_door",
    "door_conflict_time",
    "vlm_queries",
    "advice_latency",
)
CATEGORICAL_METRICS = ("outcome", "passing_side", "crossing_order")


def _as_float(flag: bool | None) -> float:
    return math.nan if flag is None else float(flag)


def compute_metrics(record: EpisodeRecord, config: MetricsConfig = DEFAULT) -> dict[str, Any]:
    """Every metric of one episode, flat: NUMERIC_METRICS as floats (booleans as 0/1, NaN when
    undefined), CATEGORICAL_METRICS as strings or None."""
    label = outcome(record, config)
    side = passing_side(record)
    order = crossing_order(record)
    return {
        "outcome": label,
        "success": float(label == "success"),
        "collision": float(collided(record, config)),
        "timeout": float(label == "timeout"),
        "time_to_goal": time_to_goal(record, config),
        "path_length": path_length(record),
        "path_length_ratio": path_length_ratio(record),
        "path_irregularity": path_irregularity(record),
        "cumulative_heading_change": cumulative_heading_change(record),
        "min_person_distance": min_person_distance(record),
        "avg_person_distance": avg_person_distance(record),
        "intimate_space_percent": intimate_space_percent(record, config),
        "personal_space_percent": personal_space_percent(record, config),
        "min_time_to_collision": min_time_to_collision(record, config),
        "jerk": mean_jerk(record),
        "time_not_moving": time_not_moving(record, config),
        "pedestrian_delay": pedestrian_delay(record, config),
        "passing_side": side,
        "kept_right": _as_float(None if side is None else side == "right"),
        "crossing_order": order,
        "passed_behind": _as_float(None if order is None else order == "behind"),
        "yielded_at_door": _as_float(yielded_at_door(record)),
        "door_conflict_time": door_conflict_time(record),
        "vlm_queries": float(vlm_queries(record)),
        "advice_latency": advice_latency(record),
    }


def mean_ci(values: list[float] | np.ndarray, level: float = 0.95) -> tuple[float, float, float]:
    """Mean and the Student-t confidence interval (lo, hi) of the non-NaN values; NaNs if none
    (and lo = hi = mean for a single value)."""
    from scipy import stats

    x = np.asarray(values, dtype=float)
    x = x[~np.isnan(x)]
    if len(x) == 0:
        return math.nan, math.nan, math.nan
    m = float(np.mean(x))
    if len(x) < 2 or np.all(x == x[0]):
        return m, m, m
    half = float(stats.t.ppf(0.5 + level / 2, len(x) - 1) * stats.sem(x))
    return m, m - half, m + half


def wilson_ci(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a proportion k/n, as fractions; (nan, nan) for n = 0."""
    from scipy import stats

    if n == 0:
        return math.nan, math.nan
    z = float(stats.norm.ppf(0.5 + level / 2))
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)
