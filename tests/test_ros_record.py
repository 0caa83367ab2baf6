"""`vsn run --bag`: a simulated episode recorded as a rosbag2 and read back."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from vlm_social_nav.cli import app
from vlm_social_nav.data.bags import TopicMap, list_topics, read_streams
from vlm_social_nav.eval.record import EpisodeRecord
from vlm_social_nav.policies.base import make_policy
from vlm_social_nav.ros.record import ADVICE_TOPIC, BagRecorder
from vlm_social_nav.types import Command, Observation, StepInfo


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[EpisodeRecord, Path]:
    tmp = tmp_path_factory.mktemp("bag")
    result = CliRunner().invoke(
        app,
        ["run", "--scenario", "frontal_approach", "--policy", "vlm_social_nav", "--seed", "1",
         "--out", str(tmp / "out"), "--bag", str(tmp / "episode_bag")],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    return EpisodeRecord.load(tmp / "out" / "episode.json"), tmp / "episode_bag"


def test_bag_holds_every_tick_of_the_episode(recorded: tuple[EpisodeRecord, Path]) -> None:
    record, bag = recorded
    acted = record.steps[:-1]  # the last step is the outcome, where no policy acted
    topics = list_topics(bag)
    for topic, msgtype in {
        "/scan": "sensor_msgs/msg/LaserScan",
        "/odom": "nav_msgs/msg/Odometry",
        "/camera/image_raw": "sensor_msgs/msg/Image",
        "/cmd_vel": "geometry_msgs/msg/Twist",
        ADVICE_TOPIC: "std_msgs/msg/String",
    }.items():
        assert topics[topic] == (msgtype, len(acted)), topic
    assert topics["/goal"] == ("geometry_msgs/msg/PoseStamped", 1)

    streams = read_streams(bag, TopicMap(text=ADVICE_TOPIC))
    t_cmd, cmds = streams.get("cmd_vel")
    np.testing.assert_allclose(t_cmd, [s.t for s in acted], atol=1e-6)
    np.testing.assert_allclose([c.v for c in cmds], [s.cmd_v for s in acted], atol=1e-9)
    np.testing.assert_allclose([c.w for c in cmds], [s.cmd_w for s in acted], atol=1e-9)
    _, states = streams.get("odom")
    np.testing.assert_allclose([[p.x, p.y] for p in states], [[s.x, s.y] for s in acted])
    _, images = streams.get("image")
    assert images[0].ndim == 3 and images[0].shape[2] == 3 and images[0].dtype == np.uint8
    _, goals = streams.get("goal")
    assert goals[0] == pytest.approx(record.goal)
    _, advice = streams.get("text")
    advice = [json.loads(a) for a in advice]
    active = [a for a in advice if a["active"]]
    assert len(active) == sum(s.advice is not None for s in acted)
    assert active and active[0]["behavior"].startswith("Move ")


def test_the_bag_is_mcap_by_default(recorded: tuple[EpisodeRecord, Path]) -> None:
    _, bag = recorded
    assert sorted(f.name for f in bag.iterdir()) == ["episode_bag.mcap", "metadata.yaml"]
    assert "storage_identifier: mcap" in (bag / "metadata.yaml").read_text()


def test_bag_format_sqlite3_and_a_bad_format(tmp_path: Path) -> None:
    args = ["run", "--scenario", "frontal_approach", "--out", str(tmp_path / "out")]
    result = CliRunner().invoke(app, [*args, "--bag", str(tmp_path / "db"),
                                      "--bag-format", "sqlite3"])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert sorted(f.name for f in (tmp_path / "db").iterdir()) == ["db.db3", "metadata.yaml"]
    assert list_topics(tmp_path / "db")["/goal"] == ("geometry_msgs/msg/PoseStamped", 1)
    bad = CliRunner().invoke(app, [*args, "--bag", str(tmp_path / "x"), "--bag-format", "db3"])
    assert bad.exit_code == 2 and "--bag-format 'db3'" in bad.output
    assert not (tmp_path / "x").exists()


def test_existing_bag_path_is_refused_cleanly(tmp_path: Path) -> None:
    (tmp_path / "bag").mkdir()
    result = CliRunner().invoke(
        app,
        ["run", "--scenario", "frontal_approach", "--out", str(tmp_path / "out"),
         "--bag", str(tmp_path / "bag")],
    )  # fmt: skip
    assert result.exit_code != 0
    assert "--bag" in result.output and "already exists" in result.output
    assert not (tmp_path / "out" / "episode.json").exists()


class Exploding:
    """A policy that fails after a few ticks."""

    name = "exploding"

    def __init__(self) -> None:
        self.inner = make_policy("dwa")
        self.planner_config = self.inner.planner_config
        self.ticks = 0

    def reset(self, seed: int | None = None) -> None:
        self.inner.reset(seed)

    def act(self, obs: Observation) -> Command:
        self.ticks += 1
        if self.ticks > 3:
            raise RuntimeError("boom")
        return self.inner.act(obs)

    def step_info(self) -> StepInfo:
        return self.inner.step_info()

    def stats(self) -> dict:
        return {"ticks": self.ticks}

    def close(self) -> None:
        self.inner.close()


def test_a_failed_episode_leaves_no_bag(tmp_path: Path) -> None:
    from vlm_social_nav.eval.runner import EpisodeRunner

    recorder = BagRecorder(Exploding(), tmp_path / "bag", record_images=False)
    runner = EpisodeRunner("frontal_approach", recorder)
    with pytest.raises(RuntimeError, match="boom"):
        try:
            runner.run(0)
        except BaseException:
            recorder.abort()
            raise
        finally:
            recorder.close()
    assert list(tmp_path.iterdir()) == []
