"""Agreement of a VLM spec with a dataset's teacher answers (`vsn distill eval DIR --vlm SPEC`).

Each labelled sample (the teacher's answer parsed) is asked again, as the advisor asked it:
`VLMRequest(prompt, image, scene, simulated=True)` with the sample's prompt, its frame and,
when the sample has one, the simulator's scene (so the oracle can answer), and its tracks as
the people seen from a robot at the origin heading +x (`people`, `state`: the student reads
them back exactly, `features.robot_frame_tracks`). The reply goes
through `bound_reply` and `parse_answer` like any answer. It agrees when its direction and
speed both equal the teacher's ("agreement"); "direction" and "speed" count each alone. An
answer that does not parse, or a query that fails, disagrees on both (and is counted in
`unparsed` / `failed`). Unlabelled samples are skipped (`skipped`).

State: the samples are asked in manifest order, episode by episode. A deterministic backend
(`vlm.base.is_deterministic`: the oracle, replay, the student) is built afresh for each
episode, as the collect built a fresh policy, and so a fresh teacher, for each: the oracle
remembers the turn it gave for a door ahead, so its answers depend on the questions before
them in the same episode, which are the same ones in the same order as in the collect. With
that, the oracle evaluated on a dataset it taught agrees on every sample. Any other backend
(a real VLM, whose construction may load a model) is built once.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from itertools import groupby
from pathlib import Path
from typing import Any

from vlm_social_nav.distill.dataset import (
    DistillSample,
    load_image,
    read_manifest,
    scene_from_json,
)
from vlm_social_nav.types import DIRECTIONS, SPEEDS

# (samples asked, samples to ask)
EvalProgress = Callable[[int, int], None]


def _rate(hits: int, n: int) -> float | None:
    return hits / n if n else None


def _class_table(
    keys: tuple[str, ...], rows: list[tuple[str, bool]]
) -> dict[str, dict[str, float | int | None]]:
    """Per teacher class: n and the fraction of them the backend matched."""
    table: dict[str, dict[str, float | int | None]] = {}
    for key in keys:
        hits = [ok for k, ok in rows if k == key]
        table[key] = {"n": len(hits), "agreement": _rate(sum(hits), len(hits))}
    return table


def _backend_options(spec: str, dir: Path) -> dict[str, Any]:
    """The `rules` the collect's policy gave a backend that has a `rules` option (the oracle
    follows the advisor's rule set, `policies.vlm_social_nav`), from DIR/dataset.json; {}
    for any other backend, or without a collect config (a log's or bag's dataset is
    collected by a VLM that reads its rules in the prompt)."""
    from vlm_social_nav.policies.vlm_social_nav import VLMSocialNavOptions
    from vlm_social_nav.vlm.base import backend_options_model

    model = backend_options_model(spec)
    if model is None or "rules" not in model.model_fields:
        return {}
    try:
        data = json.loads((dir / "dataset.json").read_bytes())
        policy = VLMSocialNavOptions.model_validate(data["config"]["policy_options"])
    except (OSError, ValueError, KeyError, TypeError):
        return {}
    prompt = policy.prompt or policy.advisor.prompt
    return {"rules": prompt.rules}


def evaluate(
    dir: str | Path,
    spec: str,
    progress: EvalProgress | None = None,
) -> dict[str, Any]:
    """Agreement of the VLM `spec` with the teacher answers of dataset `dir` (module doc).

    Returns {"dataset", "vlm", "teacher", "n", "skipped", "unparsed", "failed",
    "agreement", "direction", "speed", "per_class": {"direction", "speed", "pair"}} where
    the rates are fractions of `n` (None when n is 0) and per_class gives, for each of the
    teacher's classes, n and the fraction the backend matched (direction alone, speed alone,
    both for a pair "direction|speed"). InputError for a bad dataset (read_manifest,
    load_image); ValueError for a bad spec.
    """
    from vlm_social_nav.social.answer import parse_answer
    from vlm_social_nav.vlm.base import bound_reply, is_deterministic, make_backend

    dir = Path(dir)
    samples = read_manifest(dir)
    labelled = [s for s in samples if s.labelled]
    options = _backend_options(spec, dir)
    per_episode = is_deterministic(spec)
    backend = None if per_episode else make_backend(spec, **options)
    both = direction_hits = speed_hits = unparsed = failed = asked = 0
    by_direction: list[tuple[str, bool]] = []
    by_speed: list[tuple[str, bool]] = []
    by_pair: list[tuple[str, bool]] = []
    for _, episode in groupby(labelled, key=lambda s: s.episode):
        if per_episode:
            backend = make_backend(spec, **options)
        for sample in episode:
            answer = _ask(backend, dir, sample)
            if answer is None:
                failed += 1
                behavior = None
            else:
                behavior = parse_answer(bound_reply(answer).text)
                unparsed += behavior is None
            d_ok = behavior is not None and behavior.direction == sample.direction
            s_ok = behavior is not None and behavior.speed == sample.speed
            direction_hits += d_ok
            speed_hits += s_ok
            both += d_ok and s_ok
            by_direction.append((str(sample.direction), d_ok))
            by_speed.append((str(sample.speed), s_ok))
            by_pair.append((f"{sample.direction}|{sample.speed}", d_ok and s_ok))
            asked += 1
            if progress is not None:
                progress(asked, len(labelled))
    pairs = tuple(sorted({k for k, _ in by_pair}))
    n = len(labelled)
    teachers = sorted({s.teacher for s in samples})
    return {
        "dataset": str(dir),
        "vlm": spec,
        "teacher": teachers[0] if len(teachers) == 1 else (teachers or None),
        "n": n,
        "skipped": len(samples) - n,
        "unparsed": unparsed,
        "failed": failed,
        "agreement": _rate(both, n),
        "direction": _rate(direction_hits, n),
        "speed": _rate(speed_hits, n),
        "per_class": {
            "direction": _class_table(DIRECTIONS, by_direction),
            "speed": _class_table(SPEEDS, by_speed),
            "pair": _class_table(pairs, by_pair),
        },
    }


def _ask(backend: Any, dir: Path, sample: DistillSample) -> Any:
    """The backend's reply to the sample's question, or None when the query failed."""
    from vlm_social_nav.types import RobotState, TrackedPerson
    from vlm_social_nav.vlm.base import VLMError, VLMRequest

    # the sample's tracks are in the robot frame: the same people seen from a robot at the
    # origin heading +x, which `features.robot_frame_tracks` turns back into them exactly
    people = None
    if sample.tracks is not None:
        people = tuple(
            TrackedPerson(id=i, x=x, y=y, vx=vx, vy=vy, radius=r)
            for i, (x, y, vx, vy, r) in enumerate(sample.tracks)
        )
    request = VLMRequest(
        prompt=sample.prompt,
        image=load_image(dir, sample),
        scene=scene_from_json(sample.scene, f"{dir / 'manifest.jsonl'}: sample {sample.id!r}"),
        simulated=True,
        people=people,
        state=RobotState(0.0, 0.0, 0.0, sample.v, sample.w),
    )
    try:
        return backend.query(request)
    except (VLMError, OSError, TimeoutError):
        return None
