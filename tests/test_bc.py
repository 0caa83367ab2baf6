"""BC: the expert, demonstrations as bags, dataset alignment, training and the `bc` policy.

The demonstrations here come from a tiny kinematic stand-in world (a unicycle among point
obstacles, scans computed from the points), so the learning path is tested without MuJoCo.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vlm_social_nav.bc.dataset import load_dataset
from vlm_social_nav.bc.expert import ExpertConfig, HumanLikeExpert
from vlm_social_nav.bc.features import FeatureConfig, features, points_features
from vlm_social_nav.bc.model import BCModelConfig, load_model
from vlm_social_nav.bc.train import TrainConfig, train_bc
from vlm_social_nav.data.bags import BagWriter, TopicMap
from vlm_social_nav.policies.base import make_policy
from vlm_social_nav.types import Command, LaserScan, Observation, RobotState, world_to_robot

N_BEAMS = 90


def scan_of(points_world: np.ndarray, state: RobotState) -> LaserScan:
    """A scan whose beam k returns the nearest point inside its angular slot."""
    ranges = np.full(N_BEAMS, np.inf)
    inc = 2 * math.pi / N_BEAMS
    if len(points_world):
        p = world_to_robot(points_world, state)
        a = np.arctan2(p[:, 1], p[:, 0])
        r = np.hypot(p[:, 0], p[:, 1])
        k = np.round((a + math.pi) / inc).astype(int) % N_BEAMS
        np.minimum.at(ranges, k, r)
    ranges[ranges > 8.0] = np.inf
    return LaserScan(ranges=ranges, angle_min=-math.pi, angle_increment=inc, range_max=8.0)


def drive(expert: HumanLikeExpert, start: RobotState, goal, obstacles, steps=150, dt=0.1):
    """Unicycle rollout; yields (t, state, scan, command)."""
    s = start
    expert.reset()
    for k in range(steps):
        scan = scan_of(obstacles, s)
        cmd = expert.act(s, goal, scan)
        yield k * dt, s, scan, cmd
        th = s.theta + cmd.w * dt
        s = RobotState(
            s.x + cmd.v * math.cos(th) * dt, s.y + cmd.v * math.sin(th) * dt, th, cmd.v, cmd.w
        )


def write_demos(
    tmp_path,
    n: int = 4,
    seed: int = 0,
    version: str = "ros2",
    topics=None,
    goal_topic: bool = True,
    cmd_topic: bool = True,
):
    rng = np.random.default_rng(seed)
    paths = []
    for i in range(n):
        goal = (float(rng.uniform(4, 6)), float(rng.uniform(-3, 3)))
        obstacles = rng.uniform([1, -2], [4, 2], size=(6, 2))
        start = RobotState(0.0, 0.0, float(rng.uniform(-0.5, 0.5)))
        path = tmp_path / (f"demo{i}.bag" if version == "ros1" else f"demo{i}")
        with BagWriter(path, topics=topics, version=version) as w:
            if goal_topic:
                w.write_goal(0.0, goal)
            for t, s, scan, cmd in drive(HumanLikeExpert(), start, goal, obstacles, steps=80):
                w.write_scan(t, scan)
                w.write_odom(t, s)
                if cmd_topic:
                    w.write_cmd(t, cmd)
        paths.append(path)
    return paths


def test_expert_reaches_goal_and_keeps_clear():
    goal = (5.0, 0.0)
    obstacles = np.array([[2.5, 0.05], [2.5, -0.05]])
    run = list(drive(HumanLikeExpert(), RobotState(0, 0, 0), goal, obstacles, steps=300))
    xy = np.array([[s.x, s.y] for _, s, _, _ in run])
    assert np.linalg.norm(xy[-1] - goal) < 0.3
    clearance = np.min(np.linalg.norm(xy[:, None] - obstacles[None], axis=2))
    assert clearance > ExpertConfig().robot_radius + 0.1
    cmds = np.array([[c.v, c.w] for *_, c in run])
    c = ExpertConfig()
    assert np.all(np.abs(np.diff(cmds[:, 0])) <= c.accel * 0.1 + 1e-9)
    assert cmds[:, 0].max() <= c.cruise_speed + 1e-9


def test_expert_turns_towards_a_goal_on_the_left():
    e = HumanLikeExpert()
    for _ in range(10):
        cmd = e.act(RobotState(0, 0, 0), (0.0, 3.0), None, np.zeros((0, 2)))
    assert cmd.w > 0.5


def test_features_are_bounded_and_see_obstacles():
    cfg = FeatureConfig(scan_sectors=8)
    f = points_features(np.array([[1.0, 0.0]]), cfg)  # straight ahead: the sector at angle 0
    assert f.min() == pytest.approx(1.0 / cfg.max_range) and f[4] == f.min()
    x = features(RobotState(0, 0, math.pi / 2), (0.0, 10.0), None, np.zeros((0, 2)), cfg)
    assert x.shape == (cfg.size,)
    assert x[-3:] == pytest.approx([1.0, 1.0, 0.0], abs=1e-6)  # capped distance, dead ahead


def test_dataset_aligns_scan_odom_and_commands(tmp_path):
    paths = write_demos(tmp_path, n=1)
    X, Y = load_dataset(paths)
    assert X.shape == (80, FeatureConfig().size) and Y.shape == (80, 2)
    # scan sectors and the goal distance are ranges / their cap, in [0, 1]; then the goal
    # bearing's cos and sin, a unit vector
    ranges = X[:, :-2]
    assert np.all((ranges >= 0) & (ranges <= 1.0 + 1e-6))
    assert np.allclose(X[:, -2] ** 2 + X[:, -1] ** 2, 1.0, atol=1e-5)


def test_scand_style_bag_without_goal_or_commands(tmp_path):
    topics = TopicMap.parse("scan=/velodyne_2dscan,odom=/jackal_velocity_controller/odom")
    paths = write_demos(
        tmp_path, n=1, version="ros1", topics=topics, goal_topic=False, cmd_topic=False
    )
    X, _ = load_dataset(paths, topics=topics)
    assert len(X) == 80
    with pytest.raises(ValueError, match="needs LaserScan"):
        load_dataset(paths)  # the default names are not in this bag


def test_training_learns_and_the_policy_drives(tmp_path):
    paths = write_demos(tmp_path, n=8)
    out = tmp_path / "bc.pt"
    model = BCModelConfig(hidden=(64, 64))
    losses = []
    train = TrainConfig(epochs=40, batch_size=64, seed=3)
    summary = train_bc(paths, out, model, train, progress=lambda e, fit, val: losses.append(fit))
    assert out.exists() and summary["samples"] == 8 * 80
    assert losses[-1] < 0.5 * losses[0]
    net, meta = load_model(out)
    assert meta["samples"] == 640 and net.config.hidden == (64, 64)

    policy = make_policy("bc", bc_weights=str(out))
    policy.reset(0)
    here = RobotState(0, 0, 0, 0.3, 0.0)
    scan = scan_of(np.array([[3.0, 2.0], [3.0, -2.0]]), here)
    left = policy.act(Observation(t=0.0, state=here, goal=(4.0, 2.5), scan=scan))
    right = policy.act(Observation(t=0.0, state=here, goal=(4.0, -2.5), scan=scan))
    assert isinstance(left, Command) and left.w > right.w
    for cmd in (left, right):
        assert 0.0 <= cmd.v <= model.max_speed and abs(cmd.w) <= model.max_yaw_rate
    # the numpy form gives the same commands without torch
    npz = tmp_path / "bc.npz"
    train_bc(paths, npz, model, train)
    twin = make_policy("bc", bc_weights=str(npz))
    obs = Observation(t=0.0, state=here, goal=(4.0, 2.5), scan=scan)
    assert twin.act(obs).w == pytest.approx(left.w, abs=1e-5)
    # the same run twice gives the same weights
    train_bc(paths, tmp_path / "bc2.pt", model, train)
    net2, _ = load_model(tmp_path / "bc2.pt")
    for a, b in zip(net.state_dict().values(), net2.state_dict().values(), strict=True):
        assert np.array_equal(a.numpy(), b.numpy())


def test_bad_weights_and_options(tmp_path):
    with pytest.raises(ValueError, match="do not exist"):
        make_policy("bc", bc_weights=str(tmp_path / "none.pt"))
    (tmp_path / "junk.pt").write_bytes(b"junk")
    with pytest.raises(ValueError, match="cannot be read"):
        make_policy("bc", bc_weights=str(tmp_path / "junk.pt"))
    with pytest.raises(ValueError, match=r"field 'weights'.*allowed keys: bc_weights"):
        make_policy("bc", weights="x")


def test_collect_refuses_a_scene_that_expects_a_behaviour(tmp_path):
    from vlm_social_nav.bc.collect import CollectConfig, collect

    with pytest.raises(ValueError, match="expects 'pass_right'"):
        collect(tmp_path, CollectConfig(scenario="frontal_approach", episodes=1))
