"""The scan tracker's bookkeeping, method by method, with exact numbers: the cases that tell
the mutants of perception/tracking.py apart (make mutants MODULE=perception/tracking.py).
Defaults: measurement_std 0.08 m, initial_velocity_std 1.0 m/s, gate 0.5 m, confirm_hits 3,
max_misses 10, max_coast_time 1.0 s, body_margin 0.1 m, radius in [0.2, 0.45] m."""

from __future__ import annotations

import math

import numpy as np

from vlm_social_nav.perception.tracking import ScanTracker, ScanTrackerConfig, cv_update
from vlm_social_nav.types import Detection, RobotState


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
