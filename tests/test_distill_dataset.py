"""The distillation dataset on disk (vlm_social_nav.distill.dataset) and the conversion of an
advisor query log into one (distill.collect.collect_query_log): round trips, class counts,
one-line errors naming the file / line / field, and the all-or-nothing folder write."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import imageio.v3 as iio
import numpy as np
import pytest

from vlm_social_nav.distill.collect import collect_query_log
from vlm_social_nav.distill.dataset import (
    DatasetWriter,
    DistillSample,
    class_counts,
    load_image,
    read_manifest,
    scene_from_json,
    scene_to_json,
)
from vlm_social_nav.io import InputError
from vlm_social_nav.types import DoorState, PersonState, SceneDescription


def sample(i: int, direction: str | None = "left", speed: str | None = "stop") -> DistillSample:
    """A sample with id q{i}, the given labels, and the frame path images/q{i}.png."""
    return DistillSample(
        id=f"q{i}",
        episode="ep",
        scenario="sc",
        seed=1,
        t=0.5 * i,
        image=f"images/q{i}.png",
        prompt=f"prompt {i}\n- linear velocity: 0.30",
        v=0.3,
        w=-0.1,
        cues=["person"],
        teacher="oracle",
        answer="Move left with stop",
        direction=direction,
        speed=speed,
    )


TRACKS = [(2.0, -0.5, -1.0, 0.25, 0.3), (-1.5, 1.0, 0.5, 0.0, 0.25)]  # robot frame


def frame(seed: int, shape: tuple[int, int] = (6, 8)) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, (*shape, 3), dtype=np.uint8)


def write(out: Path, samples: list[DistillSample]) -> dict[str, Any]:
    with DatasetWriter(out) as writer:
        for s in samples:
            writer.add(s, frame(int(s.id[1:])))
        return writer.commit({"teacher": "oracle"})


def test_round_trip_keeps_samples_order_and_pixels(tmp_path: Path) -> None:
    """What the writer got comes back from read_manifest (same order) and load_image (the
    exact pixels: PNG is lossless)."""
    samples = [sample(2), sample(0, "right", "constant"), sample(1, None, None)]
    write(tmp_path / "ds", samples)
    back = read_manifest(tmp_path / "ds")
    assert back == samples
    for s in back:
        np.testing.assert_array_equal(load_image(tmp_path / "ds", s), frame(int(s.id[1:])))
    assert [s.labelled for s in back] == [True, True, False]


def test_dataset_json_counts_by_hand(tmp_path: Path) -> None:
    """dataset.json holds the summary given and the class counts: 3 samples, 2 labelled
    (left|stop, right|constant), 1 unlabelled."""
    samples = [sample(0), sample(1, "right", "constant"), sample(2, None, None)]
    data = write(tmp_path / "ds", samples)
    on_disk = json.loads((tmp_path / "ds" / "dataset.json").read_text())
    assert on_disk == data
    assert data["teacher"] == "oracle"
    counts = data["counts"]
    assert (counts["samples"], counts["labelled"], counts["unlabelled"]) == (3, 2, 1)
    assert counts["direction"] == {"left": 1, "straight": 0, "right": 1}
    assert counts["speed"] == {"slow down": 0, "speed up": 0, "constant": 1, "stop": 1}
    assert counts["pair"] == {"left|stop": 1, "right|constant": 1}
    assert class_counts([])["pair"] == {}


def test_manifest_lines_are_sorted_json(tmp_path: Path) -> None:
    """One line per sample, keys sorted (equal samples give equal bytes)."""
    write(tmp_path / "ds", [sample(0), sample(1)])
    lines = (tmp_path / "ds" / "manifest.jsonl").read_text().splitlines()
    assert len(lines) == 2
    assert list(json.loads(lines[0])) == sorted(json.loads(lines[0]))


def test_exception_leaves_no_folder_and_no_temp(tmp_path: Path) -> None:
    """An exception while writing leaves neither DIR nor the temp folder beside it."""
    with pytest.raises(RuntimeError), DatasetWriter(tmp_path / "ds") as writer:
        writer.add(sample(0), frame(0))
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_refuses_non_empty_folder_unless_force(tmp_path: Path) -> None:
    """A non-empty DIR is refused (one line naming it); with force it is replaced, but only
    at commit: a failure before leaves the old dataset whole."""
    out = tmp_path / "ds"
    write(out, [sample(0)])
    with pytest.raises(ValueError, match=f"{out} exists and is not empty"):
        DatasetWriter(out)
    with pytest.raises(RuntimeError), DatasetWriter(out, force=True) as writer:
        writer.add(sample(5), frame(5))
        raise RuntimeError("boom")
    assert [s.id for s in read_manifest(out)] == ["q0"]
    write_forced = DatasetWriter(out, force=True)
    with write_forced as writer:
        writer.add(sample(7), frame(7))
        writer.commit({})
    assert [s.id for s in read_manifest(out)] == ["q7"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ds"]
    assert sorted(p.name for p in (out / "images").iterdir()) == ["q7.png"]
    empty = tmp_path / "empty"
    empty.mkdir()
    DatasetWriter(empty).__exit__(None, None, None)  # an empty folder is fine


def test_writer_folders(tmp_path: Path) -> None:
    """The temp folder is a hidden '.NAME.partial-*' beside the output (same filesystem for
    the rename); missing parent folders of the output, and of a frame's path, are made; a
    frame is PNG whatever its file name says; a file as output is refused."""
    out = tmp_path / "a" / "b" / "ds"
    with DatasetWriter(out) as writer:
        assert writer.tmp.parent == out.parent
        assert writer.tmp.name.startswith(".ds.partial-")
        s = sample(0).model_copy(update={"image": "frames/x/q0.frame"})
        writer.add(s, frame(0))
        writer.commit({})
    assert (out / "frames" / "x" / "q0.frame").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    np.testing.assert_array_equal(load_image(out, read_manifest(out)[0]), frame(0))
    (tmp_path / "f").write_text("x")
    with pytest.raises(ValueError, match=f"{tmp_path / 'f'} is a file, not a dataset folder"):
        DatasetWriter(tmp_path / "f")


def test_writer_refuses_paths_outside(tmp_path: Path) -> None:
    """A sample whose frame path leaves the folder is refused before anything is written."""
    with DatasetWriter(tmp_path / "ds") as writer:
        for bad in ("../escape.png", str(tmp_path / "abs.png")):
            s = sample(0).model_copy(update={"image": bad})
            with pytest.raises(ValueError, match="sample 'q0': field 'image'"):
                writer.add(s, frame(0))
    assert list(tmp_path.iterdir()) == []


def test_dataset_json_format_and_nan(tmp_path: Path) -> None:
    """dataset.json is indented by 1 with sorted keys ('counts' before 'teacher'); a NaN in
    the summary is refused and leaves nothing."""
    write(tmp_path / "ds", [sample(0)])
    text = (tmp_path / "ds" / "dataset.json").read_text()
    assert text.startswith('{\n "counts": {\n  "direction": {')
    assert text.endswith('\n "teacher": "oracle"\n}\n')
    with pytest.raises(ValueError), DatasetWriter(tmp_path / "ds2") as writer:
        writer.add(sample(0), frame(0))
        writer.commit({"wall_s": float("nan")})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ds"]


def test_writer_rejects_bad_frames_and_duplicate_ids(tmp_path: Path) -> None:
    """Frames must be HxWx3 uint8; an id is used once."""
    with DatasetWriter(tmp_path / "ds") as writer:
        with pytest.raises(ValueError, match="HxWx3 uint8"):
            writer.add(sample(0), np.zeros((4, 4), np.uint8))
        with pytest.raises(ValueError, match="HxWx3 uint8"):
            writer.add(sample(0), np.zeros((4, 4, 3), np.float32))
        writer.add(sample(0), frame(0))
        with pytest.raises(ValueError, match="'q0' is used twice"):
            writer.add(sample(0), frame(0))


def test_missing_folder_or_manifest(tmp_path: Path) -> None:
    """A folder without a manifest: one line naming DIR/manifest.jsonl."""
    with pytest.raises(InputError, match=f"dataset '{tmp_path / 'nope'}' is not a folder"):
        read_manifest(tmp_path / "nope")
    with pytest.raises(InputError) as err:
        read_manifest(tmp_path)
    assert str(err.value) == (
        f"{tmp_path / 'manifest.jsonl'}: no manifest in dataset folder '{tmp_path}'"
    )


def manifest_with(tmp_path: Path, second_line: str) -> Path:
    """A dataset whose manifest's line 2 is `second_line` (line 1 is good, line 3 blank)."""
    write(tmp_path / "ds", [sample(0)])
    path = tmp_path / "ds" / "manifest.jsonl"
    path.write_text(path.read_text() + second_line + "\n\n")
    return path


def test_blank_line_between_samples(tmp_path: Path) -> None:
    """A blank line in the middle is skipped, the lines after it still read."""
    write(tmp_path / "ds", [sample(0)])
    path = tmp_path / "ds" / "manifest.jsonl"
    path.write_text(path.read_text() + "\n   \n" + good_line() + "\n")
    assert [s.id for s in read_manifest(tmp_path / "ds")] == ["q0", "q1"]


def test_two_bad_fields_one_line(tmp_path: Path) -> None:
    """Two bad fields of one line: both named, joined by '; ' on one line; an unknown key
    lists the allowed keys."""
    path = manifest_with(tmp_path, good_line(v="fast", colour="red"))
    with pytest.raises(InputError) as err:
        read_manifest(tmp_path / "ds")
    message = str(err.value)
    assert "\n" not in message
    assert f"{path}:2: field 'v'" in message
    assert f"; {path}:2: field 'colour'" in message
    assert "allowed keys: id, episode, scenario" in message


def test_manifest_not_utf8(tmp_path: Path) -> None:
    """A manifest that is not UTF-8 text: one line naming it."""
    write(tmp_path / "ds", [sample(0)])
    path = tmp_path / "ds" / "manifest.jsonl"
    path.write_bytes(b"\xff\xfe{}\n")
    with pytest.raises(InputError, match=f"{path}: cannot read: .*utf-8"):
        read_manifest(tmp_path / "ds")


def good_line(**changes: Any) -> str:
    data = sample(1).model_dump(mode="json") | changes
    return json.dumps(data)


@pytest.mark.parametrize(
    ("line", "expected"),
    [
        ('{"id": "q1", ', "manifest.jsonl:2: not JSON"),
        ("[1, 2]", "manifest.jsonl:2: expected a JSON object, got list"),
        (good_line(v="fast"), "manifest.jsonl:2: field 'v'"),
        (good_line(t=float("nan")).replace("NaN", "1e999"), "manifest.jsonl:2: field 't'"),
        (good_line(colour="red"), "manifest.jsonl:2: field 'colour'"),
        (good_line(direction="up"), "manifest.jsonl:2: field 'direction': 'up' is not one"),
        (good_line(speed="fast"), "manifest.jsonl:2: field 'speed': 'fast' is not one"),
        (good_line(image="../x.png"), "manifest.jsonl:2: field 'image'"),
        (good_line(image="/tmp/x.png"), "manifest.jsonl:2: field 'image'"),
        (good_line(id="q0"), "manifest.jsonl:2: id 'q0' repeats line 1"),
    ],
)
def test_bad_manifest_line_names_the_line(tmp_path: Path, line: str, expected: str) -> None:
    """A bad line is one InputError naming the manifest, the line number and the field."""
    manifest_with(tmp_path, line)
    with pytest.raises(InputError) as err:
        read_manifest(tmp_path / "ds")
    assert expected in str(err.value)
    assert "\n" not in str(err.value)


def test_missing_field_named(tmp_path: Path) -> None:
    """A line without a required field names it."""
    data = sample(1).model_dump(mode="json")
    del data["prompt"]
    manifest_with(tmp_path, json.dumps(data))
    with pytest.raises(InputError, match=r"manifest.jsonl:2: field 'prompt': required"):
        read_manifest(tmp_path / "ds")


def test_blank_lines_skipped(tmp_path: Path) -> None:
    """Blank lines are no samples (and no error)."""
    manifest_with(tmp_path, good_line())
    assert [s.id for s in read_manifest(tmp_path / "ds")] == ["q0", "q1"]


def test_load_image_missing_corrupt_or_not_rgb(tmp_path: Path) -> None:
    """A missing, corrupt or non-RGB frame: one line naming the image file."""
    write(tmp_path / "ds", [sample(0)])
    s = read_manifest(tmp_path / "ds")[0]
    path = tmp_path / "ds" / "images" / "q0.png"
    path.write_bytes(b"\x89PNG\r\n\x1a\n not really")
    with pytest.raises(InputError) as err:
        load_image(tmp_path / "ds", s)
    assert str(path) in str(err.value) and "cannot read" in str(err.value)
    iio.imwrite(path, np.zeros((4, 5), np.uint8), extension=".png")  # grey
    with pytest.raises(InputError, match=r"expected an HxWx3 uint8 RGB image, got shape \(4, 5\)"):
        load_image(tmp_path / "ds", s)
    path.unlink()
    with pytest.raises(InputError, match=f"{path}: image of sample 'q0' is missing"):
        load_image(tmp_path / "ds", s)


def test_scene_json_round_trip() -> None:
    """scene_to_json / scene_from_json give back the same SceneDescription (JSON floats
    round-trip exactly), through a real json.dumps/loads."""
    scene = SceneDescription(
        people=(PersonState(1.5, -0.25, 0.1, 0.3, 0.25, gesturing=True, person_id=3),),
        doors=(DoorState(2.0, 0.5, 0.9, 0.0, 1.0),),
    )
    data = json.loads(json.dumps(scene_to_json(scene)))
    assert scene_from_json(data) == scene
    assert scene_to_json(None) is None and scene_from_json(None) is None
    with pytest.raises(InputError, match="where: not a scene description"):
        scene_from_json({"people": [{"x": 1.0}]}, "where")
    with pytest.raises(InputError, match=r"^scene: not a scene description"):
        scene_from_json({"doors": [{"x": 1.0}]})
    # a missing list is an empty one
    assert scene_from_json({"doors": []}) == SceneDescription()
    assert scene_from_json({"people": []}) == SceneDescription()


# -- an advisor query log -> a dataset -------------------------------------------------------


def log_record(t: float, answer: str | None, image_file: str | None, **extra: Any) -> str:
    record = {
        "t": t,
        "t_done": t + 0.5,
        "backend": "openai:gpt-4o",
        "prompt": f"Ego state:\n- heading direction: straight\n- linear velocity: {t / 10:.2f}",
        "image_sha256": None,
        "image_file": image_file,
        "answer": answer,
        "behavior": None,
        "latency_s": 0.5,
        "error": None if answer is not None else "timeout",
        "message": None,
    } | extra
    return json.dumps(record)


def test_query_log_to_dataset(tmp_path: Path) -> None:
    """Records with an answer and a frame become samples in start-time order; a failure
    (no answer) and a record without a frame are counted, not kept; an answer that does not
    parse is an unlabelled sample. v comes from the prompt (t / 10 here), w is 0."""
    images = tmp_path / "q.images"
    images.mkdir()
    for name, seed in (("a", 1), ("b", 2), ("c", 3)):
        iio.imwrite(images / f"{name}.png", frame(seed), extension=".png")
    lines = [
        log_record(3.0, "Move left with slow down", "q.images/a.png"),
        log_record(1.0, "Move straight with stop", "q.images/b.png"),
        log_record(2.0, None, "q.images/c.png"),
        log_record(4.0, "I am not sure", "q.images/c.png"),
        log_record(5.0, "Move right with constant", None),
    ]
    (tmp_path / "q.jsonl").write_text("\n".join(lines) + "\n")
    data = collect_query_log(tmp_path / "q.jsonl", tmp_path / "ds")
    samples = read_manifest(tmp_path / "ds")
    # sorted by t: 1.0 (index 0), 2.0 (failed), 3.0 (index 2), 4.0 (index 3), 5.0 (no frame)
    assert [s.id for s in samples] == ["q-q0000", "q-q0002", "q-q0003"]
    assert [s.t for s in samples] == [1.0, 3.0, 4.0]
    assert [(s.direction, s.speed) for s in samples] == [
        ("straight", "stop"),
        ("left", "slow down"),
        (None, None),
    ]
    assert [s.v for s in samples] == [0.1, 0.3, 0.4]
    assert {s.w for s in samples} == {0.0}
    assert {s.scenario for s in samples} == {"log:q"} and {s.episode for s in samples} == {"q"}
    assert {s.teacher for s in samples} == {"openai:gpt-4o"} and samples[0].seed is None
    for s, seed in zip(samples, (2, 1, 3), strict=True):
        np.testing.assert_array_equal(load_image(tmp_path / "ds", s), frame(seed))
    assert (data["queries"], data["no_answer"], data["no_image"]) == (5, 1, 1)
    assert data["counts"]["labelled"] == 2


@pytest.mark.parametrize(
    ("line", "expected"),
    [
        ("{not json", "q.jsonl:2: not JSON"),
        ('"text"', "q.jsonl:2: expected a JSON object"),
        ('{"t": 1.0}', "q.jsonl:2: field 'prompt' is missing"),
        ('{"t": "soon", "prompt": "p"}', "q.jsonl:2: field 't' must be a finite number"),
        ('{"t": 1.0, "prompt": 3}', "q.jsonl:2: field 'prompt' must be a string"),
    ],
)
def test_query_log_bad_line(tmp_path: Path, line: str, expected: str) -> None:
    """A bad log line: one InputError naming the log and the line; nothing is written."""
    (tmp_path / "q.jsonl").write_text(log_record(1.0, "Move left with stop", None) + "\n" + line)
    with pytest.raises(InputError, match=expected):
        collect_query_log(tmp_path / "q.jsonl", tmp_path / "ds")
    assert not (tmp_path / "ds").exists()


def test_query_log_missing_or_corrupt_frame(tmp_path: Path) -> None:
    """A missing log, or a logged frame that cannot be read: one line naming the file; no
    dataset folder is left."""
    with pytest.raises(InputError, match=r"query log .*nope\.jsonl does not exist"):
        collect_query_log(tmp_path / "nope.jsonl", tmp_path / "ds")
    (tmp_path / "q.images").mkdir()
    (tmp_path / "q.images" / "a.png").write_bytes(b"junk")
    (tmp_path / "q.jsonl").write_text(log_record(1.0, "Move left with stop", "q.images/a.png"))
    with pytest.raises(InputError, match=r"q.images/a.png \(frame of .*q.jsonl:1\)"):
        collect_query_log(tmp_path / "q.jsonl", tmp_path / "ds")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["q.images", "q.jsonl"]


# -- evaluate: agreement of a VLM spec with the teacher ------------------------------------


def test_evaluate_counts_by_hand(tmp_path: Path) -> None:
    """A `replay:` log answers each labelled sample as chosen here; the rates are counted by
    hand. q0 both right, q1 direction only, q2 speed only, q3 unparseable, q4 not in the log
    (a replay miss: failed), q5 unlabelled (skipped): n = 5, both 1/5, direction 2/5 (q0,
    q1), speed 2/5 (q0, q2)."""
    from vlm_social_nav.distill.evaluate import evaluate
    from vlm_social_nav.vlm.replay import image_sha256, query_key

    teacher = [
        ("left", "stop"),
        ("right", "constant"),
        ("straight", "speed up"),
        ("left", "stop"),
        ("straight", "constant"),
        (None, None),
    ]
    samples = [sample(i, d, s) for i, (d, s) in enumerate(teacher)]
    write(tmp_path / "ds", samples)
    replies = {
        0: "Move left with stop",
        1: "Move right with slow down",
        2: "Move left with speed up",
        3: "no idea",
        5: "Move left with stop",
    }
    log = tmp_path / "replay.jsonl"
    records = [
        {"key": query_key(samples[i].prompt, image_sha256(frame(i))), "answer": text}
        for i, text in replies.items()
    ]
    log.write_text("".join(json.dumps(r) + "\n" for r in records))
    report = evaluate(tmp_path / "ds", f"replay:{log}")
    assert (report["n"], report["skipped"], report["unparsed"], report["failed"]) == (5, 1, 1, 1)
    assert (report["agreement"], report["direction"], report["speed"]) == (0.2, 0.4, 0.4)
    assert report["teacher"] == "oracle" and report["vlm"] == f"replay:{log}"
    per = report["per_class"]
    # direction: left q0 yes q3 no; right q1 yes; straight q2 no q4 no
    assert per["direction"] == {
        "left": {"n": 2, "agreement": 0.5},
        "straight": {"n": 2, "agreement": 0.0},
        "right": {"n": 1, "agreement": 1.0},
    }
    # speed: stop q0 yes q3 no; constant q1 no q4 no; speed up q2 yes; slow down none
    assert per["speed"] == {
        "slow down": {"n": 0, "agreement": None},
        "speed up": {"n": 1, "agreement": 1.0},
        "constant": {"n": 2, "agreement": 0.0},
        "stop": {"n": 2, "agreement": 0.5},
    }
    assert per["pair"] == {
        "left|stop": {"n": 2, "agreement": 0.5},
        "right|constant": {"n": 1, "agreement": 0.0},
        "straight|constant": {"n": 1, "agreement": 0.0},
        "straight|speed up": {"n": 1, "agreement": 0.0},
    }


def test_evaluate_empty_and_bad_input(tmp_path: Path) -> None:
    """No labelled sample: n 0 and rates None; a corrupt frame is the one-line InputError
    naming it; a bad spec is a ValueError."""
    from vlm_social_nav.distill.evaluate import evaluate

    write(tmp_path / "ds", [sample(0, None, None)])
    report = evaluate(tmp_path / "ds", "oracle")
    assert (report["n"], report["skipped"], report["agreement"]) == (0, 1, None)
    write(tmp_path / "ds2", [sample(0)])
    (tmp_path / "ds2" / "images" / "q0.png").write_bytes(b"junk")
    with pytest.raises(InputError, match=r"q0\.png: cannot read"):
        evaluate(tmp_path / "ds2", "oracle")
    with pytest.raises(ValueError, match="unknown VLM spec 'nonsense:x'"):
        evaluate(tmp_path / "ds", "nonsense:x")


class Probe:
    """A backend that answers from a table (prompt -> answer) and keeps every request."""

    name = "probe"

    def __init__(self, answers: dict[str, str], requests: list[Any]) -> None:
        self.answers, self.requests = answers, requests

    def query(self, request: Any) -> Any:
        from vlm_social_nav.vlm.base import VLMError, VLMReply

        self.requests.append(request)
        if request.prompt not in self.answers:
            raise VLMError("no answer")
        return VLMReply(text=self.answers[request.prompt], latency_s=0.0)


@pytest.mark.parametrize("deterministic", [True, False])
def test_evaluate_requests_backends_and_progress(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, deterministic: bool
) -> None:
    """What the backend is asked: per labelled sample in manifest order, its prompt, its
    frame, its scene (as a SceneDescription), simulated=True. A deterministic backend is
    built once per episode (episodes a, b: 2 builds), another once; the rules of the
    collect's policy (dataset.json: prompt rules left-hand) go to a backend with a `rules`
    option (the oracle's). Two failures and two unparseable answers are counted as such;
    progress is called after each sample."""
    import vlm_social_nav.vlm.base as base
    from vlm_social_nav.distill.evaluate import evaluate

    scene = SceneDescription(people=(PersonState(2.0, 0.5, -1.0, 0.0, 0.25),))
    samples = [
        sample(0).model_copy(update={"episode": "a", "scene": scene_to_json(scene)}),
        sample(1).model_copy(update={"episode": "a", "tracks": TRACKS}),
        sample(2, None, None).model_copy(update={"episode": "a"}),
        sample(3).model_copy(update={"episode": "b"}),
        sample(4).model_copy(update={"episode": "b"}),
        sample(5).model_copy(update={"episode": "b"}),
    ]
    with DatasetWriter(tmp_path / "ds") as writer:
        for s in samples:
            writer.add(s, frame(int(s.id[1:])))
        writer.commit({"config": {"policy_options": {"prompt": {"rules": "left-hand"}}}})
    requests: list[Any] = []
    builds: list[dict[str, Any]] = []
    answers = {
        samples[0].prompt: "Move left with stop",
        samples[3].prompt: "hmm",
        samples[4].prompt: "what?",
    }  # fmt: skip  (q1 and q5 fail)

    def make(spec: str, **options: Any) -> Probe:
        assert spec == "oracle"
        builds.append(options)
        return Probe(answers, requests)

    monkeypatch.setattr(base, "make_backend", make)
    monkeypatch.setattr(base, "is_deterministic", lambda spec: deterministic)
    calls: list[tuple[int, int]] = []
    report = evaluate(tmp_path / "ds", "oracle", progress=lambda i, n: calls.append((i, n)))
    assert builds == [{"rules": "left-hand"}] * (2 if deterministic else 1)
    assert [r.prompt for r in requests] == [samples[i].prompt for i in (0, 1, 3, 4, 5)]
    assert requests[0].scene == scene and requests[1].scene is None
    # the tracks as people seen from a robot at the origin: the student gets them back exactly
    from vlm_social_nav.distill.features import robot_frame_tracks

    assert requests[0].people is None
    np.testing.assert_array_equal(
        robot_frame_tracks(requests[1].people, requests[1].state), np.array(TRACKS)
    )
    assert (requests[1].state.v, requests[1].state.w) == (0.3, -0.1)
    assert all(r.simulated for r in requests)
    for r, i in zip(requests, (0, 1, 3, 4, 5), strict=True):
        np.testing.assert_array_equal(r.image, frame(i))
    assert calls == [(1, 5), (2, 5), (3, 5), (4, 5), (5, 5)]
    assert (report["n"], report["failed"], report["unparsed"], report["skipped"]) == (5, 2, 2, 1)
    assert report["agreement"] == 0.2 and report["dataset"] == str(tmp_path / "ds")


def test_evaluate_rules_only_where_known(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """No `rules` for a backend without that option (replay), nor when dataset.json has no
    collect config or is not JSON; the advisor's prompt rules count too (advisor.prompt)."""
    import vlm_social_nav.vlm.base as base
    from vlm_social_nav.distill.evaluate import evaluate

    builds: list[tuple[str, dict[str, Any]]] = []

    def make(spec: str, **options: Any) -> Probe:
        builds.append((spec, options))
        return Probe({}, [])

    monkeypatch.setattr(base, "make_backend", make)
    advisor = {"config": {"policy_options": {"advisor": {"prompt": {"rules": "left-hand"}}}}}
    for name, summary in (("adv", advisor), ("none", {"teacher": "x"})):
        with DatasetWriter(tmp_path / name) as writer:
            writer.add(sample(0), frame(0))
            writer.commit(summary)
    evaluate(tmp_path / "adv", "oracle")
    evaluate(tmp_path / "adv", "replay:whatever.jsonl")
    evaluate(tmp_path / "none", "oracle")
    (tmp_path / "none" / "dataset.json").write_text("{not json")
    evaluate(tmp_path / "none", "oracle")
    (tmp_path / "none" / "dataset.json").unlink()
    evaluate(tmp_path / "none", "oracle")
    assert builds == [
        ("oracle", {"rules": "left-hand"}),
        ("replay:whatever.jsonl", {}),
        ("oracle", {}),
        ("oracle", {}),
        ("oracle", {}),
    ]


def test_evaluate_teachers_and_bad_scene(tmp_path: Path) -> None:
    """The report's teacher: the one name, a sorted list of several; a sample whose scene is
    not a scene description: one line naming the manifest and the sample."""
    from vlm_social_nav.distill.evaluate import evaluate

    two = [sample(0).model_copy(update={"teacher": "zeta"}), sample(1, None, None)]
    write(tmp_path / "ds", two)
    (tmp_path / "empty.jsonl").write_text("")
    report = evaluate(tmp_path / "ds", f"replay:{tmp_path / 'empty.jsonl'}")
    assert report["teacher"] == ["oracle", "zeta"] and report["failed"] == 1
    write(tmp_path / "bad", [sample(0).model_copy(update={"scene": {"people": [{"x": 1}]}})])
    with pytest.raises(InputError, match=r"manifest\.jsonl: sample 'q0': not a scene"):
        evaluate(tmp_path / "bad", "oracle")


def test_forced_commit_survives_an_undeletable_old_dataset(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With force, the new dataset is in place even when the old one (moved aside) cannot be
    deleted: removing it is cleanup, not part of the write."""
    import os

    out = tmp_path / "ds"
    write(out, [sample(0)])
    with DatasetWriter(out, force=True) as writer:
        writer.add(sample(1), frame(1))

        def refuse(*args: Any, **kwargs: Any) -> None:
            raise PermissionError("read-only")

        monkeypatch.setattr(os, "unlink", refuse)
        data = writer.commit({})
    monkeypatch.undo()
    assert data["counts"]["samples"] == 1
    assert [s.id for s in read_manifest(out)] == ["q1"]
