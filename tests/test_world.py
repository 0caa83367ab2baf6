"""The simulated world: robot kinematics, pedestrians and their script, collisions, outcomes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vlm_social_nav.sim.pedestrians import PedestrianConfig
from vlm_social_nav.sim.scenario import load_scenario, parse_scenario
from vlm_social_nav.sim.world import World, WorldConfig, integrate_unicycle, limit_command
from vlm_social_nav.types import Command, RobotLimits, RobotState, world_to_robot


def room(pedestrians=(), walls=None, start=(0.0, 0.0, 0.0), goal=(4.0, 0.0), **extra):
    """A 10 x 6 m closed room centred on the origin, as a parsed scenario."""
    data = {
        "name": "room",
        "expected": "none",
        "timeout": 20.0,
        "map": {
            "walls": walls
            if walls is not None
            else [
                {"segment": [-5, 3, 5, 3]},
                {"segment": [-5, -3, 5, -3]},
                {"segment": [-5, -3, -5, 3]},
                {"segment": [5, -3, 5, 3]},
            ]
        },
        "robot": {"start": list(start), "goal": list(goal), "goal_tolerance": 0.3},
        "pedestrians": list(pedestrians),
        **extra,
    }
    return parse_scenario(data, source="room")


def test_limit_command_respects_speed_and_acceleration():
    limits = RobotLimits()
    dt = 0.1
    still = RobotState(0, 0, 0)
    c = limit_command(still, Command(5.0, -9.0), limits, dt)
    assert c.v == pytest.approx(limits.max_accel * dt)
    assert c.w == pytest.approx(-limits.max_yaw_accel * dt)
    fast = RobotState(0, 0, 0, v=0.69, w=1.9)
    c = limit_command(fast, Command(5.0, 5.0), limits, dt)
    assert c.v == pytest.approx(limits.max_speed)
    assert c.w == pytest.approx(limits.max_yaw_rate)
    c = limit_command(fast, Command(-1.0, 0.0), limits, dt)  # no reversing by default
    assert c.v == pytest.approx(0.69 - 0.03)


def test_unicycle_follows_the_exact_circle():
    v, w, dt = 0.5, 0.5, 0.1
    state = RobotState(1.0, 2.0, 0.3)
    for _ in range(63):  # ~2 pi / w * ... a long arc
        state = integrate_unicycle(state, v, w, dt)
    radius = v / w
    centre = (1.0 - radius * math.sin(0.3), 2.0 + radius * math.cos(0.3))
    assert math.hypot(state.x - centre[0], state.y - centre[1]) == pytest.approx(radius, abs=1e-9)
    assert state.theta == pytest.approx(math.remainder(0.3 + 63 * w * dt, 2 * math.pi))


def test_world_step_moves_the_robot_under_its_limits():
    world = World(room())
    obs = world.reset(0)
    assert obs.t == 0.0 and obs.state.v == 0.0
    for _ in range(30):
        obs = world.step(Command(1.0, 0.0))
    assert world.robot.v == pytest.approx(0.7)  # accelerated at 0.3 m/s^2, capped at 0.7
    # 0.03 * (1 + ... + 23) + 0.7 * 7 (speed ramps for 23 ticks then cruises)
    expected_x = sum(min(0.03 * k, 0.7) * 0.1 for k in range(1, 31))
    assert world.robot.x == pytest.approx(expected_x, abs=1e-9)
    assert obs.t == pytest.approx(3.0)
    with pytest.raises(ValueError, match="finite"):
        world.step(Command(float("nan"), 0.0))


def test_step_before_reset_is_an_error():
    with pytest.raises(RuntimeError, match="reset"):
        World(room()).step(Command(0.1, 0.0))


def test_collision_with_wall_and_person_and_goal_and_timeout():
    world = World(room(start=(4.7, 0.0, 0.0)))
    world.reset(0)
    assert not world.collision()  # wall face at x = 4.95: 0.25 m > radius 0.177
    world = World(room(start=(4.8, 0.0, 0.0)))
    world.reset(0)
    assert world.collision()  # 0.15 m < 0.177
    ped = {"start": [1.3, 0.0], "waypoints": [[1.3, 2.0]], "start_delay": 100.0}
    world = World(room([ped], start=(1.0, 0.0, 0.0)))
    world.reset(0)
    assert world.collision()  # 0.3 m apart < 0.177 + 0.25
    world = World(room([ped], start=(0.0, 0.0, 0.0), goal=(0.2, 0.0)))
    world.reset(0)
    assert not world.collision()
    assert world.at_goal()
    assert not world.timed_out()
    for _ in range(200):
        world.step(Command(0.0, 0.0))
    assert world.timed_out()


def test_same_seed_same_episode_different_seed_differs():
    sc = load_scenario("frontal_approach")

    def trace(seed: int) -> list:
        world = World(sc)
        obs = world.reset(seed)
        out = []
        for _ in range(40):
            obs = world.step(Command(0.4, 0.05))
            out.append(
                (world.robot, [(p.x, p.y, p.vx) for p in world.pedestrians], obs.scan.ranges.copy())
            )
        return out

    a, b, c = trace(3), trace(3), trace(4)
    for (ra, pa, sa), (rb, pb, sb) in zip(a, b, strict=True):
        assert ra == rb and pa == pb
        np.testing.assert_array_equal(sa, sb)
    assert a[-1][0] != c[-1][0]
    assert a[-1][1] != c[-1][1]


def test_pedestrian_walks_its_waypoints_and_gives_way_to_the_robot():
    ped = {"start": [4.0, 0.1], "waypoints": [[-4.0, 0.1]], "speed": 1.0}
    world = World(room([ped], start=(0.0, 0.0, 0.0), goal=(-4.0, 0.0)))
    world.reset(0)
    lateral = []
    # 10 s: with the 0.3 m robot margin the person stops about 0.85 m short of the robot for
    # 2 s (a near head-on approach to a standing neighbour) before stepping around it.
    for _ in range(100):
        world.step(Command(0.0, 0.0))  # the robot stands in the way
        p = world.pedestrians[0]
        lateral.append(abs(p.y))
        assert math.hypot(p.x, p.y) > 0.177 + 0.25  # never walks into it
    assert max(lateral) > 0.3  # steered around the robot
    assert world.pedestrians[0].x < -1.0  # and went on
    # without seeing the robot the pedestrian walks straight through its disc
    blind = World(room([ped], goal=(-4.0, 0.0)), WorldConfig(pedestrians={"see_robot": False}))
    blind.reset(0)
    for _ in range(40):
        blind.step(Command(0.0, 0.0))
    assert max(abs(p.y - 0.1) for p in blind.pedestrians) < 0.05


def test_scripted_delay_gesture_and_resume():
    ped = {
        "start": [4.0, 0.0],
        "waypoints": [[-4.0, 1.5]],
        "speed": 1.0,
        "start_delay": 1.0,
        "events": [{"action": "gesture", "when": {"robot_within": 2.5}, "duration": 2.0}],
    }
    world = World(room([ped], start=(-1.0, 0.0, 0.0)))
    world.reset(0)
    seen = []
    for _ in range(100):
        world.step(Command(0.0, 0.0))
        seen.append((world.t, world.pedestrians[0]))
    kinds = [e.event for e in world.events]
    assert kinds[:3] == ["walk", "gesture", "resume"]
    walk_t, gesture_t, resume_t = (e.t for e in world.events[:3])
    assert walk_t == pytest.approx(1.0)
    assert resume_t - gesture_t == pytest.approx(2.0)
    at_gesture = next(p for t, p in seen if t == pytest.approx(gesture_t))
    assert math.hypot(at_gesture.x + 1.0, at_gesture.y) <= 2.5 + 0.15
    before = [p for t, p in seen if t < walk_t - 1e-9]
    assert all(p.vx == 0.0 for p in before)  # standing during the delay
    gesturing = [p for t, p in seen if gesture_t + 0.6 < t < resume_t - 1e-9]
    assert gesturing and all(p.gesturing for p in gesturing)
    assert all(math.hypot(p.vx, p.vy) < 0.2 for p in gesturing[3:])  # stopped
    assert not seen[-1][1].gesturing


def test_legs_swing_while_walking_and_the_arm_rises_for_the_gesture():
    import mujoco

    ped = {
        "start": [4.0, 0.0],
        "waypoints": [[-4.0, 0.0]],
        "speed": 1.2,
        "events": [{"action": "gesture", "when": {"at_time": 3.0}, "duration": 3.0}],
    }
    world = World(room([ped], start=(-4.5, 2.0, 0.0)))
    world.reset(0)
    m = world.model
    hip = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "ped0_hip_l")]
    hand = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "ped0_hand_r")
    head = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "ped0_head")
    hips = []
    for _ in range(25):
        world.step(Command(0.0, 0.0))
        hips.append(world.data.qpos[hip])
    assert max(hips) - min(hips) > 0.3  # the leg swings back and forth
    assert world.data.geom_xpos[hand][2] < 1.0  # hand hangs at the side
    for _ in range(15):
        world.step(Command(0.0, 0.0))
    assert world.pedestrians[0].gesturing
    hand_z = world.data.geom_xpos[hand][2]
    assert hand_z > world.data.geom_xpos[head][2] - 0.25  # raised to about head height
    # palm toward the robot: the person faces it
    p = world.pedestrians[0]
    yaw = world._pedestrians[0].yaw
    to_robot = math.atan2(world.robot.y - p.y, world.robot.x - p.x)
    assert abs(math.remainder(yaw - to_robot, 2 * math.pi)) < 0.2


def test_scene_description_is_in_the_robot_frame():
    ped = {"start": [2.0, 1.0], "waypoints": [[2.0, -2.0]], "speed": 1.0}
    sc = room([ped], start=(0.0, 0.0, math.pi / 2))
    world = World(sc)
    world.reset(0)
    for _ in range(10):
        obs = world.step(Command(0.0, 0.0))
    person = obs.scene.people[0]
    p = world.pedestrians[0]
    expected = world_to_robot(np.array([[p.x, p.y]]), world.robot)[0]
    assert (person.x, person.y) == pytest.approx(tuple(expected))
    # walking -y in the world is walking +x (forward... to the robot's right is -y): robot
    # faces +y, so world -y velocity is robot-frame -x
    assert person.vx < -0.5 and abs(person.vy) < 0.3
    door_world = World(load_scenario("narrow_doorway"))
    obs = door_world.reset(0)
    door = obs.scene.doors[0]
    assert door.x == pytest.approx(5.0 - obs.state.x, abs=0.3)
    assert door.width == pytest.approx(0.95)
    zone = door_world.door_zones[0]
    assert zone.center == (5.0, 0.0) and zone.zone_depth == 1.5
    assert len(zone.polygon()) == 4


def test_open_crowd_draws_people_per_seed():
    sc = load_scenario("open_crowd")
    world = World(sc)
    counts = set()
    for seed in range(6):
        world.reset(seed)
        peds = world.pedestrians
        assert sc.crowd.count[0] <= len(peds) <= sc.crowd.count[1]
        counts.add(len(peds))
        assert not world.collision()
        for _ in range(20):
            world.step(Command(0.3, 0.0))
    assert len(counts) > 1
    world.reset(2)
    first = [(p.x, p.y) for p in world.pedestrians]
    world.reset(2)
    assert first == [(p.x, p.y) for p in world.pedestrians]


def test_stale_observation_cannot_render():
    world = World(room())
    obs = world.reset(0)
    world.step(Command(0.1, 0.0))
    with pytest.raises(RuntimeError, match="stale observation"):
        obs.image()


@pytest.mark.parametrize("behavior", ["SocialForce", "ORCA"])
def test_a_person_walks_through_the_narrow_door(behavior: str):
    sc = load_scenario("narrow_doorway")
    data = sc.model_dump()
    data["pedestrians"][0]["behavior"] = behavior
    data["robot"]["start"] = [0.0, -2.0, 0.0]  # out of the way
    world = World(parse_scenario(data))
    world.reset(0)
    xs = []
    for _ in range(200):
        world.step(Command(0.0, 0.0))
        p = world.pedestrians[0]
        xs.append(p.x)
        if abs(p.x - 5.0) < 0.1:  # in the door: between the posts
            assert abs(p.y) < 0.95 / 2 - 0.1
    assert min(xs) < 2.0  # came through to the robot's room
    assert any(e.event == "arrived" for e in world.events)


def test_people_avoid_each_other_and_wait_on_cue():
    east = {"start": [-4.0, 0.05], "waypoints": [[4.0, 0.05]], "speed": 1.0}
    west = {
        "start": [4.0, -0.05],
        "waypoints": [[-4.0, -0.05]],
        "speed": 1.0,
        "events": [{"action": "wait", "when": {"at_time": 6.0}, "duration": 1.5}],
    }
    world = World(room([east, west], start=(0.0, -2.5, 0.0), goal=(1.0, -2.5)))
    world.reset(0)
    gaps = []
    for _ in range(90):
        world.step(Command(0.0, 0.0))
        a, b = world.pedestrians
        gaps.append(math.hypot(a.x - b.x, a.y - b.y))
    assert min(gaps) > 0.5  # two 0.25 m people never overlap
    a, b = world.pedestrians
    assert a.x > 2.0 and b.x < -2.0  # and both got past
    wait = next(e for e in world.events if e.event == "wait")
    resume = next(e for e in world.events if e.event == "resume")
    assert wait.ped == 1 and wait.t == pytest.approx(6.0)
    assert resume.t - wait.t == pytest.approx(1.5)


def test_robot_margin_scales_only_the_robots_social_force():
    """A neighbour 1 m ahead, standing: navground's b = 1 m and its gradient 2.5 x (-1, 0)
    (for a zero step its formula gives 5 delta / 2b), so the force is
    -2.5 * 2.1 / 0.3 * exp(-1 / 0.3) = -17.5 exp(-10/3) = -0.6243 m/s^2 along x; a margin m
    moves the robot's potential out by m: times exp(m / 0.3), e for m = 0.3 m."""
    from navground import core

    from vlm_social_nav.sim.pedestrians import ROBOT_NEIGHBOR_ID, RobotAwareSocialForce

    behavior = RobotAwareSocialForce(robot_margin=0.3)
    behavior.position = (0.0, 0.0)
    person = core.Neighbor(position=(1.0, 0.0), radius=0.25, velocity=(0.0, 0.0))
    robot = core.Neighbor(position=(1.0, 0.0), radius=0.177, velocity=(0.0, 0.0),
                          id=ROBOT_NEIGHBOR_ID)
    plain = -17.5 * math.exp(-10.0 / 3.0)
    assert behavior.neighbor_repulsion_force(person)[0] == pytest.approx(plain, rel=1e-6)
    assert behavior.neighbor_repulsion_force(robot)[0] == pytest.approx(plain * math.e, rel=1e-6)
    assert RobotAwareSocialForce(0.0).neighbor_repulsion_force(robot)[0] == pytest.approx(
        plain, rel=1e-6
    )


def overtaking_distance(margin: float) -> float:
    """Closest centre distance of a 0.86 m/s person overtaking the robot at 0.7 m/s from 3 m
    behind, in a 2.8 m corridor (benchmarks/overtaking.py, 30 s)."""
    corridor = room(
        walls=[{"segment": [-5, 1.4, 40, 1.4]}, {"segment": [-5, -1.4, 40, -1.4]}],
        goal=(38.0, 0.0),
        pedestrians=[{"start": [-3.0, 0.0], "waypoints": [[39.0, 0.0]], "speed": 0.86}],
    )
    world = World(corridor, WorldConfig(pedestrians=PedestrianConfig(robot_margin=margin)))
    world.reset(0)
    closest = math.inf
    for _ in range(300):
        world.step(Command(0.7, 0.0))
        (p,) = world.pedestrians
        closest = min(closest, math.hypot(p.x - world.robot.x, p.y - world.robot.y))
    world.close()
    return closest


def test_people_following_the_robot_keep_a_walking_headway():
    # Seyfried et al. 2005: single file, people keep 0.36 m + 1.06 s x 0.7 m/s = 1.1 m.
    # Without a margin the Helbing-Molnar field lets the person close to 0.91 m.
    assert overtaking_distance(0.0) < 0.95
    assert overtaking_distance(0.3) > 1.1


# -- groups and the wave -----------------------------------------------------------------------


def test_a_standing_pair_faces_each_other_and_stays_put():
    sc = room(groups=[{"kind": "standing", "center": [1.0, 0.5], "radius": 0.7, "yaw": 0.0}],
              start=(-4.0, -2.0, 0.0), goal=(-3.0, -2.0))
    world = World(sc)
    world.reset(seed=0)
    assert world.groups == [(0, 1)]
    a, b = world._pedestrians
    assert a.position == pytest.approx([1.7, 0.5]) and b.position == pytest.approx([0.3, 0.5])
    assert math.cos(a.yaw - math.pi) == pytest.approx(1.0)  # member 0 looks west, to b
    assert math.cos(b.yaw) == pytest.approx(1.0)  # member 1 looks east, to a
    for _ in range(50):
        world.step(Command(0.0, 0.0))
    a, b = world.pedestrians
    assert (a.x, a.y, b.x, b.y) == pytest.approx((1.7, 0.5, 0.3, 0.5), abs=1e-9)
    assert world.events == []


def test_a_walking_pair_stays_abreast_for_5_s():
    sc = room(groups=[{"kind": "walking", "start": [4.0, 0.0], "waypoints": [[-4.5, 0.0]],
                       "spacing": 0.75, "speed": 1.0}],
              start=(-4.0, -2.5, 0.0), goal=(-3.0, -2.5))
    world = World(sc)
    world.reset(seed=0)
    for _ in range(50):
        world.step(Command(0.0, 0.0))
        a, b = world.pedestrians
        # side by side: 0.75 m apart across the walking direction, level along it
        assert abs(a.y - b.y) == pytest.approx(0.75, abs=0.05)
        assert abs(a.x - b.x) < 0.05
    assert a.x < 0.0  # they walked about 5 m west in 5 s (accelerating from standing)


def test_group_members_get_ids_after_the_listed_pedestrians():
    sc = room(
        pedestrians=[{"start": [0.0, 2.0], "waypoints": [[0.0, 2.2]]}],
        groups=[{"kind": "walking", "start": [4.0, 0.0], "waypoints": [[-4.0, 0.0]]}],
        start=(-4.0, -2.5, 0.0), goal=(-3.0, -2.5),
    )
    world = World(sc)
    world.reset(seed=0)
    lone, a, b = world._pedestrians
    assert (lone.group, a.group, b.group) == (-1, 0, 0)
    assert [p.id for p in world._pedestrians] == [0, 1, 2]
    assert world.groups == [(1, 2)]


def test_a_waving_person_is_marked_waving_and_faces_the_robot():
    ped = {"start": [3.0, 1.0], "waypoints": [[-4.0, 1.0]], "speed": 1.0,
           "events": [{"action": "wave", "when": {"at_time": 0.5}, "duration": 3.0}]}
    world = World(room(pedestrians=[ped]))
    world.reset(seed=0)
    flags = []
    for _ in range(40):
        world.step(Command(0.0, 0.0))
        (p,) = world.pedestrians
        flags.append((world.t, p.waving, p.gesturing))
        if world.t == pytest.approx(2.0):
            person = world._pedestrians[0]
            to_robot = math.atan2(-person.position[1], -person.position[0])
            assert math.cos(person.yaw - to_robot) > 0.99  # turned to face the robot
            (state,) = world.observation().scene.people
            assert state.waving and not state.gesturing
    assert not any(g for _, _, g in flags)  # a wave is not the stop gesture
    waving = [t for t, w, _ in flags if w]
    # fires at 0.5 s for 3 s; the arm is 80 % out after 0.4 s (0.5 s raise time)
    assert waving[0] == pytest.approx(0.9, abs=0.11) and waving[-1] == pytest.approx(3.4)
    assert [e.event for e in world.events] == ["wave", "resume"]
    angles_wave = humanoid_pose(wave=1.0)
    angles_stop = humanoid_pose(gesture=1.0)
    assert angles_wave[6] == pytest.approx(-1.57) and angles_wave[7] == 0.0  # arm out, straight
    assert angles_stop[7] == pytest.approx(-1.75)  # the stop gesture's forearm is up


def humanoid_pose(gesture: float = 0.0, wave: float = 0.0):
    from vlm_social_nav.sim.humanoid import pose_angles

    return pose_angles(0.0, 0.0, gesture, wave)


def test_the_record_carries_the_groups():
    from vlm_social_nav.eval.runner import run_episode

    sc = room(groups=[{"kind": "standing", "center": [1.0, 1.5], "members": 3}], goal=(0.5, 0.0))
    record = run_episode(sc, "dwa", seed=0)
    assert record.groups == [(0, 1, 2)]
