"""Demonstration bags -> (features, actions) arrays for training.

Samples are taken at each action message (/cmd_vel), with the latest scan and odometry at or
before it. Bags without /cmd_vel (SCAND's Spot logs, for example) use the odometry twist as
the action; bags without /goal (human teleoperation has none) use the robot's own position
`goal_lookahead` seconds later as the goal, the usual choice for SCAND-style imitation.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from pydantic import ConfigDict, Field

from vlm_social_nav.bc.features import FeatureConfig, goal_features, scan_features
from vlm_social_nav.data.bags import TopicMap, read_streams
from vlm_social_nav.finite import FiniteModel


class DatasetConfig(FiniteModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    goal_lookahead: float = Field(
        5.0, gt=0, description="without /goal: the pose this far ahead is the goal [s]"
    )
    max_staleness: float = Field(
        0.5, gt=0, description="drop samples whose scan or odometry is older than this [s]"
    )


def _latest(times: np.ndarray, t: float) -> int:
    return int(np.searchsorted(times, t + 1e-9, side="right")) - 1


def bag_samples(
    path: str | Path, topics: TopicMap, features: FeatureConfig, config: DatasetConfig
) -> tuple[np.ndarray, np.ndarray]:
    """(X (N, features.size) float32, Y (N, 2) float32 [v, w]) from one bag."""
    s = read_streams(path, topics, kinds=("scan", "cmd_vel", "odom", "goal"))
    t_scan, scans = s.get("scan")
    t_odom, odoms = s.get("odom")
    t_goal, goals = s.get("goal")
    t_cmd, cmds = s.get("cmd_vel")
    if not scans or not odoms:
        raise ValueError(
            f"bag {path}: needs LaserScan on {topics.scan!r} and Odometry on {topics.odom!r} "
            "(map other names with the topic map, e.g. 'scan=/front/scan,odom=/odometry')"
        )
    if not cmds:  # no commands logged: the odometry twist is the action
        t_cmd = t_odom
        cmds = [(o.v, o.w) for o in odoms]
    else:
        cmds = [(c.v, c.w) for c in cmds]
    xy = np.array([[o.x, o.y] for o in odoms])
    X, Y = [], []
    for t, action in zip(t_cmd, cmds, strict=True):
        i_s, i_o = _latest(t_scan, t), _latest(t_odom, t)
        if i_s < 0 or i_o < 0:
            continue
        if t - t_scan[i_s] > config.max_staleness or t - t_odom[i_o] > config.max_staleness:
            continue
        state = odoms[i_o]
        if goals:
            i_g = _latest(t_goal, t)
            if i_g < 0:
                continue
            goal = goals[i_g]
        else:
            j = min(_latest(t_odom, t + config.goal_lookahead), len(xy) - 1)
            goal = (float(xy[j, 0]), float(xy[j, 1]))
        X.append(
            np.concatenate(
                [scan_features(scans[i_s], features), goal_features(state, goal, features)]
            )
        )
        Y.append(action)
    return (
        np.asarray(X, dtype=np.float32).reshape(-1, features.size),
        np.asarray(Y, dtype=np.float32).reshape(-1, 2),
    )


def load_dataset(
    paths: Sequence[str | Path],
    topics: TopicMap | None = None,
    features: FeatureConfig | None = None,
    config: DatasetConfig | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Concatenated samples of every bag; ValueError when there are none."""
    topics, features, config = (
        topics or TopicMap(),
        features or FeatureConfig(),
        config or DatasetConfig(),
    )
    parts = [bag_samples(p, topics, features, config) for p in paths]
    X = np.concatenate([p[0] for p in parts]) if parts else np.zeros((0, features.size))
    Y = np.concatenate([p[1] for p in parts]) if parts else np.zeros((0, 2))
    if len(X) == 0:
        raise ValueError(f"no training samples in {[str(p) for p in paths]}")
    return X, Y
