"""Collect a distillation dataset: what a teacher VLM answers at the advisor's query moments.

From the simulator (`collect`): the real `vlm_social_nav` policy drives each episode
(scenario x seed, in that order) through `eval.runner.EpisodeRunner`, exactly as `vsn run`
and `vsn bench` do, so the queries are asked at the moments the advisor's gating chooses.
The teacher backend is wrapped by a `RecordingBackend` that keeps every question (the
prompt, the camera frame, the simulator's scene) and its reply. After the episode each
recorded question is matched, in order, with the record's `query_started` events (its time,
cues and ego state): one sample per query the advisor started (superseded ones included: the
teacher answered them). A query whose backend raised is not a sample (no answer); it is
counted in dataset.json under `failed`. With a deterministic teacher (the oracle) the
dataset is a pure function of (teacher, scenarios, seeds, options): two collects give the
same manifest byte for byte.

From rosbags (`collect_bags`): the same policy, with the YOLO detector, on each bag's
frames through the replay-bag path (`replay.bag.replay_bag`, as `vsn replay-bag` runs it),
the teacher wrapped the same way; the samples are matched with the replay ticks'
`query_started` events. A bag has no scene (`scene` is null) and no seed; its episode and
scenario are its stem and "bag:<stem>".

From an advisor query log (`collect_query_log`): the JSONL written with
`AdvisorConfig.log_images` (`social.querylog`), one sample per record with an answer and a
logged frame, in the order the queries were started. The log holds no cues and no angular
velocity: `cues` is [] and `w` 0.0; `v` is read from the prompt.

The dataset folder is written whole or not at all (`dataset.DatasetWriter`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ConfigDict, Field, model_validator

from vlm_social_nav.distill.dataset import (
    IMAGES,
    DatasetWriter,
    DistillSample,
    json_objects,
    scene_to_json,
)
from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.io import InputError
from vlm_social_nav.sim.random_scenes import RandomScenesConfig, random_scenario
from vlm_social_nav.vlm.base import (
    DEFAULT_MAX_ANSWER_CHARS,
    VLMBackend,
    VLMReply,
    VLMRequest,
    bound_reply,
)

# (episodes done, episodes in all, what the last one gave: episode, samples, termination)
Progress = Callable[[int, int, dict[str, Any]], None]


def _packaged_scenarios() -> list[str]:
    from vlm_social_nav.sim.scenario import scenario_names

    return scenario_names()


class CollectConfig(FiniteModel):
    """What `collect` runs: the teacher, the episodes, the policy's and world's settings."""

    model_config = ConfigDict(extra="forbid")

    teacher: str = Field(
        "oracle", description="the teacher's VLM spec (make_backend); default 'oracle'"
    )
    scenarios: list[str] = Field(
        default_factory=_packaged_scenarios,
        description="scenario names or YAML paths, in this order; default every packaged one",
    )
    random_scenes: list[int] = Field(
        default_factory=list,
        description="indices of generated scenes (sim.random_scenes.random_scenario) played "
        "after the scenarios, each at every seed; default [] (none)",
    )
    random_scenes_config: RandomScenesConfig = Field(
        default_factory=RandomScenesConfig, description="the scene generator's ranges and seed"
    )
    seeds: list[int] = Field(
        default_factory=lambda: [0], min_length=1, description="episode seeds; default [0]"
    )
    policy_options: dict[str, Any] = Field(
        default_factory=dict,
        description="more options of the vlm_social_nav policy (e.g. advisor: {...}); 'vlm' "
        "is the teacher; default {} (the policy's defaults, as in vsn bench)",
    )
    world_config: dict[str, Any] = Field(
        default_factory=dict, description="WorldConfig fields; default {} (its defaults)"
    )
    timeout_s: float | None = Field(
        None,
        gt=0,
        description="end each episode after this much simulated time instead of the "
        "scenario's timeout [s] (short collects, tests); default None (the scenario's)",
    )

    @model_validator(mode="after")
    def _some_scene(self) -> CollectConfig:
        if not self.scenarios and not self.random_scenes:
            raise ValueError("no episodes: give scenarios or random_scenes")
        if any(i < 0 for i in self.random_scenes):
            raise ValueError("random_scenes: indices must be >= 0")
        return self


@dataclass(frozen=True)
class RecordedQuery:
    """One question the advisor asked and what the backend did with it."""

    request: VLMRequest
    reply: VLMReply | None
    error: BaseException | None


class RecordingBackend:
    """Asks `inner` and keeps every request with its reply (or error), in call order.

    Everything else (attributes such as the oracle's `last_rule`) is `inner`'s, except
    `reads_image`: a dataset needs the frame of every question, whatever the teacher reads.
    """

    reads_image = True

    def __init__(self, inner: VLMBackend) -> None:
        self.inner = inner
        self.name = getattr(inner, "name", type(inner).__name__)
        self.calls: list[RecordedQuery] = []

    def query(self, request: VLMRequest) -> VLMReply:
        try:
            reply = self.inner.query(request)
        except Exception as exc:
            self.calls.append(RecordedQuery(request, None, exc))
            raise
        self.calls.append(RecordedQuery(request, reply, None))
        return reply

    def __getattr__(self, name: str) -> Any:
        if name == "inner":  # not set yet (a copy being built): no recursion
            raise AttributeError(name)
        return getattr(self.inner, name)


def episode_name(scenario: str, seed: int) -> str:
    """The episode group key, e.g. 'frontal_approach-s0003'."""
    return f"{scenario}-s{seed:04d}"


def _sample(
    sample_id: str,
    episode: str,
    scenario: str,
    seed: int | None,
    t: float,
    prompt: str,
    v: float,
    w: float,
    cues: list[str],
    teacher: str,
    answer: str,
    scene: dict[str, Any] | None,
    tracks: list[tuple[float, float, float, float, float]] | None = None,
) -> DistillSample:
    from vlm_social_nav.social.answer import parse_answer

    behavior = parse_answer(answer)
    return DistillSample(
        id=sample_id,
        episode=episode,
        scenario=scenario,
        seed=seed,
        t=t,
        image=f"{IMAGES}/{sample_id}.png",
        prompt=prompt,
        v=v,
        w=w,
        cues=sorted(cues),
        teacher=teacher,
        answer=answer,
        direction=None if behavior is None else behavior.direction,
        speed=None if behavior is None else behavior.speed,
        scene=scene,
        tracks=tracks,
    )


def request_tracks(request: VLMRequest) -> list[tuple[float, float, float, float, float]] | None:
    """The request's tracked people in the robot frame (`features.robot_frame_tracks`), as
    the manifest keeps them; None when the request has none (no tracker)."""
    from vlm_social_nav.distill.features import robot_frame_tracks

    if request.people is None or request.state is None:
        return None
    rows = robot_frame_tracks(request.people, request.state)
    return [(float(x), float(y), float(vx), float(vy), float(r)) for x, y, vx, vy, r in rows]


@dataclass(frozen=True)
class StartedQuery:
    """What a `query_started` event says of a query: when, the ego state, the cues."""

    t: float  # [s]
    v: float  # [m/s]
    w: float  # [rad/s]
    cues: list[str]


def match_samples(
    where: str,
    episode: str,
    scenario: str,
    seed: int | None,
    teacher: str,
    starts: list[StartedQuery],
    calls: list[RecordedQuery],
    max_answer_chars: int,
    id_digits: int = 3,
) -> tuple[list[tuple[DistillSample, np.ndarray]], int, int]:
    """The samples of one episode (or bag): the k-th started query with the k-th question
    the teacher got, id EPISODE-qK. Returns (samples with their frames, failed, no_image):
    a question the teacher failed, or one without a frame, is no sample. RuntimeError when
    the counts differ (the advisor asks the backend once per started query)."""
    if len(starts) != len(calls):
        raise RuntimeError(
            f"{where}: {len(starts)} queries started but the teacher was asked {len(calls)} times"
        )
    samples: list[tuple[DistillSample, np.ndarray]] = []
    failed = no_image = 0
    for k, (start, call) in enumerate(zip(starts, calls, strict=True)):
        if call.reply is None:
            failed += 1
            continue
        if call.request.image is None:
            no_image += 1
            continue
        reply = bound_reply(call.reply, max_answer_chars)
        sample = _sample(
            f"{episode}-q{k:0{id_digits}d}",
            episode,
            scenario,
            seed,
            start.t,
            call.request.prompt,
            start.v,
            start.w,
            start.cues,
            teacher,
            reply.text,
            scene_to_json(call.request.scene),
            request_tracks(call.request),
        )
        samples.append((sample, np.asarray(call.request.image)))
    return samples, failed, no_image


def run_episode_samples(
    scenario: Any,
    seed: int,
    config: CollectConfig,
    max_answer_chars: int = DEFAULT_MAX_ANSWER_CHARS,
) -> tuple[list[tuple[DistillSample, np.ndarray]], dict[str, Any]]:
    """One episode of the vlm_social_nav policy with the recorded teacher: its samples (with
    their frames) and what happened (termination, queries, failed, no_image)."""
    from vlm_social_nav.eval.runner import EpisodeRunner
    from vlm_social_nav.policies.vlm_social_nav import VLMSocialNavOptions, VLMSocialNavPolicy
    from vlm_social_nav.sim.world import WorldConfig

    options = {**config.policy_options, "vlm": config.teacher}
    model = VLMSocialNavOptions.model_validate(options)
    if model.mode != "simulated":  # a worker thread may still be asking when the episode ends
        raise ValueError(
            f"policy option mode={model.mode!r}: collect runs the advisor in mode 'simulated'"
        )
    recorders: list[RecordingBackend] = []

    def wrap(backend: VLMBackend) -> VLMBackend:
        recorders.append(RecordingBackend(backend))
        return recorders[-1]

    policy = VLMSocialNavPolicy(model, wrap_backend=wrap)
    try:
        runner = EpisodeRunner(
            scenario, policy, WorldConfig(**config.world_config), policy_options=options
        )
        record = runner.run(seed)
    finally:
        policy.close()
    events = [q for step in record.steps for q in step.queries if q.event == "query_started"]
    starts = [
        StartedQuery(float(q.t), float(q.v or 0.0), float(q.w or 0.0), list(q.cues)) for q in events
    ]
    episode = episode_name(record.scenario, seed)
    samples, failed, no_image = match_samples(
        f"{record.scenario} seed {seed}",
        episode,
        record.scenario,
        seed,
        config.teacher,
        starts,
        recorders[0].calls,
        max_answer_chars,
    )
    info = {
        "episode": episode,
        "termination": record.termination,
        "queries": len(starts),
        "samples": len(samples),
        "failed": failed,
        "no_image": no_image,
    }
    return samples, info


def collect(
    out: str | Path,
    config: CollectConfig | None = None,
    force: bool = False,
    progress: Progress | None = None,
) -> dict[str, Any]:
    """Run every (scenario, seed) episode with the recorded teacher into dataset folder `out`.

    ValueError (one line naming `out`) for an existing non-empty `out` unless `force` (then
    it is replaced, only once the new dataset is complete). Returns dataset.json's content.
    """
    from vlm_social_nav.sim.scenario import load_scenario
    from vlm_social_nav.social.advisor import AdvisorConfig

    config = config or CollectConfig()
    scenarios = [load_scenario(s) for s in config.scenarios]
    scenarios += [random_scenario(i, config.random_scenes_config) for i in config.random_scenes]
    if config.timeout_s is not None:
        scenarios = [s.model_copy(update={"timeout": config.timeout_s}) for s in scenarios]
    advisor = AdvisorConfig.model_validate(config.policy_options.get("advisor") or {})
    total = len(scenarios) * len(config.seeds)
    episodes: list[dict[str, Any]] = []
    start = time.perf_counter()
    with DatasetWriter(out, force) as writer:
        for scenario in scenarios:
            for seed in config.seeds:
                samples, info = run_episode_samples(
                    scenario, seed, config, advisor.max_answer_chars
                )
                for sample, image in samples:
                    writer.add(sample, image)
                episodes.append(info)
                if progress is not None:
                    progress(len(episodes), total, info)
        summary = {
            "source": "simulator",
            "teacher": config.teacher,
            "scenarios": [s.name for s in scenarios],
            "seeds": list(config.seeds),
            "config": config.model_dump(mode="json"),
            "episodes": episodes,
            "queries": sum(e["queries"] for e in episodes),
            "failed": sum(e["failed"] for e in episodes),
            "no_image": sum(e["no_image"] for e in episodes),
        }
        data = writer.commit(summary)
    data["wall_s"] = time.perf_counter() - start  # not written: the files hold no wall time
    return data


def collect_bags(
    bags: list[str | Path],
    out: str | Path,
    teacher: str,
    detector_options: dict[str, Any],
    topics: Any = None,
    replay: Any = None,
    policy_options: dict[str, Any] | None = None,
    force: bool = False,
    progress: Progress | None = None,
) -> dict[str, Any]:
    """Run the vlm_social_nav policy (detector 'yolo' with `detector_options`, the teacher
    recorded) over each bag (`replay.bag.replay_bag` with `topics`, a TopicMap, and
    `replay`, a BagReplayConfig) into dataset folder `out`. ValueError, one line, for an
    existing non-empty `out` unless `force`, for two bags of the same stem, and for what
    replay_bag refuses (a missing bag or topic). Returns dataset.json's content."""
    from vlm_social_nav.policies.vlm_social_nav import VLMSocialNavOptions, VLMSocialNavPolicy
    from vlm_social_nav.replay.bag import BagReplayConfig, replay_bag
    from vlm_social_nav.social.advisor import AdvisorConfig

    paths = [Path(b) for b in bags]
    stems: dict[str, Path] = {}
    for path in paths:
        if path.stem in stems:
            raise ValueError(f"bags {stems[path.stem]} and {path} have the same name {path.stem!r}")
        stems[path.stem] = path
    replay = replay or BagReplayConfig()
    options = {
        "planner": {"dt": replay.dt},
        **(policy_options or {}),
        "vlm": teacher,
        "detector": "yolo",
        "detector_options": detector_options,
        "mode": "simulated",
    }
    model = VLMSocialNavOptions.model_validate(options)
    max_chars = AdvisorConfig.model_validate(options.get("advisor") or {}).max_answer_chars
    recorders: list[RecordingBackend] = []

    def wrap(backend: VLMBackend) -> VLMBackend:
        recorders.append(RecordingBackend(backend))
        return recorders[-1]

    episodes: list[dict[str, Any]] = []
    with DatasetWriter(out, force) as writer:
        for path in paths:
            policy = VLMSocialNavPolicy(model, wrap_backend=wrap)
            try:
                ticks, _ = replay_bag(path, policy, topics, replay)
            finally:
                policy.close()
            events = [q for k in ticks for q in k.queries if q["event"] == "query_started"]
            starts = [
                StartedQuery(
                    float(q["t"]),
                    float(q.get("v") or 0.0),
                    float(q.get("w") or 0.0),
                    list(q.get("cues") or ()),
                )
                for q in events
            ]
            stem = path.stem
            samples, failed, no_image = match_samples(
                f"bag {path}",
                stem,
                f"bag:{stem}",
                None,
                teacher,
                starts,
                recorders[-1].calls,
                max_chars,
                id_digits=4,
            )
            for sample, image in samples:
                writer.add(sample, image)
            info = {
                "episode": stem,
                "bag": str(path),
                "ticks": len(ticks),
                "queries": len(starts),
                "samples": len(samples),
                "failed": failed,
                "no_image": no_image,
            }
            episodes.append(info)
            if progress is not None:
                progress(len(episodes), len(paths), info)
        summary = {
            "source": "bags",
            "teacher": teacher,
            "scenarios": [f"bag:{p.stem}" for p in paths],
            "seeds": [],
            "config": {
                "replay": replay.model_dump(mode="json"),
                "topics": None if topics is None else topics.model_dump(),
                "policy_options": {k: v for k, v in options.items() if k != "detector_options"},
            },
            "episodes": episodes,
            "queries": sum(e["queries"] for e in episodes),
            "failed": sum(e["failed"] for e in episodes),
            "no_image": sum(e["no_image"] for e in episodes),
        }
        return writer.commit(summary)


def collect_query_log(
    log: str | Path,
    out: str | Path,
    force: bool = False,
) -> dict[str, Any]:
    """A dataset from an advisor query log (JSONL with its `<stem>.images/` frames).

    One sample per record with an answer and a logged frame, ordered by the query's start
    time `t` (then file order); records without an answer (a failure) or without a frame are
    counted, not kept. InputError naming the log and line for a line that is not a JSON
    object or lacks a field, and naming the frame for an unreadable one.
    """
    import imageio.v3 as iio

    from vlm_social_nav.vlm.oracle import ego_speed

    log = Path(log)
    if not log.is_file():
        raise InputError(f"query log {log} does not exist")
    records: list[tuple[float, int, dict[str, Any]]] = []
    for number, record in json_objects(log):
        for key in ("t", "prompt"):
            if key not in record:
                raise InputError(f"{log}:{number}: field {key!r} is missing")
        t = record["t"]
        if not isinstance(t, int | float) or isinstance(t, bool) or not math.isfinite(t):
            raise InputError(f"{log}:{number}: field 't' must be a finite number, got {t!r}")
        if not isinstance(record["prompt"], str):
            raise InputError(f"{log}:{number}: field 'prompt' must be a string")
        records.append((float(t), number, record))
    records.sort(key=lambda item: (item[0], item[1]))
    stem = log.stem
    no_answer = no_image = 0
    with DatasetWriter(out, force) as writer:
        for k, (t, number, record) in enumerate(records):
            answer = record.get("answer")
            if not isinstance(answer, str):
                no_answer += 1
                continue
            image_file = record.get("image_file")
            if not image_file:
                no_image += 1
                continue
            path = log.parent / image_file
            try:
                image = np.asarray(iio.imread(path, plugin="pillow"))
            except Exception as exc:
                raise InputError(f"{path} (frame of {log}:{number}): cannot read: {exc}") from None
            v = ego_speed(record["prompt"])
            sample = _sample(
                f"{stem}-q{k:04d}",
                stem,
                f"log:{stem}",
                None,
                t,
                record["prompt"],
                0.0 if v is None else v,
                0.0,
                [],
                str(record.get("backend") or "unknown"),
                answer,
                None,
            )
            writer.add(sample, image)
        teachers = sorted({s.teacher for s in writer.samples})
        summary = {
            "source": "query_log",
            "log": str(log),
            "teacher": teachers[0] if len(teachers) == 1 else teachers,
            "scenarios": [f"log:{stem}"],
            "seeds": [],
            "queries": len(records),
            "no_answer": no_answer,
            "no_image": no_image,
        }
        return writer.commit(summary)
