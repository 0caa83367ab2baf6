"""DWAPlanner: the dynamic window approach with pluggable critics (paper eq. 1, section III).

One planning cycle, top to bottom:
1. dynamic window: the velocities reachable within one control period;
2. candidates: a v_samples x w_samples grid over the window;
3. rollout: every candidate integrated over the horizon (one numpy computation);
4. critics: each prepares (once per plan), then each scores all candidates; inf marks an
   inadmissible one. What several critics read (distance field, navigation function) is
   built lazily by the shared `PlanContext`, so no critic depends on another or on the order;
5. choice: the admissible candidate of least weighted total cost, or else the safe stop.

Safe stop (no admissible candidate): the command is the window's speed nearest 0 (the hardest
braking allowed), with the angular velocity of that row whose rollout runs longest before
touching an obstacle, then (ties) has the most room: the clearances summed along that free
run and along a straight probe `free_space_probe` metres ahead of its end, up to the probe's
first blocked sample (a probe never sees through a wall). While the robot cannot
yet stop it brakes along the freest arc; at v = 0 (e.g. when it already touches something)
it turns in place toward free space.
The command is always a grid candidate, so it is finite and inside the limits and the window.

People (`plan(..., people=tracks)`): the scan points within `person_points_margin` of a tracked
person's body are the person's and leave the static obstacles (a moving person's old points
would otherwise block its predicted path, and it would count twice); the critics compare each
candidate's pose at step k with each person's centre predicted at step k
(`DWAConfig.prediction`); the safe stop counts people as well. Without people every step is
what it was.

Social speed limit (`DWAConfig.social_speed_limit`, off by default): near tracked people the
window's top linear speed is capped by the clearance to the nearest person abreast or ahead
(planner.speed_limit), never below the window's lowest speed (no braking beyond max_accel).

Big clouds: a cloud of many points is first cut to the square around the robot that the plan's
distance queries can see (planner.clouds): exact, every distance, cost and command stays the
whole cloud's; the navigation grid keeps the whole cloud.

Firm stop: while the advice is a stop (`advice.behavior.speed == "stop"`) of weight at least
`firm_stop_weight`, only the hardest braking is admissible, as a constraint on top of the
critics' vetoes: the window's speed nearest 0 (v falls by max_accel dt per period, then holds
at 0) with any w of that row while the robot still moves (the critics steer it while it
brakes: away from a person or a wall), and only the window's w nearest 0 once that speed is 0
(it holds still: no turning in place in front of a person who signalled stop; w brakes by
max_yaw_accel dt per period). If none of these is admissible, the safe stop decides (which
brakes as hard, and turns toward free space only where it must): safety wins over the advice.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial

import numpy as np

from vlm_social_nav.finite import finite_array, finite_number
from vlm_social_nav.planner.clouds import obstacles_near
from vlm_social_nav.planner.config import DWAConfig
from vlm_social_nav.planner.critics import CRITICS, Critic, PlanContext
from vlm_social_nav.planner.critics.obstacle import people_clearance_samples, people_in_reach
from vlm_social_nav.planner.critics.proxemics import ProxemicsConfig
from vlm_social_nav.planner.groups import standing_group_walls
from vlm_social_nav.planner.navigation import NavigationCache
from vlm_social_nav.planner.rollout import Trajectories, rollout_grid, slowest
from vlm_social_nav.planner.speed_limit import (
    cap_window,
    nearest_person_clearance,
    social_speed_cap,
)
from vlm_social_nav.planner.window import DynamicWindow, dynamic_window, window_samples
from vlm_social_nav.types import Advice, Command, RobotState, TrackedPerson


@dataclass(frozen=True)
class Plan:
    """The result of one planning cycle, with everything needed to draw or debug it."""

    command: Command
    rollout: Trajectories  # the candidates and their rollouts
    best_index: int  # index of the chosen candidate
    admissible: np.ndarray  # (K,) bool
    costs: dict[str, np.ndarray]  # critic name -> (K,) unweighted cost, inf = inadmissible
    weights: dict[str, float]  # critic name -> weight
    total: np.ndarray  # (K,) weighted sum, inf where inadmissible
    window: DynamicWindow
    safe_stop: bool  # True when no candidate was admissible
    firm_stop: bool = False  # True when a stop advice restricted the commands to braking

    @property
    def candidates(self) -> np.ndarray:
        """(K, 2) [v, w] of every candidate."""
        return self.rollout.candidates

    @property
    def trajectories(self) -> np.ndarray:
        """(K, T, 3) [x, y, theta] world frame, at t = dt ... T dt."""
        return self.rollout.poses

    @property
    def trajectory(self) -> np.ndarray:
        """(T, 3) the chosen candidate's rollout."""
        return self.trajectories[self.best_index]


PROBE_SAMPLES = 10  # samples along the safe stop's free-space probe [-]


class DWAPlanner:
    """Local planner: `plan(state, goal, obstacles, advice)` -> `Plan` with a `Command`."""

    def __init__(self, config: DWAConfig | None = None) -> None:
        self.config = config if config is not None else DWAConfig()
        self.critics: list[Critic] = [
            CRITICS.get(name)(settings) for name, settings in self.config.critics.items()
        ]
        # the navigation function, kept across plans (the path critic's and, when they follow
        # the path, the heading and obstacle critics')
        self.navigation = NavigationCache(self.config)

    def reset(self) -> None:
        """Start afresh (a new episode): drop what earlier plans left behind."""
        self.navigation.reset()
        for critic in self.critics:
            critic.reset()

    def plan(
        self,
        state: RobotState,
        goal: Sequence[float] | np.ndarray,
        obstacles: np.ndarray | None = None,
        advice: Advice | None = None,
        people: Sequence[TrackedPerson] | None = None,
    ) -> Plan:
        """Choose the velocity command for the next control period.

        `goal` is (x, y) and `obstacles` an (N, 2) array of points, both world frame [m];
        `advice` the social advice (None: no social cost); `people` the tracked people
        (world frame; None: people are only the obstacle points they leave in the scan).
        """
        cfg = self.config
        state = _check_state(state)
        goal_xy = _check_goal(goal)
        points = _check_obstacles(obstacles)
        _check_advice(advice)
        tracked = _check_people(people)

        window = dynamic_window(state, cfg.limits, cfg.dt)
        if cfg.social_speed_limit is not None and tracked:
            limit = cfg.social_speed_limit
            clearance = nearest_person_clearance(state, tracked, cfg.limits.radius, limit.behind)
            cap = social_speed_cap(clearance, cfg.limits.max_speed, limit)
            window = cap_window(window, cap)
        v_values, w_values = window_samples(window, cfg.v_samples, cfg.w_samples)
        trajectories = rollout_grid(state, v_values, w_values, cfg.dt, cfg.steps)
        candidates = trajectories.candidates
        # what the distance field can see (planner.clouds: exact), people's own points left
        # out of it and of the whole cloud alike; the navigation grid, which spans robot and
        # goal, gets the whole cloud, worked out only when it is rebuilt
        near = obstacles_near(points, (state.x, state.y), cfg, v_values)
        cut = near is not points
        margin = cfg.person_points_margin
        if tracked:
            near = points_off_people(near, tracked, margin)
        context = PlanContext(
            state,
            goal_xy,
            near,
            advice,
            cfg,
            window,
            trajectories,
            self.navigation,
            people=tracked,
            whole_cloud=partial(points_off_people, points, tracked, margin) if cut else None,
        )
        if tracked:
            context.navigation_walls = self._group_walls(context)
        self.navigation.next_plan(context.has_obstacles() or context.navigation_walls is not None)

        costs: dict[str, np.ndarray] = {}
        total = np.zeros(len(candidates))
        for critic in self.critics:
            critic.prepare(context)
        for critic in self.critics:
            cost = np.asarray(critic.score(trajectories), dtype=float)
            cost = np.where(np.isnan(cost), np.inf, cost)  # a broken critic vetoes, never NaN
            costs[critic.name] = cost
            if critic.weight != 0:
                total += critic.weight * np.where(np.isfinite(cost), cost, 0.0)
        admissible = np.ones(len(candidates), dtype=bool)
        for cost in costs.values():
            admissible &= np.isfinite(cost)
        firm_stop = is_firm_stop(advice, cfg.firm_stop_weight)
        if firm_stop:
            admissible &= braking_mask(candidates)
        total = np.where(admissible, total, np.inf)

        safe_stop = not np.any(admissible)
        best = self._safe_stop(context) if safe_stop else int(np.argmin(total))
        v, w = candidates[best]
        return Plan(
            command=Command(v=float(v), w=float(w)),
            rollout=trajectories,
            best_index=best,
            admissible=admissible,
            costs=costs,
            weights={critic.name: critic.weight for critic in self.critics},
            total=total,
            window=window,
            safe_stop=safe_stop,
            firm_stop=firm_stop,
        )

    def _group_walls(self, context: PlanContext) -> np.ndarray | None:
        """The standing groups' walls for the navigation grid (when the proxemics critic is
        listed, whose `groups` settings say what a group is), None when there are none."""
        settings = self.config.critics.get("proxemics")
        if not isinstance(settings, ProxemicsConfig):
            return None
        groups = context.groups(settings.groups)
        walls = standing_group_walls(context.people, groups)
        return walls if len(walls) else None

    def _safe_stop(self, context: PlanContext) -> int:
        """Index of the safe-stop candidate (see the module docstring)."""
        cfg = self.config
        trajectories = context.trajectories
        v = trajectories.v
        row = slowest(v)  # the hardest braking allowed
        x, y, theta = trajectories.x[row], trajectories.y[row], trajectories.theta[row, -1]
        field = context.obstacle_field(x, y)
        distance = field.distance_xy(x, y)
        blocked = distance < cfg.limits.radius + cfg.safety_margin
        near = people_in_reach(context) if context.people else np.zeros(0, dtype=int)
        if len(near):
            blocked |= people_clearance_samples(context, trajectories.subset(row), near) < 0.0
        free_steps = np.where(blocked.any(axis=1), np.argmax(blocked, axis=1), blocked.shape[1])
        along = cfg.free_space_probe * np.arange(1, PROBE_SAMPLES + 1) / PROBE_SAMPLES
        probe_x = x[:, -1:] + along * np.cos(theta)[:, None]
        probe_y = y[:, -1:] + along * np.sin(theta)[:, None]
        probe = field.distance_xy(probe_x, probe_y)
        probe_free = np.cumprod(probe >= cfg.limits.radius + cfg.safety_margin, axis=1)
        before_hit = np.arange(distance.shape[1]) < free_steps[:, None]
        room = np.sum(distance * before_hit, axis=1) + np.sum(probe * probe_free, axis=1)
        # longest free run first, then the most room, then the least change of w
        change = np.abs(trajectories.w[row] - context.state.w)
        order = np.lexsort((change, -room, -free_steps))
        return int(row[order[0]])


def warm_up(config: DWAConfig | None = None) -> Plan:
    """One plan of a small scene (a wall 1.5 m ahead, two people walking side by side toward
    the robot from 1 m): the planner's compiled inner loops (planner.kernels) are compiled,
    or loaded from their cache, now and not in a robot's first control tick. Returns it."""
    wall = np.stack([np.full(41, 1.5), np.linspace(-2.0, 2.0, 41)], axis=1)
    people = [
        TrackedPerson(id=p, x=1.0, y=y, vx=-0.5, vy=0.0, radius=0.25)
        for p, y in ((0, 0.6), (1, -0.6))
    ]
    planner = DWAPlanner(config)
    return planner.plan(RobotState(0.0, 0.0, 0.0, v=0.3), (5.0, 0.0), wall, people=people)


def points_off_people(
    points: np.ndarray, people: Sequence[TrackedPerson], margin: float
) -> np.ndarray:
    """The scan points farther than radius + `margin` [m] from every person's current centre:
    those within are the person's, whom the critics see as a predicted body instead. A row
    filter: cutting the cloud before or after it gives the same points."""
    if len(points) == 0 or not people:
        return points
    keep = np.ones(len(points), dtype=bool)
    for person in people:
        reach = person.radius + margin
        keep &= np.hypot(points[:, 0] - person.x, points[:, 1] - person.y) > reach
    return points if keep.all() else points[keep]


def is_firm_stop(advice: Advice | None, threshold: float) -> bool:
    """True for a stop advice (behavior.speed == "stop") whose weight is at least `threshold`."""
    return (
        advice is not None
        and advice.behavior is not None
        and advice.behavior.speed == "stop"
        and advice.weight >= threshold
    )


def braking_mask(candidates: np.ndarray) -> np.ndarray:
    """(K,) the commands of a firm stop: the speed nearest 0, and while that speed is 0 only
    the angular velocity nearest 0 (see the module docstring)."""
    v, w = candidates[:, 0], candidates[:, 1]
    mask = np.zeros(len(v), dtype=bool)
    mask[slowest(v)] = True
    if v[mask][0] == 0.0:
        mask &= w == w[mask][np.argmin(np.abs(w[mask]))]
    return mask


# |x|, |y| [m] of every position plan() takes: far beyond any map, near enough that squared
# distances and grid indices cannot overflow
POSITION_LIMIT = 1.0e9


def _check_state(state: RobotState) -> RobotState:
    """The state with plain floats (numpy scalars and 0-d arrays are numbers); ValueError
    naming the field otherwise."""
    if not isinstance(state, RobotState):
        raise ValueError(f"DWAPlanner.plan: state must be a RobotState, got {type(state).__name__}")
    values = {
        name: finite_number(getattr(state, name), f"DWAPlanner.plan: state.{name}", limit)
        for name, limit in (
            ("x", POSITION_LIMIT),
            ("y", POSITION_LIMIT),
            ("theta", None),
            ("v", None),
            ("w", None),
        )
    }
    return RobotState(**values)


def _check_goal(goal: Sequence[float] | np.ndarray) -> np.ndarray:
    """(x, y) [m] as a float array; ValueError naming the goal's bad element otherwise."""
    return finite_array(goal, "DWAPlanner.plan: goal", (2,), POSITION_LIMIT)


def _check_obstacles(obstacles: np.ndarray | None) -> np.ndarray:
    if obstacles is None:
        return np.zeros((0, 2))
    try:
        points = np.asarray(obstacles, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError("DWAPlanner.plan: obstacles must be an (N, 2) array of floats") from exc
    if points.size == 0:
        return np.zeros((0, 2))
    if points.ndim != 2 or points.shape[1] != 2:
        raise ValueError(
            f"DWAPlanner.plan: obstacles must be an (N, 2) array of world-frame points [m], "
            f"got shape {points.shape}"
        )
    # the common case in two flat passes (NaN fails the comparison too); per-row reductions,
    # 20-40x slower on 10^6 points, only to name the bad rows
    if points.min() >= -POSITION_LIMIT and points.max() <= POSITION_LIMIT:
        return points
    finite = np.isfinite(points).all(axis=1)
    if not finite.all():
        rows = np.flatnonzero(~finite)[:5].tolist()
        raise ValueError(f"DWAPlanner.plan: obstacles contain NaN or inf at rows {rows}")
    far = np.any(np.abs(points) > POSITION_LIMIT, axis=1)
    rows = np.flatnonzero(far)[:5].tolist()
    raise ValueError(
        f"DWAPlanner.plan: obstacles at rows {rows} are farther than {POSITION_LIMIT:g} m "
        "from the origin; allowed: |x|, |y| <= that"
    )


def _check_advice(advice: Advice | None) -> None:
    if advice is None:
        return
    if not isinstance(advice, Advice):
        raise ValueError(
            f"DWAPlanner.plan: advice must be an Advice or None, got {type(advice).__name__}"
        )
    for name in ("v_h", "w_h", "weight"):
        finite_number(getattr(advice, name), f"DWAPlanner.plan: advice.{name}")
    if not 0.0 <= advice.weight <= 1.0:
        raise ValueError(f"DWAPlanner.plan: advice.weight={advice.weight!r} must be in [0, 1]")


def _check_people(people: Sequence[TrackedPerson] | None) -> tuple[TrackedPerson, ...]:
    if people is None:
        return ()
    out = tuple(people)
    for person in out:
        if not isinstance(person, TrackedPerson):
            raise ValueError(
                f"DWAPlanner.plan: people must be TrackedPerson values, got {type(person).__name__}"
            )
        for name in ("x", "y", "vx", "vy", "radius", "position_std", "velocity_std"):
            limit = POSITION_LIMIT if name in ("x", "y") else None
            finite_number(
                getattr(person, name), f"DWAPlanner.plan: person {person.id}: {name}", limit
            )
        if person.radius <= 0:
            raise ValueError(
                f"DWAPlanner.plan: person {person.id}: radius={person.radius!r}; allowed: > 0"
            )
        if person.position_std < 0:
            raise ValueError(
                f"DWAPlanner.plan: person {person.id} has position_std={person.position_std!r}; "
                "allowed: >= 0"
            )
    return out
