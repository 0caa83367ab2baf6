"""`vsn replay-bag`: the vlm_social_nav policy on small ROS 1 and ROS 2 bags written here."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from vlm_social_nav.cli import app
from vlm_social_nav.data.bags import COMPRESSED_IMAGE_MSGTYPE, BagWriter, TopicMap
from vlm_social_nav.data.messages import decode_compressed
from vlm_social_nav.policies.base import make_policy
from vlm_social_nav.replay.bag import (
    BagReplayConfig,
    ReplayTick,
    agreement,
    direction_class,
    replay_bag,
    speed_class,
)
from vlm_social_nav.types import Command, LaserScan, RobotState

DURATION = 3.0  # [s] of recording
ODOM_HZ, CMD_HZ, SCAN_HZ, IMAGE_HZ = 20.0, 10.0, 10.0, 4.0
V = 0.3  # the robot drives forward at 0.3 m/s


def human_w(t: float) -> float:
    """The operator turns left for 1.5 s, then right."""
    return 0.4 if t < 1.5 else -0.4


def pose(t: float) -> RobotState:
    return RobotState(x=V * t, y=0.0, theta=0.0, v=V, w=human_w(t))


def frame(i: int) -> np.ndarray:
    img = np.full((240, 320, 3), 80, np.uint8)
    img[40:230, 120 + 4 * i : 180 + 4 * i] = (210, 170, 150)
    return img


def jpeg(image: np.ndarray) -> np.ndarray:
    import imageio.v3 as iio

    return np.frombuffer(iio.imwrite("<bytes>", image, extension=".jpg"), dtype=np.uint8)


SCAN = LaserScan(ranges=np.full(90, 2.0), angle_min=-math.pi / 4,
                 angle_increment=(math.pi / 2) / 89, range_max=10.0)  # fmt: skip


def write_bag(
    path, version: str, topics: TopicMap, compressed: bool, storage: str = "sqlite3"
) -> None:
    with BagWriter(path, topics=topics, version=version, storage=storage) as bag:
        for i in range(int(DURATION * ODOM_HZ)):
            bag.write_odom(i / ODOM_HZ, pose(i / ODOM_HZ))
        for i in range(int(DURATION * CMD_HZ)):
            t = i / CMD_HZ
            bag.write_cmd(t + 0.01, Command(V, human_w(t)))
        for i in range(int(DURATION * SCAN_HZ)):
            bag.write_scan(i / SCAN_HZ + 0.02, SCAN)
        for i in range(int(DURATION * IMAGE_HZ)):
            t = i / IMAGE_HZ + 0.03
            if not compressed:
                bag.write_image(t, frame(i))
                continue
            # CompressedImage is not among data.bags' writers: built from its type store
            T = bag._build.T
            msg = T[COMPRESSED_IMAGE_MSGTYPE](header=bag._build.header(t, "camera"), format="jpeg",
                                      data=jpeg(frame(i)))  # fmt: skip
            bag._write(topics.image, COMPRESSED_IMAGE_MSGTYPE, t, msg)


@pytest.fixture(scope="module")
def bags(tmp_path_factory) -> dict:
    folder = tmp_path_factory.mktemp("bags")
    scand = TopicMap(image="/camera/rgb/image_raw/compressed",
                     odom="/jackal_velocity_controller/odom")  # fmt: skip
    write_bag(folder / "ros2", "ros2", TopicMap(), compressed=False)
    write_bag(folder / "ros2_mcap", "ros2", TopicMap(), compressed=False, storage="mcap")
    write_bag(folder / "ros1.bag", "ros1", scand, compressed=True)
    return {
        "ros2": (folder / "ros2", TopicMap()),
        "ros2_mcap": (folder / "ros2_mcap", TopicMap()),
        "ros1": (folder / "ros1.bag", scand),
    }


@pytest.fixture(scope="module")
def vlm_log(tmp_path_factory) -> str:
    path = tmp_path_factory.mktemp("vlm") / "queries.jsonl"
    path.write_text(json.dumps({"key": "k", "answer": "Move right with slow down",
                                "latency_s": 0.5}) + "\n")  # fmt: skip
    return str(path)


def make_test_policy(tiny_yolo_weights, vlm_log):
    return make_policy(
        "vlm_social_nav",
        vlm=f"replay:{vlm_log}",
        vlm_options={"match": "order"},
        detector="yolo",
        detector_options={"pose_weights": tiny_yolo_weights["pose"], "imgsz": 320,
                          "conf": 1e-4, "device": "cpu"},
        advisor={"min_person_height_px": 0.0, "min_score": 0.0},
        mode="simulated",
    )  # fmt: skip


@pytest.mark.parametrize("which", ["ros2", "ros2_mcap", "ros1"])
def test_replay_pairs_the_plan_with_the_human_command(which, bags, tiny_yolo_weights, vlm_log):
    path, topics = bags[which]
    policy = make_test_policy(tiny_yolo_weights, vlm_log)
    config = BagReplayConfig(dt=0.1, goal_lookahead_s=1.0)
    try:
        ticks, summary = replay_bag(path, policy, topics, config)
    finally:
        policy.close()

    assert 28 <= len(ticks) <= 31
    np.testing.assert_allclose(np.diff([k.t for k in ticks]), 0.1, atol=1e-6)
    for k in ticks:
        last_odom = min(math.floor(k.t * ODOM_HZ + 1e-6), int(DURATION * ODOM_HZ) - 1)
        assert k.x == pytest.approx(pose(last_odom / ODOM_HZ).x)
        t_cmd = math.floor((k.t - 0.01) * CMD_HZ + 1e-6) / CMD_HZ  # the newest command by then
        if k.t >= 0.01:
            assert (k.human_v, k.human_w) == pytest.approx((V, human_w(t_cmd)))
        goal_t = min(math.ceil((k.t + 1.0) * ODOM_HZ - 1e-6) / ODOM_HZ, DURATION - 1 / ODOM_HZ)
        assert k.goal == pytest.approx((V * goal_t, 0.0))
        assert abs(k.plan_w) <= 1.92 + 1e-9 and 0.0 <= k.plan_v <= 0.7 + 1e-9
    assert all(k.has_image for k in ticks if k.t >= 0.1)
    assert all(k.has_scan for k in ticks if k.t >= 0.1)
    assert any(k.detections for k in ticks)

    # the VLM was asked once an image was seen; its answer is used 0.5 s of bag time later
    started = [q["t"] for k in ticks for q in k.queries if q["event"] == "query_started"]
    advised = [k for k in ticks if k.advice]
    assert started and advised
    assert advised[0].t >= started[0] + 0.5 - 1e-6
    assert advised[0].advice["behavior"] == {"direction": "right", "speed": "slow down"}
    assert summary["ticks"] == len(ticks)
    assert summary["ticks_with_advice"] == len(advised)
    assert summary["policy"]["queries"] == len(started)
    # "right" agrees with the operator exactly on the advised ticks after the turn at 1.5 s
    right = [k for k in advised if k.human_w is not None and k.human_w < 0]
    expected = len(right) / len([k for k in advised if k.human_w is not None])
    assert summary["advice_vs_human"]["direction_agreement"] == pytest.approx(expected)


def test_agreement_statistics_on_hand_made_ticks():
    def tick(plan_v, plan_w, human_v, human_w, advice=None, v=0.5):
        return ReplayTick(
            t=0,
            x=0,
            y=0,
            theta=0,
            v=v,
            w=0,
            goal=(1, 0),
            plan_v=plan_v,
            plan_w=plan_w,
            human_v=human_v,
            human_w=human_w,
            advice=advice,
        )

    right_slow = {"behavior": {"direction": "right", "speed": "slow down"}}
    ticks = [
        tick(0.5, 0.0, 0.5, 0.05),  # straight / straight, same speed
        tick(0.5, 0.3, 0.2, -0.3, advice=right_slow),  # left vs right; human slows: advice right
        tick(0.0, -0.3, 0.52, -0.5, advice=right_slow),  # right / right; stop vs constant
        tick(0.4, 0.3, 0.45, 0.2),  # left / left
        tick(0.4, 0.0, None, None),  # no human command: not compared
    ]
    s = agreement(ticks, BagReplayConfig(straight_threshold=0.1, speed_tolerance=0.1))
    assert s["ticks"] == 5 and s["ticks_with_human_command"] == 4 and s["ticks_with_advice"] == 2
    p = s["planner_vs_human"]
    assert p["direction_agreement"] == pytest.approx(3 / 4)
    assert p["speed_agreement"] == pytest.approx(2 / 4)
    assert p["speed_class_agreement"] == pytest.approx(2 / 4)  # rows 1 and 4: constant
    assert p["mean_abs_dv"] == pytest.approx((0 + 0.3 + 0.52 + 0.05) / 4)
    a = s["advice_vs_human"]
    assert a["ticks"] == 2
    assert a["direction_agreement"] == pytest.approx(1.0)
    assert a["speed_class_agreement"] == pytest.approx(1 / 2)  # slow down, then constant
    assert s["human_speed_classes"] == {"slow down": 1, "speed up": 0, "constant": 3, "stop": 0}


def test_direction_and_speed_classes():
    assert [direction_class(w, 0.1) for w in (0.5, 0.05, -0.05, -0.5)] == [
        "left", "straight", "straight", "right"]  # fmt: skip
    assert speed_class(0.0, 0.5, 0.1, 0.05) == "stop"
    assert speed_class(0.3, 0.5, 0.1, 0.05) == "slow down"
    assert speed_class(0.55, 0.5, 0.1, 0.05) == "constant"
    assert speed_class(0.7, 0.5, 0.1, 0.05) == "speed up"


def test_compressed_images_decode():
    img = frame(0)
    decoded = decode_compressed(jpeg(img))
    assert decoded.shape == img.shape
    assert np.abs(decoded.astype(int) - img).mean() < 5.0


def test_missing_topics_name_what_the_bag_has(bags, tiny_yolo_weights, vlm_log):
    path, _ = bags["ros1"]
    policy = make_test_policy(tiny_yolo_weights, vlm_log)
    try:
        with pytest.raises(ValueError, match="jackal_velocity_controller"):
            replay_bag(path, policy, TopicMap())  # default /odom is not in this bag
        with pytest.raises(ValueError, match="does not exist"):
            replay_bag(path.parent / "nothing.bag", policy)
    finally:
        policy.close()


@pytest.mark.parametrize("which", ["ros2", "ros2_mcap"])
def test_cli_replay_bag(which, bags, tiny_yolo_weights, vlm_log, tmp_path):
    path, _ = bags[which]
    runner = CliRunner()
    out = tmp_path / "out"
    result = runner.invoke(app, ["replay-bag", str(path), "--vlm", f"replay:{vlm_log}",
                                 "--pose-weights", str(tiny_yolo_weights["pose"]),
                                 "--imgsz", "320", "--device", "cpu", "--max-ticks", "12",
                                 "--out", str(out)])  # fmt: skip
    assert result.exit_code == 0, result.output
    lines = (out / "ticks.jsonl").read_text().splitlines()
    assert len(lines) == 12
    assert {"plan_v", "human_v", "advice"} <= set(json.loads(lines[0]))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["ticks"] == 12 and "planner_vs_human" in summary
    assert "planner vs human" in result.output

    listing = runner.invoke(app, ["replay-bag", str(path), "--list"])
    assert listing.exit_code == 0 and "/cmd_vel" in listing.output

    missing = runner.invoke(app, ["replay-bag", str(path), "--vlm", "oracle",
                                  "--weights", str(tmp_path / "yolov8m.pt")])  # fmt: skip
    assert missing.exit_code == 2
    assert "yolov8m.pt" in missing.output and "nothing is downloaded" in missing.output
    assert not (tmp_path / "yolov8m.pt").exists()
