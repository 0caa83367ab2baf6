"""Person-sized clusters in a planar scan: jump-distance segmentation, leg pairing, size filter.

A person at lidar height (0.45 m in the simulator: the shins) is one or two small segments of
an ordered scan. The classic leg detectors (Arras, Mozos, Burgard 2007, "Using Boosted Features
for the Detection of People in 2D Range Data"; Leigh et al. 2015, ROS leg_tracker) split the
scan where two consecutive points are farther apart than a jump distance, then pair the legs.
That is what this module does, in numpy, on the scan's own beam order:

1. segment: a break wherever consecutive hit points are farther apart than
   max(jump_distance, jump_beam_factor * r * angle_increment) (the second term grows the
   threshold with range, where the beams themselves are that far apart: an adaptive breakpoint
   after Borges and Aldon 2004); a full ring closes (the last point is next to the first);
2. keep the small segments (width <= max_width; a wall is wider and is dropped here), then
   merge those whose centroids lie within merge_distance (two legs of one person, up to about
   0.4 m apart mid-stride), transitively: the near pairs (`near_pairs`), then the connected
   components by label propagation (a transitive closure by squaring the n x n matrix cost
   about 50 ms for the ~190 small segments of a random 360-beam scan, this under 1 ms);
3. keep the merged clusters of person size (min_width..max_width, at least min_points).

Why not scikit-learn (DBSCAN): it does not know the beam order, costs about 1 ms per 360
points on this machine (the tracker's whole budget is 0.5 ms), and single-linkage over all
points would chain a person to the wall they walk along; the ordered scan gives the same
neighbourhoods for free.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from pydantic import ConfigDict, Field
from scipy.spatial import cKDTree

from vlm_social_nav.finite import FiniteModel


class ClusterConfig(FiniteModel):
    """Segmentation and size filter; defaults for a 1-degree lidar ring at shin height."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    jump_distance: float = Field(
        0.13,
        gt=0.0,
        description="break the scan where consecutive points are farther apart [m] "
        "(Leigh et al. 2015, leg_tracker cluster_dist_euclid = 0.13 m)",
    )
    jump_beam_factor: float = Field(
        2.5,
        ge=0.0,
        description="grow the jump distance to this many beam spacings r*dtheta at range r [-] "
        "(adaptive breakpoint, Borges and Aldon 2004)",
    )
    merge_distance: float = Field(
        0.45,
        gt=0.0,
        description="merge small segments whose centroids are this close (two legs of one "
        "person: 0.2 m apart standing, up to about 0.4 m mid-stride) [m]",
    )
    min_width: float = Field(
        0.04,
        ge=0.0,
        description="narrowest person cluster (one shin seen at range, about 0.1 m) [m]",
    )
    max_width: float = Field(
        0.8,
        gt=0.0,
        description="widest person cluster (two legs mid-stride plus margin, about 0.5 m; "
        "Arras et al. 2007 report people segments below 0.8 m) [m]",
    )
    min_points: int = Field(2, ge=1, description="fewest scan points in a person cluster [-]")
    foreground_margin: float = Field(
        0.1,
        ge=0.0,
        description="a cluster is dropped when a neighbouring beam returns nearer than its end "
        "by more than this (it is behind something, or a wall fragment at a grazing angle, "
        "whose consecutive ranges differ by more than the jump distance) [m]",
    )
    max_range: float = Field(
        10.0, gt=0.0, description="clusters farther from the sensor are ignored [m]"
    )


def scan_points(
    ranges: np.ndarray, angle_min: float, angle_increment: float, range_max: float
) -> tuple[np.ndarray, np.ndarray]:
    """Hit points (M, 2) in the sensor frame, in beam order, and their beam indices (M,).

    Beams without a finite hit in (0, range_max) are dropped (inf, NaN, zero, negative).
    """
    r = np.asarray(ranges, dtype=float).reshape(-1)
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(r) & (r > 0.0) & (r < range_max)
    index = np.flatnonzero(ok)
    cos, sin = beam_directions(float(angle_min), float(angle_increment), len(r))
    r = r[ok]
    points = np.empty((len(index), 2))
    np.multiply(r, cos[index], out=points[:, 0])
    np.multiply(r, sin[index], out=points[:, 1])
    return points, index


@lru_cache(maxsize=8)
def beam_directions(
    angle_min: float, angle_increment: float, beams: int
) -> tuple[np.ndarray, np.ndarray]:
    """cos and sin (read-only, (beams,)) of the beam angles angle_min + angle_increment * k: a
    lidar's beams keep their angles from scan to scan, so they are worked out once."""
    angles = angle_min + angle_increment * np.arange(beams)
    cos, sin = np.cos(angles), np.sin(angles)
    cos.flags.writeable = sin.flags.writeable = False
    return cos, sin


def person_clusters(
    points: np.ndarray,
    beam_index: np.ndarray,
    beams: int,
    angle_increment: float,
    ring: bool,
    config: ClusterConfig,
) -> tuple[np.ndarray, np.ndarray]:
    """Centroids (K, 2) and widths (K,) of the person-sized clusters of ordered scan points.

    `points` (M, 2) in the sensor frame, in beam order; `beam_index` (M,) their beams (of
    `beams`; two points are neighbours when their beams are); `angle_increment` [rad] the beam
    spacing (0 when unknown: the fixed jump distance only); `ring`: the beams close a circle
    (the last point is next to the first).

    A cluster is kept only where it is in the foreground: no neighbouring beam just outside it
    returns nearer than its own end by more than `foreground_margin`. A person stands in front
    of what is around them; a fragment of a wall seen at a grazing angle (its points farther
    apart than the jump distance, sliding along the wall as the robot moves) has its nearer
    neighbour on one side and is dropped.
    """
    empty = np.zeros((0, 2)), np.zeros(0)
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    beam_index = np.asarray(beam_index).reshape(-1)
    if not np.isfinite(points).all():  # the rows with a NaN or inf go
        finite = np.isfinite(points).all(axis=1)
        points, beam_index = points[finite], beam_index[finite]
    m = len(points)
    if m == 0:
        return empty
    ranges = np.hypot(points[:, 0], points[:, 1])

    # 1. segments: a break after point i when the jump to point i + 1 is too long
    thresholds = np.maximum(
        config.jump_distance, config.jump_beam_factor * abs(angle_increment) * ranges
    )
    successor = np.empty_like(points)
    successor[:-1], successor[-1] = points[1:], points[0]
    gap = successor - points
    breaks = np.hypot(gap[:, 0], gap[:, 1]) > thresholds
    breaks[-1] |= not ring or not breaks.any()
    if not breaks[-1]:  # a ring whose first segment goes on from its last: start after a break
        shift = int(np.flatnonzero(breaks)[-1]) + 1  # (k + shift) % m for k = 0 .. m - 1
        order = np.arange(shift, shift + m)
        order[m - shift :] -= m
        points, ranges, beam_index, breaks = (
            points[order],
            ranges[order],
            beam_index[order],
            breaks[order],
        )
    ends = np.flatnonzero(breaks)
    starts = np.concatenate([[0], ends[:-1] + 1])
    count = ends - starts + 1
    chord = points[ends] - points[starts]
    small = np.flatnonzero(np.hypot(chord[:, 0], chord[:, 1]) <= config.max_width)
    if len(small) == 0:
        return empty

    # 2. merge small segments whose centroids are near (the legs of one person) into clusters
    total = np.zeros((m + 1, 2))
    np.cumsum(points, axis=0, out=total[1:])
    centroid = (total[ends[small] + 1] - total[starts[small]]) / count[small, None]
    n_small = len(small)
    i, j = near_pairs(centroid, config.merge_distance)
    # the components (transitively near), each labelled by its lowest segment
    root = _lowest_in_component(n_small, i, j)
    is_root = root == np.arange(n_small)
    comp = (np.cumsum(is_root) - 1)[root]
    n_comp = int(is_root.sum())
    cluster = np.full(len(ends), -1)
    cluster[small] = comp

    # 3. foreground test at each boundary: segment k's last point, segment k + 1's first
    nxt = np.arange(1, len(ends) + 1)
    nxt[-1] = 0
    a, b = ends, starts[nxt]
    check = ((beam_index[b] - beam_index[a]) % max(beams, 1) == 1) & (cluster != cluster[nxt])
    if not ring:
        check[-1] = False
    margin = config.foreground_margin
    bad = np.zeros(n_comp + 1, dtype=bool)  # slot -1: "not a cluster"
    bad[cluster[check & (ranges[b] < ranges[a] - margin)]] = True
    bad[cluster[nxt][check & (ranges[a] < ranges[b] - margin)]] = True

    # 4. size of the merged clusters
    point_cluster = np.repeat(cluster, count)
    keep = point_cluster >= 0
    labels, pts = point_cluster[keep], points[keep]
    n_points = np.bincount(labels, minlength=n_comp)
    centre = np.empty((n_comp, 2))
    centre[:, 0] = np.bincount(labels, pts[:, 0], n_comp)
    centre[:, 1] = np.bincount(labels, pts[:, 1], n_comp)
    centre /= n_points[:, None]
    offset = pts - centre[labels]
    width = np.zeros(n_comp)
    np.maximum.at(width, labels, 2.0 * np.hypot(offset[:, 0], offset[:, 1]))
    ok = (
        (n_points >= config.min_points)
        & (width >= config.min_width)
        & (width <= config.max_width)
        & (np.hypot(centre[:, 0], centre[:, 1]) <= config.max_range)
        & ~bad[:n_comp]
    )
    return centre[ok], width[ok]


PAIRS_BY_MATRIX = 48  # up to this many segments, near_pairs tests every pair [-]


def near_pairs(centroid: np.ndarray, distance: float) -> tuple[np.ndarray, np.ndarray]:
    """The pairs (i, j), i < j, of centroids (n, 2) with |c_i - c_j|^2 < distance^2, as two
    index arrays (in no particular order).

    Up to `PAIRS_BY_MATRIX` centroids every pair is tested at once (an n x n matrix: about
    15-20 us for the 10-30 small segments of a scan, where a KD-tree costs 25-40 us); more
    (a random scan has about 190) get candidate pairs from a KD-tree, with a radius a little
    wider than `distance` so that no pair is missed by the tree's own rounding, then the same
    exact test. Both give the same pairs.
    """
    if len(centroid) <= PAIRS_BY_MATRIX:
        dx = centroid[:, None, 0] - centroid[None, :, 0]
        dy = centroid[:, None, 1] - centroid[None, :, 1]
        i, j = np.nonzero(np.triu(dx * dx + dy * dy < distance**2, 1))
        return i, j
    pairs = cKDTree(centroid).query_pairs(distance * (1 + 1e-6), output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    dx = centroid[i, 0] - centroid[j, 0]
    dy = centroid[i, 1] - centroid[j, 1]
    near = dx * dx + dy * dy < distance**2
    return i[near], j[near]


def _lowest_in_component(n: int, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """(n,) the lowest node of each node's connected component, for the edges (i, j).

    Labels start as the nodes themselves and only ever take a neighbour's or a label's
    label, so each stays a node of its own component; both ends of every edge take the
    smaller label, then every label jumps to its label's label. At the fixed point the
    label is constant along every edge, so constant on the component, and the component's
    lowest node, which never changes its own label, holds it.
    """
    label = np.arange(n)
    if len(i) == 0:
        return label
    while True:
        before = label.copy()
        np.minimum.at(label, i, label[j])
        np.minimum.at(label, j, label[i])
        label = label[label]
        if np.array_equal(label, before):
            return label
