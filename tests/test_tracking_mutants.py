"""The scan tracker's bookkeeping, method by method, with exact numbers: the cases that tell
the mutants of perception/tracking.py apart (make mutants MODULE=perception/tracking.py).
Defaults: measurement_std 0.08 m, initial_velocity_std 1.0 m/s, gate 0.5 m, confirm_hits 3,
max_misses 10, max_coast_time 1.0 s, body_margin 0.1 m, radius in [0.2, 0.45] m."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vlm_social_nav.io import InputError
from vlm_social_nav.perception.tracking import (
    _OPTIONS,
    TRACKERS,
    GroundTruthTracker,
    GroundTruthTrackerConfig,
    ScanTracker,
    ScanTrackerConfig,
    cv_update,
    make_tracker,
    register_tracker,
    tracker_options,
)
from vlm_social_nav.types import (
    Detection,
    LaserScan,
    Observation,
    PersonState,
    RobotState,
    SceneDescription,
)


def born(*points, t=0.0, width=0.3, config=None) -> ScanTracker:
    tracker = ScanTracker(config)
    z = np.array(points, dtype=float)
    tracker.birth_tracks(z, np.full(len(z), width), t)
    return tracker


def test_a_new_track_is_at_rest_with_the_measurement_and_velocity_variances() -> None:
    tracker = born((1.0, 2.0), (3.0, -1.0))
    np.testing.assert_array_equal(tracker.x, [[1.0, 2.0, 0.0, 0.0], [3.0, -1.0, 0.0, 0.0]])
    expected = np.diag([0.08**2, 0.08**2, 1.0, 1.0])
    np.testing.assert_allclose(tracker.p[0], expected)
    np.testing.assert_allclose(tracker.p[1], expected)
    wide = born((0.0, 0.0), config=ScanTrackerConfig(measurement_std=0.5, initial_velocity_std=0.5))
    np.testing.assert_allclose(wide.p[0], np.diag([0.25, 0.25, 0.25, 0.25]))
    assert tracker.hits.tolist() == [1, 1] and tracker.misses.tolist() == [0, 0]
    assert tracker.hits.dtype.kind == "i" and tracker.misses.dtype.kind == "i"
    assert tracker.last_seen.tolist() == [0.0, 0.0] and not tracker.person.any()


def test_ids_count_up_across_births() -> None:
    tracker = born((1.0, 2.0), (3.0, -1.0))
    tracker.birth_tracks(np.array([[5.0, 5.0], [6.0, 6.0]]), np.full(2, 0.3), 0.5)
    tracker.birth_tracks(np.array([[7.0, 7.0]]), np.full(1, 0.3), 1.0)
    assert tracker.ids.tolist() == [1, 2, 3, 4, 5]


def test_the_body_radius_from_the_cluster_width() -> None:
    tracker = ScanTracker()
    # width / 2 + 0.1, clipped to [0.2, 0.45]: 0.3 -> 0.25, 0.0 -> 0.2, 1.0 -> 0.45
    np.testing.assert_allclose(tracker._radius(np.array([0.3, 0.0, 1.0])), [0.25, 0.2, 0.45])


def test_association_gate_is_inclusive_and_leftovers_are_listed() -> None:
    tracker = born((0.0, 0.0), (10.0, 0.0))
    # cluster 0 exactly at the gate (0.5 m) from track 0; cluster 1 far from both
    pairs, left = tracker.associate(np.array([[0.5, 0.0], [5.0, 0.0]]))
    assert pairs == [(0, 0)] and left.tolist() == [1]
    pairs, left = tracker.associate(np.array([[0.75, 0.0]]))  # beyond the gate: a new track
    assert pairs == [] and left.tolist() == [0]
    pairs, left = ScanTracker().associate(np.array([[0.0, 0.0]]))  # no tracks
    assert pairs == [] and left.tolist() == [0]
    pairs, left = tracker.associate(np.zeros((0, 2)))  # no clusters
    assert pairs == [] and left.tolist() == []


def test_prune_edges() -> None:
    tracker = born((0.0, 0.0), (5.0, 0.0), (9.0, 0.0))
    # track 0: established (hits = confirm_hits = 3) with one miss: kept; track 1: tentative
    # (2 hits) with one miss: dropped; track 2: last seen exactly max_coast_time ago: kept
    tracker.hits[:] = [3, 2, 3]
    tracker.misses[:] = [1, 1, 0]
    tracker.prune(1.0)
    assert tracker.ids.tolist() == [1, 3]
    # ten misses is the limit (kept), eleven is not; 1.25 s unseen is too long
    tracker = born((0.0, 0.0), (5.0, 0.0), (9.0, 0.0))
    tracker.hits[:] = [5, 5, 5]
    tracker.misses[:] = [10, 11, 0]
    tracker.last_seen[:] = [0.5, 0.5, 0.0]
    tracker.prune(1.25)
    assert tracker.ids.tolist() == [1]


def test_cv_update_matches_the_textbook_kalman_update() -> None:
    # a covariance with x-y correlation, checked against K = P H^T (H P H^T + R)^-1 by inv()
    p0 = np.array(
        [[0.5, 0.25, 0.1, 0.0], [0.25, 1.0, 0.0, 0.2], [0.1, 0.0, 1.0, 0.0], [0.0, 0.2, 0.0, 1.0]]
    )
    x0 = np.array([0.0, 0.0, 0.5, 0.0])
    z = np.array([1.0, 2.0])
    h = np.eye(4)[:2]
    k = p0 @ h.T @ np.linalg.inv(h @ p0 @ h.T + 0.04 * np.eye(2))
    x, p = x0[None].copy(), p0[None].copy()
    cv_update(x, p, z[None], 0.04)
    np.testing.assert_allclose(x[0], x0 + k @ (z - h @ x0))
    np.testing.assert_allclose(p[0], (np.eye(4) - k @ h) @ p0, atol=1e-12)


def test_people_report_the_mean_position_and_velocity_sigmas_and_the_radius() -> None:
    tracker = born((1.0, 2.0), width=0.5)  # radius 0.5 / 2 + 0.1 = 0.35
    tracker.person[:] = True
    tracker.hits[:] = 3
    tracker.p[0] = np.diag([0.04, 0.16, 0.25, 1.0])  # sigmas 0.2, 0.4, 0.5, 1.0
    (person,) = tracker.people()
    assert (person.id, person.x, person.y, person.radius) == (1, 1.0, 2.0, 0.35)
    assert abs(person.position_std - 0.3) < 1e-15 and abs(person.velocity_std - 0.75) < 1e-15


# -- fuse: camera boxes mark the nearest seen track inside their bearings ---------------------
# A camera 200 px wide whose tan(fov / 2) = 0.5: half = 100 px, focal = 100 / 0.5 = 200 px, so a
# column u looks along atan((100 - u) / 200). Robot at the origin facing +x, camera 0.1 m ahead.
HALF_TAN = 0.5
FUSE = dict(image_width=200, camera_fov=2 * math.degrees(math.atan(HALF_TAN)), camera_forward=0.1)
ORIGIN = RobotState(0.0, 0.0, 0.0)


def fused(
    points: list[tuple[float, float]], box: tuple[float, ...], margin: float = 0.0
) -> list[bool]:
    """Which of the tracks born at `points` one person box marks."""
    tracker = born(*points, config=ScanTrackerConfig(bearing_margin=margin, **FUSE))
    tracker.fuse([Detection(kind="person", box=box)], ORIGIN)  # type: ignore[arg-type]
    return tracker.person.tolist()


def at_bearing(bearing: float, cam_x: float = 2.0) -> tuple[float, float]:
    """The world point `cam_x` ahead of the camera at `bearing` [rad] from it."""
    return (cam_x + 0.1, cam_x * math.tan(bearing))


def test_fuse_box_bearings_use_the_focal_length_and_the_right_edge() -> None:
    """Box (0, _, 50, _): bearings from atan(100/200) = 0.4636 (left) down to atan(50/200) =
    0.2450 (right). 0.35 rad is inside (a focal of 100 * 0.5 = 50 would give [0.785, 1.107]:
    outside); 0.5 rad is outside ((100 - u) * focal would make the left edge ~pi/2: inside);
    0.2 rad is outside (reading y2 = 190 as the right edge would give atan(-90/200) < 0: inside)."""
    assert fused([at_bearing(0.35)], (0.0, 0.0, 50.0, 190.0)) == [True]
    assert fused([at_bearing(0.5)], (0.0, 0.0, 50.0, 190.0)) == [False]
    assert fused([at_bearing(0.2)], (0.0, 0.0, 50.0, 190.0)) == [False]


def test_fuse_box_edges_are_inclusive_and_the_track_must_be_ahead_of_the_camera() -> None:
    """A box edge at the centre column u = 100 looks along bearing atan(0 / 200) = 0 exactly; a
    track on the camera's axis (y = 0) is at bearing 0: on the edge, so inside (<=, >=)."""
    assert fused([(2.0, 0.0)], (100.0, 0.0, 150.0, 50.0)) == [True]  # on the left edge
    assert fused([(2.0, 0.0)], (50.0, 0.0, 100.0, 50.0)) == [True]  # on the right edge
    # cam_x = 0.6 - 0.1 = 0.5 m ahead of the camera: seen (a threshold of 1 m would not)
    assert fused([(0.6, 0.0)], (50.0, 0.0, 150.0, 50.0)) == [True]
    # at the camera itself (cam_x = 0.1 - 0.1 = 0, arctan2(0, 0) = 0 in the box): not ahead
    assert fused([(0.1, 0.0)], (50.0, 0.0, 150.0, 50.0)) == [False]
    # behind the robot, x = -0.05: cam_x = -0.15 < 0 (adding the 0.1 would give +0.05: ahead)
    assert fused([(-0.05, 0.0)], (50.0, 0.0, 150.0, 50.0)) == [False]


def test_fuse_grows_the_box_by_the_margin_on_both_sides() -> None:
    """Margin 2 deg = 0.0349 rad. Box (50, _, 100, _): bearings [0, atan(50/200) = 0.2450]; grown:
    [-0.0349, 0.2799]. A track 1 deg beyond either edge is inside only if the margin widens the
    box on that side."""
    one = math.radians(1.0)
    assert fused([at_bearing(math.atan(0.25) + one)], (50.0, 0.0, 100.0, 50.0), 2.0) == [True]
    assert fused([at_bearing(-one)], (50.0, 0.0, 100.0, 50.0), 2.0) == [True]
    assert fused([at_bearing(math.atan(0.25) + 3 * one)], (50.0, 0.0, 100.0, 50.0), 2.0) == [False]


def test_fuse_marks_only_the_nearest_track_inside_a_box() -> None:
    """Two tracks on the camera axis, 3.9 m and 1.9 m from the camera: the nearer (second) one
    is the person, not the first in array order."""
    assert fused([(4.0, 0.0), (2.0, 0.0)], (50.0, 0.0, 150.0, 50.0)) == [False, True]


# -- the registry and make_tracker's errors ---------------------------------------------------


class _Dummy:
    def __init__(self, config: ScanTrackerConfig) -> None:
        self.config = config


def test_a_registered_tracker_is_built_from_its_own_options_model() -> None:
    """register_tracker stores both the class and the options model under the name."""
    name = "_survtrack_dummy"
    try:
        register_tracker(name, options=ScanTrackerConfig)(_Dummy)
        assert tracker_options(name) is ScanTrackerConfig
        built = make_tracker(name, gate=0.7)
        assert isinstance(built, _Dummy) and built.config.gate == 0.7
    finally:
        TRACKERS._entries.pop(name, None)
        _OPTIONS.pop(name, None)


def test_make_tracker_errors_list_allowed_keys_and_join_problems_with_semicolons() -> None:
    """An unknown key names the model's keys (format_validation_error needs the model for
    that); two problems become one line, "PROBLEM; PROBLEM"."""
    with pytest.raises(InputError) as info:
        make_tracker("scan", gatee=1.0)
    assert "allowed keys:" in str(info.value) and "confirm_hits" in str(info.value)
    with pytest.raises(InputError) as info:
        make_tracker("scan", gate=-1.0, confirm_hits=0)
    message = str(info.value)
    assert "\n" not in message and "XX" not in message
    first, second = message.split("; tracker 'scan'")
    assert first.startswith("tracker 'scan': field 'gate'")
    assert second.startswith(": field 'confirm_hits'")


# -- ground truth ----------------------------------------------------------------------------


def test_ground_truth_range_is_euclidean_and_inclusive_and_velocity_is_rotated() -> None:
    """max_range 5: a person at (3, 4) is exactly 5 m away (kept), one at (3, 4.5) is
    sqrt(9 + 20.25) = 5.41 m away (left out, though |x| = 3 < 5). Robot facing +x at the
    origin: world velocity = robot-frame velocity, so vy = +0.5 stays +0.5."""
    tracker = GroundTruthTracker(GroundTruthTrackerConfig(max_range=5.0))
    people = (
        PersonState(3.0, 4.0, 0.25, 0.5, 0.3, person_id=1),
        PersonState(3.0, 4.5, 0.0, 0.0, 0.3, person_id=2),
    )
    obs = Observation(t=0.0, state=ORIGIN, goal=(0.0, 0.0), scene=SceneDescription(people=people))
    out = tracker.update(obs)
    assert [p.id for p in out] == [1]
    assert (out[0].x, out[0].y, out[0].vx, out[0].vy) == (3.0, 4.0, 0.25, 0.5)


# -- update: time, bad poses, confirmation thresholds --------------------------------------


def empty_obs(t: float, state: RobotState = ORIGIN) -> Observation:
    """No scan and no obstacle points: no clusters, every track misses."""
    return Observation(t=t, state=state, goal=(0.0, 0.0))


def test_update_confirms_at_exactly_the_displacement_and_the_hit_count() -> None:
    """A track born at (0, 0), now at (0.5, 0) at rest with 3 hits: moved exactly
    confirm_displacement (0.5 m) with exactly confirm_hits (3): a person (>= both). Its miss
    this tick (no clusters) keeps it: established, 1 miss <= 10, unseen 0.5 s <= 1 s."""
    tracker = born((0.0, 0.0))
    tracker.x[0, :2] = (0.5, 0.0)
    tracker.hits[0] = 3
    tracker._t = 0.0
    people = tracker.update(empty_obs(0.5))
    assert [p.id for p in people] == [1] and people[0].x == 0.5


def test_update_at_the_same_time_keeps_the_tracks_and_a_bad_pose_changes_nothing() -> None:
    """t equal to the last tick is not time running backwards: no reset (the track stays, with
    one more miss). A non-finite pose at a finite time is ignored entirely: [] and no tick."""
    tracker = born((2.0, 0.0))
    tracker.hits[0] = 3
    tracker._t = 0.0
    tracker.update(empty_obs(0.0))
    assert tracker.ids.tolist() == [1] and tracker.misses.tolist() == [1]
    assert tracker.update(empty_obs(0.5, RobotState(math.nan, 0.0, 0.0))) == []
    assert tracker._t == 0.0 and tracker.misses.tolist() == [1]


def test_ids_stay_integers() -> None:
    """The id array is integer from the start, so ids reported to planners are ints."""
    tracker = ScanTracker()
    assert tracker.ids.dtype.kind == "i"
    tracker.birth_tracks(np.array([[1.0, 0.0]]), np.full(1, 0.3), 0.0)
    assert tracker.ids.dtype.kind == "i"


def test_correct_weighs_the_measurement_by_its_variance() -> None:
    """A new track (position variance 0.08^2) corrected by a cluster 1 m away with the same
    noise variance 0.08^2: gain 0.0064 / (0.0064 + 0.0064) = 1/2, so x = 0.5; the variance
    halves to 0.0032. Rounding error ~1e-16."""
    tracker = born((0.0, 0.0))
    tracker.correct([(0, 0)], np.array([[1.0, 0.0]]), np.array([0.3]), 0.1)
    np.testing.assert_allclose(tracker.x[0], [0.5, 0.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(tracker.p[0, 0, 0], 0.0032, rtol=1e-12)


# -- measure: empty results, the ring, the centre offset -----------------------------------


def test_measure_returns_empty_arrays_of_the_documented_shapes() -> None:
    """(0, 2) positions and (0,) widths, for a scan with a non-finite increment and for one with
    no returns."""
    tracker = ScanTracker()
    for inc in (math.nan, 0.01):
        scan = LaserScan(
            ranges=np.full(10, np.inf), angle_min=0.0, angle_increment=inc, range_max=30.0
        )
        z, width = tracker.measure(Observation(t=0.0, state=ORIGIN, goal=(0.0, 0.0), scan=scan))
        assert z.shape == (0, 2) and width.shape == (0,)


def seam_ranges(beams: int) -> np.ndarray:
    """Beams 0..4 at 1 m (a 4 degree, 0.07 m wide leg), the last beam at 0.3 m, the rest empty.
    If the beams close a ring, the last beam is the leg's neighbour and 0.7 m nearer: the leg is
    background and dropped; if not, the leg is a cluster."""
    ranges = np.full(beams, np.inf)
    ranges[:5] = 1.0
    ranges[-1] = 0.3
    return ranges


def test_measure_full_ring_joins_the_last_beam_to_the_first() -> None:
    """360 beams of 1 degree close the circle (360 deg >= 360 deg - 1e-6 rad): no cluster. 350
    beams (350 deg = 6.109 rad < 2 pi) do not: the leg is kept. The tolerance is inclusive:
    360 beams spanning exactly 2 pi - 1e-6 (float-exact for this increment) are a ring."""
    tracker = ScanTracker()
    short = (2 * math.pi - 1e-6) / 360  # 360 of these make exactly 2 pi - 1e-6: still a ring
    for beams, inc, expected in (
        (360, math.radians(1.0), 0),
        (360, short, 0),
        (350, math.radians(1.0), 1),
    ):
        scan = LaserScan(
            ranges=seam_ranges(beams), angle_min=-math.pi, angle_increment=inc, range_max=30.0
        )
        z, _ = tracker.measure(Observation(t=0.0, state=ORIGIN, goal=(0.0, 0.0), scan=scan))
        assert len(z) == expected, beams


def test_measure_obstacle_points_are_a_ring_and_get_the_centre_offset() -> None:
    """The simulator's obstacle points close a ring: a leg (points 0..4 at 1 m), a lone far
    point, then a point 0.3 m away next to the leg's first point only through the ring: no
    cluster. Alone, a leg at 0.5 m (points at -4..4 deg) is moved 0.05 m outward: its
    centroid at d = 0.5 * mean(cos(k deg)) on the x axis becomes d + 0.05."""
    tracker = ScanTracker()
    angles = np.radians(np.arange(-2.0, 3.0))
    leg = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    near = 0.3 * np.array([[math.cos(math.radians(-3.0)), math.sin(math.radians(-3.0))]])
    far = np.array([[0.0, 3.0]])  # between them: a lone point, farther than the leg's end
    points = np.concatenate([leg, far, near])
    ring = Observation(t=0.0, state=ORIGIN, goal=(0.0, 0.0), obstacles=points)
    assert len(tracker.measure(ring)[0]) == 0
    wide = np.radians(np.arange(-4.0, 5.0))  # 9 points, 0.07 m wide at 0.5 m
    leg = 0.5 * np.stack([np.cos(wide), np.sin(wide)], axis=1)
    z, _ = tracker.measure(Observation(t=0.0, state=ORIGIN, goal=(0.0, 0.0), obstacles=leg))
    d = 0.5 * float(np.mean(np.cos(wide)))
    np.testing.assert_allclose(z, [[d + 0.05, 0.0]], atol=1e-12)


def test_association_gate_is_bounded_below_the_filler_cost() -> None:
    """Out-of-gate costs are replaced by a 1e6 filler for the assignment, so the gate is at most
    100 m: any set of in-gate pairs (100 m each, fewer than 10^4 of them) costs less than one
    filler, and no in-gate pair is ever traded for an out-of-gate one. A gate of 100 m is taken,
    101 m is a one-line error; the pair check itself reads the real distance."""
    assert ScanTrackerConfig(gate=100.0).gate == 100.0
    with pytest.raises(ValueError, match="gate"):
        ScanTrackerConfig(gate=101.0)
    tracker = born((0.0, 0.0), config=ScanTrackerConfig(gate=100.0))
    pairs, left = tracker.associate(np.array([[100.5, 0.0], [99.0, 0.0]]))
    assert pairs == [(0, 1)] and left.tolist() == [0]  # 99 m: in the gate; 100.5 m: not


def test_association_prefers_the_track_within_the_gate_even_at_its_edge() -> None:
    """Tracks 0.75 m (beyond the 0.5 m gate) and exactly 0.5 m (inclusive: within) from one
    cluster: the cluster goes to the second track; only an out-of-gate track gets the filler."""
    tracker = born((0.75, 0.0), (0.5, 0.0))
    pairs, left = tracker.associate(np.array([[0.0, 0.0]]))
    assert pairs == [(1, 0)] and left.tolist() == []
