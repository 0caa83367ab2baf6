"""The packaged student (`make student`, issue 12): the file, how it was trained, and its
column in the default bench, the camera rendered only at the advisor's query moments."""

from __future__ import annotations

import inspect
import re
from pathlib import Path

import numpy as np

from vlm_social_nav.distill.weights import read_student
from vlm_social_nav.eval.runner import run_episode
from vlm_social_nav.eval.suite import POLICIES
from vlm_social_nav.sim.scenario import scenario_names
from vlm_social_nav.sim.world import World
from vlm_social_nav.social.answer import parse_answer
from vlm_social_nav.social.prompt import build_prompt
from vlm_social_nav.vlm import student as student_module
from vlm_social_nav.vlm.base import VLMRequest, make_backend

ROOT = Path(__file__).resolve().parents[1]


def test_the_packaged_student_is_small_and_was_trained_as_make_student_says():
    """Under 512 kB; trained with seed 0 on generated scenes only (two collects of
    `--random-scenes`), every packaged scenario in the two `--val-dir` collects and held out
    whole, so the report's held-out scenarios are scenes it never trained on; it reads the
    tracks (`StudentInputConfig.tracks`)."""
    path = student_module.DEFAULT_WEIGHTS
    assert path.is_file(), "run `make student`"
    assert path.stat().st_size < 512 * 1024
    config, _, meta = read_student(path)
    assert config.inputs.tracks > 0
    assert meta["val_scenarios"] == scenario_names()
    assert meta["config"]["seed"] == 0
    assert meta["dataset"].count(",") == 5  # r1-r4 (training), p1, p2 (validation)
    recipe = (ROOT / "Makefile").read_text()
    assert "--random-scenes 840..1119" in recipe and "--val-dir $(STUDENT_DATA)/p2" in recipe
    assert meta["val_held_out_scenarios"]["n"] > 0 and meta["val_held_out_seeds"]["n"] > 0
    # the counts add up: every held-out sample is in val, train and val are apart
    assert (
        meta["val_held_out_scenarios"]["n"] + meta["val_held_out_seeds"]["n"]
        == meta["samples"]["val"]
    )
    assert meta["samples"]["train"] + meta["samples"]["val"] == meta["samples"]["labelled"]


def test_plain_student_answers_in_the_papers_grammar_from_the_packaged_file():
    backend = make_backend("student")
    assert backend.name == "student"
    frame = np.random.default_rng(0).integers(0, 256, (240, 320, 3), dtype=np.uint8)
    reply = backend.query(VLMRequest(prompt=build_prompt(0.4, 0.0), image=frame, simulated=True))
    assert re.fullmatch(
        r"Move (left|straight|right) with (slow down|speed up|constant|stop)", reply.text
    )
    assert parse_answer(reply.text) is not None
    assert reply.latency_s == student_module.StudentConfig().latency_s


def test_the_default_bench_has_the_student_column_and_the_cli_the_same_default():
    from vlm_social_nav.cli.eval import bench_command

    assert POLICIES == ("dwa", "bc", "vlm_social_nav", "vlm_social_nav_student")
    default = inspect.signature(bench_command).parameters["policies"].default
    assert default == ",".join(POLICIES)


def counted_renders(monkeypatch) -> list[int]:
    """The ticks at which World renders the camera (what Observation.image() calls)."""
    renders: list[int] = []
    original = World._render_at

    def counted(self, tick):
        renders.append(tick)
        return original(self, tick)

    monkeypatch.setattr(World, "_render_at", counted)
    return renders


def queries_started(record) -> int:
    return sum(1 for step in record.steps if any(q.event == "query_started" for q in step.queries))


def test_the_student_renders_the_camera_only_when_the_advisor_asks(monkeypatch):
    """One frontal-approach episode: a frame per tick that started a query, none otherwise
    (the ground-truth detector needs no frame), and at least one query."""
    renders = counted_renders(monkeypatch)
    record = run_episode("frontal_approach", "vlm_social_nav_student", seed=0)
    asked = queries_started(record)
    assert asked >= 1
    assert len(renders) == asked
    assert renders == sorted(set(renders))  # one frame per query tick, never twice
    assert asked < len(record.steps) / 5


def test_the_oracle_asks_without_a_frame(monkeypatch):
    """The oracle reads the scene only (reads_image = False): its episode renders nothing."""
    renders = counted_renders(monkeypatch)
    record = run_episode("frontal_approach", "vlm_social_nav", seed=0)
    assert queries_started(record) >= 1
    assert renders == []
