"""Each protocol scenario runs to an outcome with DWA and is a pure function of its seed."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from vlm_social_nav.eval.runner import run_episode

PROTOCOL = ("frontal_approach", "frontal_gesture", "intersection", "narrow_doorway")


def _episode_json(tmp_path: Path, scenario: str, seed: int, tag: str) -> dict:
    record = run_episode(scenario, "dwa", seed)
    path = tmp_path / f"{scenario}-{seed}-{tag}.json"
    record.save(path)
    data = json.loads(path.read_text())
    data.pop("info", None)  # wall-clock timing lives here
    return data


@pytest.mark.slow
@pytest.mark.parametrize("scenario", PROTOCOL)
def test_scenario_runs_to_an_outcome_and_is_reproducible(tmp_path: Path, scenario: str):
    first = _episode_json(tmp_path, scenario, 0, "a")
    again = _episode_json(tmp_path, scenario, 0, "b")
    other = _episode_json(tmp_path, scenario, 1, "c")
    assert first["termination"] in ("collision", "goal", "timeout")
    assert first["scenario"] == scenario
    assert len(first["steps"]) >= 50  # an episode of several seconds, not an instant end
    assert first == again
    assert first["steps"] != other["steps"]
    # the person really comes near the robot: a real interaction for a plain DWA
    closest = min(
        ((s["x"] - p["x"]) ** 2 + (s["y"] - p["y"]) ** 2) ** 0.5
        for s in first["steps"] for p in s["pedestrians"]
    )
    assert closest < 2.0
