"""Episodes in the MuJoCo world: outcomes, complete and reproducible records, social behaviour."""

from __future__ import annotations

import json
from typing import ClassVar

import imageio.v2 as imageio
import numpy as np
import pytest

from vlm_social_nav.eval.record import EpisodeRecord
from vlm_social_nav.eval.runner import EpisodeRunner, run_episode
from vlm_social_nav.policies.base import make_policy
from vlm_social_nav.sim.scenario import load_scenario
from vlm_social_nav.sim.world import WorldConfig
from vlm_social_nav.vlm.base import VLMReply, VLMRequest, register_backend

SCENARIOS = ("frontal_approach", "frontal_gesture", "intersection", "narrow_doorway")


def episode_json(record: EpisodeRecord, tmp_path, name: str) -> bytes:
    path = tmp_path / f"{name}.json"
    record.save(path)
    return path.read_bytes()


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_each_scenario_runs_to_an_outcome_with_dwa_reproducibly(scenario, tmp_path):
    record = run_episode(scenario, "dwa", seed=0)
    again = run_episode(scenario, "dwa", seed=0)
    other = run_episode(scenario, "dwa", seed=1)
    assert episode_json(record, tmp_path, "a") == episode_json(again, tmp_path, "b")
    assert episode_json(record, tmp_path, "a") != episode_json(other, tmp_path, "c")
    assert record.termination in ("collision", "goal", "timeout")
    assert record.scenario == scenario and record.policy == "dwa" and record.seed == 0
    last = record.steps[-1]
    goal_distance = np.hypot(last.x - record.goal[0], last.y - record.goal[1])
    if record.termination == "goal":
        assert goal_distance <= record.goal_tolerance
    if record.termination == "timeout":
        assert last.t >= record.timeout - 1e-6
    assert last.t <= record.timeout + 1e-6
    assert (last.cmd_v, last.cmd_w) == (0.0, 0.0)  # the final state: the robot is stopped
    times = record.times()
    assert np.allclose(np.diff(times), record.dt)
    assert record.steps[0].t == 0.0
    assert all(s.pedestrians for s in record.steps)
    assert record.walls and record.expected


def test_the_record_is_complete_and_round_trips(tmp_path):
    record = run_episode("frontal_gesture", make_policy("vlm_social_nav"), seed=2)
    scenario = load_scenario("frontal_gesture")
    assert record.expected == scenario.expected
    assert record.timeout == scenario.timeout
    assert record.goal_tolerance == scenario.robot.goal_tolerance
    assert record.robot_radius > 0 and record.dt == 0.1
    assert np.hypot(record.start[0] - record.steps[0].x, record.start[1] - record.steps[0].y) == 0
    assert any(e for e in record.events)  # the scripted gesture fired
    assert any(s.detections for s in record.steps)
    assert any(s.advice for s in record.steps)
    events = [e.event for s in record.steps for e in s.queries]
    assert "query_started" in events and "query_answered" in events
    assert record.info["policy"]["vlm"] == "oracle"
    path = tmp_path / "episode.json"
    record.save(path)
    again = EpisodeRecord.load(path)
    assert json.dumps(again.to_dict(), sort_keys=True) == json.dumps(
        json.loads(path.read_text()), sort_keys=True
    )


def test_vlm_social_nav_same_seed_same_episode_json_different_seeds_differ(tmp_path):
    policy = "vlm_social_nav"
    first = episode_json(run_episode("frontal_gesture", policy, seed=5), tmp_path, "a")
    second = episode_json(run_episode("frontal_gesture", policy, seed=5), tmp_path, "b")
    other = episode_json(run_episode("frontal_gesture", policy, seed=6), tmp_path, "c")
    assert first == second
    assert first != other


def test_the_oracle_makes_the_robot_stop_for_the_gesture():
    dwa = run_episode("frontal_gesture", "dwa", seed=1)
    social = run_episode("frontal_gesture", "vlm_social_nav", seed=1)

    def speeds_while_gesturing(record):
        return [s.v for s in record.steps if any(p.gesturing for p in s.pedestrians)]

    assert speeds_while_gesturing(social), "the scripted gesture never showed"
    assert min(speeds_while_gesturing(social)) < 0.02  # it stops
    assert min(speeds_while_gesturing(dwa) or [1.0]) > 0.05  # plain DWA does not
    answers = {e.answer for s in social.steps for e in s.queries}
    assert "Move straight with stop" in answers


def test_the_oracle_makes_the_robot_keep_right_in_a_frontal_approach():
    def lateral_offset_when_passing(record):
        """Robot y minus person y when the person is abreast (the corridor runs along x)."""
        offsets = [
            s.y - s.pedestrians[0].y for s in record.steps if abs(s.x - s.pedestrians[0].x) < 0.5
        ]
        return float(np.mean(offsets))

    for seed in (0, 1):
        social = run_episode("frontal_approach", "vlm_social_nav", seed=seed)
        assert social.termination == "goal"
        assert lateral_offset_when_passing(social) < -0.3  # passes with the person on its left
        answers = {e.answer for s in social.steps for e in s.queries}
        assert "Move right with slow down" in answers


def test_video_of_a_short_run(tmp_path):
    short = load_scenario("frontal_approach").model_copy(update={"timeout": 1.5})
    runner = EpisodeRunner(
        short, "vlm_social_nav", render_video=True, video_path=tmp_path / "episode.mp4"
    )
    record = runner.run(3)
    runner.close()
    assert record.termination == "timeout"
    frames = list(imageio.get_reader(tmp_path / "episode.mp4").iter_data())
    assert len(frames) == len(record.steps)
    assert frames[0].shape[2] == 3 and frames[0].std() > 5
    assert runner.timing["steps"] == len(record.steps)
    # Rendering for the video changes nothing in the episode itself.
    plain = run_episode(short, "vlm_social_nav", seed=3)
    assert plain.to_dict() == record.to_dict()


def test_bad_arguments():
    with pytest.raises(ValueError, match="dt"):
        EpisodeRunner("frontal_approach", make_policy("dwa"), WorldConfig(dt=0.2))
    with pytest.raises(ValueError, match="video_path"):
        EpisodeRunner("frontal_approach", "dwa", render_video=True)
    with pytest.raises(ValueError, match="policy"):
        run_episode("frontal_approach", "no_such_policy", seed=0)
    with pytest.raises((ValueError, FileNotFoundError)):
        run_episode("no_such_scenario", "dwa", seed=0)


class RecordingVLM:
    """A stand-in for a real VLM: keeps every request, always answers the same."""

    name = "recording"
    requests: ClassVar[list[VLMRequest]] = []

    def query(self, request: VLMRequest) -> VLMReply:
        RecordingVLM.requests.append(request)
        return VLMReply(text="Move straight with stop", latency_s=1.0)


register_backend("test_recording")(lambda arg="", **options: RecordingVLM())


def test_a_vlm_sees_the_rendered_camera_frame_and_the_paper_prompt():
    RecordingVLM.requests.clear()
    # the paper's advisor: one query at a time (the fast layer's gesture query would pre-empt
    # the first and drop its answer; test_preemption.py)
    policy = make_policy("vlm_social_nav", vlm="test_recording", reflexes=False)
    record = run_episode("frontal_gesture", policy, seed=0)
    assert RecordingVLM.requests, "no query was made"
    request = RecordingVLM.requests[0]
    assert request.image is not None and request.image.shape == (240, 320, 3)
    assert request.image.std() > 5  # a real frame, not blank
    assert "linear velocity:" in request.prompt and "Move DIRECTION with SPEED" in request.prompt
    # The answer arrives latency_s = 1.0 s of simulated time after the query started.
    started = [e.t for s in record.steps for e in s.queries if e.event == "query_started"]
    answered = [
        (e.t, e.t_start) for s in record.steps for e in s.queries if e.event == "query_answered"
    ]
    assert answered and answered[0][1] == started[0]
    assert answered[0][0] == pytest.approx(started[0] + 1.0)


def test_the_oracle_makes_the_robot_let_the_person_through_the_door():
    def first_time(record, through):
        return next((s.t for s in record.steps if through(s)), np.inf)

    def robot_through(s):
        return s.x > 5.0  # the dividing wall is at x = 5 m

    def person_through(s):
        return s.pedestrians[0].x < 5.0

    dwa = run_episode("narrow_doorway", "dwa", seed=0)
    social = run_episode("narrow_doorway", "vlm_social_nav", seed=0)
    assert first_time(dwa, robot_through) < first_time(dwa, person_through)  # DWA goes first
    assert first_time(social, person_through) < first_time(social, robot_through)  # it waits
    answers = {e.answer for s in social.steps for e in s.queries}
    assert "Move straight with stop" in answers


def test_the_oracle_makes_the_robot_give_a_crossing_person_room():
    def min_gap(record):
        return min(
            np.hypot(s.x - p.x, s.y - p.y) - p.radius - record.robot_radius
            for s in record.steps
            for p in s.pedestrians
        )

    for seed in (0, 1):
        dwa = run_episode("intersection", "dwa", seed=seed)
        social = run_episode("intersection", "vlm_social_nav", seed=seed)
        assert min_gap(social) > min_gap(dwa) + 0.2
        answers = {e.answer for s in social.steps for e in s.queries}
        assert answers & {"Move straight with slow down", "Move straight with stop"}
