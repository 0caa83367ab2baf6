"""The lidar: ranges match analytic distances to walls and to a person's legs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vlm_social_nav.sim.scenario import parse_scenario
from vlm_social_nav.sim.world import World, WorldConfig
from vlm_social_nav.types import robot_to_world

HALF_X, HALF_Y, THICK = 5.0, 3.0, 0.1


def room(pedestrians=(), start=(0.0, 0.0, 0.0)):
    walls = [
        {"segment": [-HALF_X, HALF_Y, HALF_X, HALF_Y], "thickness": THICK},
        {"segment": [-HALF_X, -HALF_Y, HALF_X, -HALF_Y], "thickness": THICK},
        {"segment": [-HALF_X, -HALF_Y, -HALF_X, HALF_Y], "thickness": THICK},
        {"segment": [HALF_X, -HALF_Y, HALF_X, HALF_Y], "thickness": THICK},
    ]
    return parse_scenario({
        "name": "lidar_room", "expected": "none", "timeout": 10.0, "map": {"walls": walls},
        "robot": {"start": list(start), "goal": [4.0, 0.0]}, "pedestrians": list(pedestrians),
    })


def noiseless(**lidar) -> WorldConfig:
    return WorldConfig(lidar={"noise_std": 0.0, **lidar})


def analytic_room_ranges(x: float, y: float, angles: np.ndarray) -> np.ndarray:
    """Distance from (x, y) along each world angle to the inner faces of the room."""
    fx, fy = HALF_X - THICK / 2, HALF_Y - THICK / 2
    c, s = np.cos(angles), np.sin(angles)
    with np.errstate(divide="ignore"):
        tx = np.where(c > 0, (fx - x) / c, np.where(c < 0, (-fx - x) / c, np.inf))
        ty = np.where(s > 0, (fy - y) / s, np.where(s < 0, (-fy - y) / s, np.inf))
    return np.minimum(tx, ty)


@pytest.mark.parametrize("start", [(0.0, 0.0, 0.0), (1.3, -0.7, 0.6), (-2.0, 1.5, -2.5)])
def test_ranges_match_the_walls(start):
    world = World(room(start=start), noiseless())
    obs = world.reset(0)
    scan = obs.scan
    assert len(scan.ranges) == 360
    assert scan.angle_increment == pytest.approx(2 * math.pi / 360)
    expected = analytic_room_ranges(start[0], start[1], start[2] + scan.angles)
    np.testing.assert_allclose(scan.ranges, expected, atol=1e-4)  # MJCF writes 4 decimals
    # world-frame hit points are the scan's points moved by the pose
    np.testing.assert_allclose(obs.obstacles, robot_to_world(scan.points(), obs.state),
                               atol=1e-9)


def test_the_robot_does_not_see_itself_and_far_walls_are_out_of_range():
    world = World(room(), noiseless(range_max=3.5))
    scan = world.reset(0).scan
    finite = np.isfinite(scan.ranges)
    assert np.all(scan.ranges[finite] > 2.9)  # never its own body (radius 0.177)
    ahead = int(np.argmin(np.abs(scan.angles)))
    assert math.isinf(scan.ranges[ahead])  # wall 4.95 m away, range 3.5 m
    left = int(np.argmin(np.abs(scan.angles - math.pi / 2)))
    assert scan.ranges[left] == pytest.approx(HALF_Y - THICK / 2)


def test_range_to_a_standing_person_is_the_distance_to_the_near_leg():
    # The person stands at x = 3 facing +y (toward its waypoint): its legs, 0.10 m either
    # side of its centre, are then at x = 2.9 and 3.1; at the beam height (0.45 m) the shin
    # is a capsule of radius 0.055, so the beam straight ahead stops at 2.9 - 0.055.
    ped = {"start": [3.0, 0.0], "waypoints": [[3.0, 2.5]], "start_delay": 100.0}
    world = World(room([ped]), noiseless())
    scan = world.reset(0).scan
    ahead = int(np.argmin(np.abs(scan.angles)))
    assert scan.ranges[ahead] == pytest.approx(3.0 - 0.10 - 0.055, abs=1e-3)
    # a beam 3 degrees off passes beside the legs and reaches the far wall
    off = int(np.argmin(np.abs(scan.angles - math.radians(3.0))))
    assert scan.ranges[off] == pytest.approx(
        analytic_room_ranges(0.0, 0.0, np.array([scan.angles[off]]))[0], abs=1e-6)


def test_a_higher_beam_hits_the_torso():
    ped = {"start": [3.0, 0.0], "waypoints": [[5.0, 0.0]], "start_delay": 100.0}
    world = World(room([ped]), noiseless(height=1.2))
    scan = world.reset(0).scan
    ahead = int(np.argmin(np.abs(scan.angles)))
    assert scan.ranges[ahead] == pytest.approx(3.0 - 0.15, abs=1e-3)  # torso radius 0.15


def test_noise_is_seeded_and_has_the_configured_spread():
    config = WorldConfig(lidar={"noise_std": 0.02})
    a = World(room(), config).reset(5).scan.ranges
    b = World(room(), config).reset(5).scan.ranges
    c = World(room(), config).reset(6).scan.ranges
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    clean = World(room(), noiseless()).reset(5).scan.ranges
    error = a - clean
    assert abs(float(np.mean(error))) < 0.005
    assert float(np.std(error)) == pytest.approx(0.02, rel=0.25)
