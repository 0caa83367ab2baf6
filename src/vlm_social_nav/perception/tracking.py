"""People tracking: tracks (id, position, velocity, uncertainty, radius) in the world frame.

A tracker is called once per control tick with the observation (and the camera's detections,
when there are some) and returns the people it is sure of, as `types.TrackedPerson`:

    tracker = make_tracker("scan")              # or make_tracker("scan", gate=0.6)
    tracker.reset()
    people = tracker.update(obs, detections)    # sorted by id

Trackers register by name (`@register_tracker("scan", options=ScanTrackerConfig)` on a class
built from its validated options); `make_tracker(name, **options)` builds one, and a bad option
is a one-line ValueError naming the tracker and the field.

`"scan"` (what a policy uses): person-sized clusters of the 2D scan (`scan_clusters`), one
constant-velocity Kalman filter per track, clusters assigned to tracks by
`scipy.optimize.linear_sum_assignment` within a gate, tracks born tentative and established
after `confirm_hits` hits, dropped after `max_misses` missed ticks or `max_coast_time` seconds
unseen. A track is reported only once it is known to be a person: it has moved
`confirm_displacement` from where it was born, or a camera `person` box's bearing covers it.
A pillar, a wall end or a door post is person-sized in the scan but never moves and is never
boxed as a person, so it is tracked (that is harmless) but never reported. Once a person, a
track stays one when it stops.

The filters of all tracks are stepped together as arrays (`cv_predict`, `cv_update`): the
equations are filterpy's `KalmanFilter.predict` / `update` with the constant-velocity F, H, Q, R
below, and `tests/test_tracking.py` checks them against filterpy step by step. filterpy itself
is not called per track because its predict + update cost about 40 us per track on this machine
(20 tracks, pillars and wall fragments included, would take the whole 0.5 ms budget).

`"ground_truth"`: the simulator's truth (`obs.scene`, every person, also those behind the
robot), as a lidar would see them, within `max_range`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, Protocol, TypeVar, runtime_checkable

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy.optimize import linear_sum_assignment

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.io import InputError, format_validation_error
from vlm_social_nav.perception.scan_clusters import ClusterConfig, person_clusters, scan_points
from vlm_social_nav.registry import Registry
from vlm_social_nav.types import (
    Detection,
    Observation,
    RobotState,
    TrackedPerson,
    robot_to_world,
    world_to_robot,
)


@runtime_checkable
class Tracker(Protocol):
    name: str

    def reset(self) -> None:
        """Forget every track (a new episode); the next update initialises."""

    def update(self, obs: Observation, detections: Sequence[Detection] = ()) -> list[TrackedPerson]:
        """The people tracked at this tick (world frame, sorted by id); once per tick."""


TrackerClass = TypeVar("TrackerClass", bound=type)
TRACKERS: Registry[type] = Registry("tracker")
_OPTIONS: dict[str, type[BaseModel]] = {}


def register_tracker(name: str, options: type[BaseModel]) -> Callable[[TrackerClass], TrackerClass]:
    """Register a tracker class `cls(config: options)` under `name`; a taken name is an error."""

    def decorate(cls: TrackerClass) -> TrackerClass:
        TRACKERS.add(name, cls)
        _OPTIONS[name] = options
        return cls

    return decorate


def tracker_names() -> list[str]:
    return TRACKERS.names()


def tracker_options(name: str) -> type[BaseModel]:
    """The options model of the tracker registered as `name`."""
    TRACKERS.get(name)
    return _OPTIONS[name]


def make_tracker(name: str, **options: Any) -> Tracker:
    """Build the tracker `name` from its options; a bad option is a one-line ValueError."""
    cls = TRACKERS.get(name)
    model = _OPTIONS[name]
    try:
        config = model.model_validate(options)
    except ValueError as exc:
        lines = format_validation_error(f"tracker {name!r}", exc, model)  # type: ignore[arg-type]
        raise InputError("; ".join(lines.splitlines())) from None
    return cls(config)


# -- ground truth --------------------------------------------------------------------------


class GroundTruthTrackerConfig(FiniteModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    max_range: float = Field(
        30.0,
        gt=0.0,
        description="people farther from the robot are left out [m] (the simulator's lidar "
        "range_max)",
    )


@register_tracker("ground_truth", options=GroundTruthTrackerConfig)
class GroundTruthTracker:
    """Every person of `obs.scene` (robot frame) within `max_range`, in the world frame, with
    the simulator's person id as track id. Empty when the observation has no scene."""

    name = "ground_truth"

    def __init__(self, config: GroundTruthTrackerConfig | None = None) -> None:
        self.config = config or GroundTruthTrackerConfig()

    def reset(self) -> None:
        pass

    def update(self, obs: Observation, detections: Sequence[Detection] = ()) -> list[TrackedPerson]:
        if obs.scene is None or not obs.scene.people:
            return []
        state = obs.state
        c, s = math.cos(state.theta), math.sin(state.theta)
        people = [p for p in obs.scene.people if math.hypot(p.x, p.y) <= self.config.max_range]
        if not people:
            return []
        xy = robot_to_world(np.array([(p.x, p.y) for p in people]), state)
        out = [
            TrackedPerson(
                id=int(p.person_id),
                x=float(x),
                y=float(y),
                vx=c * p.vx - s * p.vy,
                vy=s * p.vx + c * p.vy,
                radius=float(p.radius),
            )
            for p, (x, y) in zip(people, xy, strict=True)
        ]
        return sorted(out, key=lambda t: t.id)


# -- constant-velocity Kalman filter, all tracks at once -----------------------------------


def cv_transition(dt: float) -> np.ndarray:
    """F for the state [x, y, vx, vy] over dt [s]."""
    f = np.eye(4)
    f[0, 2] = f[1, 3] = dt
    return f


def cv_process_noise(dt: float, accel_std: float) -> np.ndarray:
    """Q of a piecewise-constant white acceleration of std `accel_std` [m/s^2] over dt, for
    [x, y, vx, vy] (filterpy's Q_discrete_white_noise(dim=2, block_size=2,
    order_by_dim=False))."""
    q = accel_std**2
    a, b, c = dt**4 / 4, dt**3 / 2, dt**2
    return q * np.array([[a, 0, b, 0], [0, a, 0, b], [b, 0, c, 0], [0, b, 0, c]])


def cv_predict(x: np.ndarray, p: np.ndarray, f: np.ndarray, q: np.ndarray) -> None:
    """In place: x (n, 4) <- F x, P (n, 4, 4) <- F P F^T + Q (filterpy KalmanFilter.predict)."""
    x[:] = x @ f.T
    p[:] = f @ p @ f.T + q


def cv_update(x: np.ndarray, p: np.ndarray, z: np.ndarray, r: float) -> None:
    """In place, for positions z (n, 2) with noise variance r [m^2] per axis:
    K = P H^T (H P H^T + R)^-1, x <- x + K (z - H x), P <- (I - K H) P (H picks x, y)."""
    s00, s01 = p[:, 0, 0] + r, p[:, 0, 1]  # S = H P H^T + R, R = r I
    s10, s11 = p[:, 1, 0], p[:, 1, 1] + r
    det = s00 * s11 - s01 * s10
    s_inv = np.empty((len(p), 2, 2))
    np.divide(s11, det, out=s_inv[:, 0, 0])
    np.divide(-s01, det, out=s_inv[:, 0, 1])
    np.divide(-s10, det, out=s_inv[:, 1, 0])
    np.divide(s00, det, out=s_inv[:, 1, 1])
    k = p[:, :, :2] @ s_inv  # (n, 4, 2)
    innovation = z - x[:, :2]
    x += (k @ innovation[:, :, None])[:, :, 0]
    p -= k @ p[:, :2, :]


# -- the scan tracker ----------------------------------------------------------------------


class ScanTrackerConfig(FiniteModel):
    """Defaults: the simulator's lidar (360 beams at 0.45 m, shins) and camera (320 px wide,
    86.07 degrees horizontal: CameraConfig's 70 degree fovy at 4:3), 10 Hz control ticks."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    clusters: ClusterConfig = Field(
        default_factory=ClusterConfig, description="scan segmentation and person size"
    )
    centre_offset: float = Field(
        0.05,
        ge=0.0,
        description="a cluster's centroid is moved this far away from the sensor: the lidar "
        "sees the front of the legs, the person's centre is behind it (half a shin, the "
        "simulator's 0.055 m capsule) [m]",
    )
    body_margin: float = Field(
        0.1,
        ge=0.0,
        description="body radius = half the cluster width + this (the arms and torso reach "
        "about 0.1 m beyond the legs' outer edges) [m]",
    )
    radius_min: float = Field(0.2, gt=0.0, description="smallest reported body radius [m]")
    radius_max: float = Field(
        0.45, gt=0.0, description="largest reported body radius (the scenario schema's 0.5) [m]"
    )
    radius_smoothing: float = Field(
        0.2, gt=0.0, le=1.0, description="weight of a new radius measurement (EMA) [-]"
    )
    measurement_std: float = Field(
        0.08,
        gt=0.0,
        description="position noise of a cluster centroid (legs swinging and hiding each "
        "other move it by about 0.1 m) [m]",
    )
    accel_std: float = Field(
        1.0,
        gt=0.0,
        description="process noise: white acceleration std of a walking person (ordinary "
        "walking changes speed by well under 1 m/s per second) [m/s^2]",
    )
    initial_velocity_std: float = Field(
        1.0, gt=0.0, description="velocity std of a new track (walking speed ~1.3 m/s) [m/s]"
    )
    gate: float = Field(
        0.5,
        gt=0.0,
        le=100.0,
        description="a cluster farther than this from a track's predicted position is not "
        "assigned to it [m], at most 100 (no person moves farther between two scans; it keeps "
        "every in-gate total below the assignment's 1e6 filler cost)",
    )
    confirm_hits: int = Field(
        3, ge=1, description="hits before a tentative track is established (N of M-of-N) [-]"
    )
    max_misses: int = Field(
        10, ge=1, description="an established track is dropped after this many missed ticks [-]"
    )
    max_coast_time: float = Field(
        1.0, gt=0.0, description="a track unseen for longer than this is dropped [s]"
    )
    confirm_displacement: float = Field(
        0.5,
        gt=0.0,
        description="a track is a person once its position moved this far from its birth "
        "(a pillar's centroid shifts by at most about half its width as the robot passes) [m]",
    )
    camera_fov: float = Field(
        86.07,
        gt=0.0,
        lt=180.0,
        description="horizontal field of view of the camera whose boxes are fused [deg] "
        "(sim CameraConfig.fovx)",
    )
    image_width: int = Field(
        320, ge=1, description="width of the camera image the boxes are in [px]"
    )
    camera_forward: float = Field(
        0.10, description="camera ahead of the robot's centre [m] (sim mount_forward)"
    )
    bearing_margin: float = Field(
        2.0,
        ge=0.0,
        description="a track matches a person box when its bearing is within the box's "
        "bearing extent grown by this on each side [deg]",
    )


@register_tracker("scan", options=ScanTrackerConfig)
class ScanTracker:
    """People from scan clusters, a CV Kalman filter per track, camera boxes for confirmation.

    The tracks are parallel arrays (state, covariance, counters), created, stepped and deleted
    together; see the module docstring for the life of a track.
    """

    name = "scan"

    def __init__(self, config: ScanTrackerConfig | None = None) -> None:
        self.config = config or ScanTrackerConfig()
        self.reset()

    def reset(self) -> None:
        self._t: float | None = None
        self._next_id = 1
        self.x = np.zeros((0, 4))  # [x, y, vx, vy] world frame
        self.p = np.zeros((0, 4, 4))
        self.ids = np.zeros(0, dtype=int)
        self.hits = np.zeros(0, dtype=int)
        self.misses = np.zeros(0, dtype=int)
        self.last_seen = np.zeros(0)  # [s]
        self.birth = np.zeros((0, 2))  # first measured position [m]
        self.person = np.zeros(0, dtype=bool)
        self.radius = np.zeros(0)

    # -- one tick ------------------------------------------------------------------------
    def update(self, obs: Observation, detections: Sequence[Detection] = ()) -> list[TrackedPerson]:
        state, t = obs.state, float(obs.t)
        if not (math.isfinite(t) and all(map(math.isfinite, (state.x, state.y, state.theta)))):
            return []
        if self._t is not None and t < self._t:
            self.reset()  # time ran backwards: a new episode
        if self._t is not None and t > self._t:
            cfg = self.config
            dt = t - self._t
            cv_predict(self.x, self.p, cv_transition(dt), cv_process_noise(dt, cfg.accel_std))
        self._t = t
        z, width = self.measure(obs)
        matched, unmatched = self.associate(z)
        self.correct(matched, z, width, t)
        self.prune(t)
        self.birth_tracks(z[unmatched], width[unmatched], t)
        self.fuse(detections, state)
        moved = np.hypot(*(self.x[:, :2] - self.birth).T) >= self.config.confirm_displacement
        self.person |= moved & (self.hits >= self.config.confirm_hits)
        return self.people()

    def measure(self, obs: Observation) -> tuple[np.ndarray, np.ndarray]:
        """Person-sized cluster positions (K, 2) in the world frame and their widths (K,)."""
        cfg = self.config
        if obs.scan is not None:
            scan = obs.scan
            increment = float(scan.angle_increment)
            if not math.isfinite(increment):
                return np.zeros((0, 2)), np.zeros(0)
            points, index = scan_points(scan.ranges, scan.angle_min, increment, scan.range_max)
            beams = max(len(scan.ranges), 1)
            ring = abs(increment) * beams >= 2 * math.pi - 1e-6
        else:  # the world-frame hit points, in beam order, of a full ring (the simulator's)
            points = world_to_robot(np.asarray(obs.obstacles, dtype=float), obs.state)
            increment, index, beams, ring = 0.0, np.arange(len(points)), len(points), True
        beams = max(beams, 1)
        centroid, width = person_clusters(points, index, beams, increment, ring, cfg.clusters)
        if len(centroid) == 0:
            return np.zeros((0, 2)), np.zeros(0)
        dist = np.maximum(np.hypot(*centroid.T), 1e-9)
        centroid = centroid * ((dist + cfg.centre_offset) / dist)[:, None]
        return robot_to_world(centroid, obs.state), width

    def associate(self, z: np.ndarray) -> tuple[list[tuple[int, int]], np.ndarray]:
        """Optimal assignment of clusters to predicted tracks within the gate: the (track,
        cluster) pairs and the indices of the clusters left over."""
        n, k = len(self.x), len(z)
        if n == 0 or k == 0:
            return [], np.arange(k)
        cost = np.hypot(self.x[:, None, 0] - z[None, :, 0], self.x[:, None, 1] - z[None, :, 1])
        gated = np.where(cost <= self.config.gate, cost, 1e6)
        rows, cols = linear_sum_assignment(gated)
        ok = cost[rows, cols] <= self.config.gate  # not `gated`: a gate above the 1e6 filler
        pairs = list(zip(rows[ok].tolist(), cols[ok].tolist(), strict=True))
        left = np.ones(k, dtype=bool)
        left[cols[ok]] = False
        return pairs, np.flatnonzero(left)

    def correct(
        self, pairs: list[tuple[int, int]], z: np.ndarray, width: np.ndarray, t: float
    ) -> None:
        """Kalman update of the matched tracks; hit and miss counters of all."""
        cfg = self.config
        self.misses += 1
        if not pairs:
            return
        rows = np.array([r for r, _ in pairs])
        cols = np.array([c for _, c in pairs])
        x, p = self.x[rows], self.p[rows]
        cv_update(x, p, z[cols], cfg.measurement_std**2)
        self.x[rows], self.p[rows] = x, p
        self.hits[rows] += 1
        self.misses[rows] = 0
        self.last_seen[rows] = t
        a = cfg.radius_smoothing
        self.radius[rows] = (1 - a) * self.radius[rows] + a * self._radius(width[cols])

    def prune(self, t: float) -> None:
        """Drop tentative tracks at their first miss, established ones after the miss limit."""
        cfg = self.config
        tentative = self.hits < cfg.confirm_hits
        dead = (
            (tentative & (self.misses > 0))
            | (self.misses > cfg.max_misses)
            | (t - self.last_seen > cfg.max_coast_time)
        )
        if dead.any():
            self._keep(~dead)

    def birth_tracks(self, z: np.ndarray, width: np.ndarray, t: float) -> None:
        """A tentative track at each cluster no track took: at rest, velocity unknown."""
        cfg = self.config
        k = len(z)
        if k == 0:
            return
        x = np.zeros((k, 4))
        x[:, :2] = z
        p = np.zeros((k, 4, 4))
        p[:, 0, 0] = p[:, 1, 1] = cfg.measurement_std**2
        p[:, 2, 2] = p[:, 3, 3] = cfg.initial_velocity_std**2
        self.x = np.concatenate([self.x, x])
        self.p = np.concatenate([self.p, p])
        self.ids = np.concatenate([self.ids, np.arange(self._next_id, self._next_id + k)])
        self._next_id += k
        self.hits = np.concatenate([self.hits, np.ones(k, dtype=int)])
        self.misses = np.concatenate([self.misses, np.zeros(k, dtype=int)])
        self.last_seen = np.concatenate([self.last_seen, np.full(k, t)])
        self.birth = np.concatenate([self.birth, z])
        self.person = np.concatenate([self.person, np.zeros(k, dtype=bool)])
        self.radius = np.concatenate([self.radius, self._radius(width)])

    def fuse(self, detections: Sequence[Detection], state: RobotState) -> None:
        """Mark as a person the nearest seen track inside each camera `person` box's bearings.

        A pixel column u looks along the bearing atan((W/2 - u) / f), f = (W/2) / tan(fov/2),
        from the camera (at camera_forward on the robot's x axis; bearings > 0 to the left).
        """
        cfg = self.config
        boxes = [d.box for d in detections if d.kind == "person"]
        seen = np.flatnonzero(self.misses == 0)
        if not boxes or len(seen) == 0:
            return
        local = world_to_robot(self.x[seen, :2], state)
        cam_x = local[:, 0] - cfg.camera_forward
        bearing = np.arctan2(local[:, 1], cam_x)
        dist = np.hypot(cam_x, local[:, 1])
        half = cfg.image_width / 2
        focal = half / math.tan(math.radians(cfg.camera_fov) / 2)
        margin = math.radians(cfg.bearing_margin)
        box = np.asarray(boxes, dtype=float)
        left = np.arctan((half - box[:, 0]) / focal) + margin  # x1: the box's left edge
        right = np.arctan((half - box[:, 2]) / focal) - margin
        inside = (
            (bearing[None, :] <= left[:, None])
            & (bearing[None, :] >= right[:, None])
            & (cam_x[None, :] > 0)
        )
        for row in inside:
            if row.any():
                candidates = np.flatnonzero(row)
                self.person[seen[candidates[np.argmin(dist[candidates])]]] = True

    def people(self) -> list[TrackedPerson]:
        """The established person tracks, sorted by id (ids only grow, so in array order)."""
        report = np.flatnonzero(self.person & (self.hits >= self.config.confirm_hits))
        if len(report) == 0:
            return []
        std = np.sqrt(np.diagonal(self.p[report], axis1=1, axis2=2))
        rows = zip(
            self.ids[report].tolist(),
            self.x[report].tolist(),
            self.radius[report].tolist(),
            ((std[:, 0] + std[:, 1]) / 2).tolist(),
            ((std[:, 2] + std[:, 3]) / 2).tolist(),
            strict=True,
        )
        return [
            TrackedPerson(id=i, x=x, y=y, vx=vx, vy=vy, radius=r, position_std=ps, velocity_std=vs)
            for i, (x, y, vx, vy), r, ps, vs in rows
        ]

    def _radius(self, width: np.ndarray) -> np.ndarray:
        cfg = self.config
        return np.minimum(np.maximum(width / 2 + cfg.body_margin, cfg.radius_min), cfg.radius_max)

    def _keep(self, keep: np.ndarray) -> None:
        for name in ("x", "p", "ids", "hits", "misses", "last_seen", "birth", "person", "radius"):
            setattr(self, name, getattr(self, name)[keep])
