"""The sweep's latency distributions and reflexes axis: spec parsing (good and bad), seeded
draws, the faulty spec, the task list, the CLI's one-line errors, the plot."""

from __future__ import annotations

import math
from pathlib import Path
from statistics import NormalDist
from typing import Any

import numpy as np
import pytest

from vlm_social_nav.eval import sweep
from vlm_social_nav.eval.sweep import SweepConfig, canonical_latency, faulty_spec, make_tasks
from vlm_social_nav.vlm.base import VLMReply, VLMRequest, make_backend
from vlm_social_nav.vlm.faults import FaultConfig, FaultyVLM, parse_latency

SIM = VLMRequest(prompt="p", simulated=True)


class Fixed:
    name = "fixed"

    def query(self, request: VLMRequest) -> VLMReply:
        return VLMReply(text="Move right with slow down", latency_s=0.0)


@pytest.mark.parametrize(
    ("spec", "fields"),
    [
        ("3", {"latency_s": 3.0}),
        (2.5, {"latency_s": 2.5}),
        (
            "lognormal:2.5:0.4",
            {"latency_distribution": "lognormal", "latency_s": 2.5, "latency_sigma": 0.4},
        ),
        (
            " uniform:1:4 ",
            {"latency_distribution": "uniform", "latency_s": 1.0, "latency_high_s": 4.0},
        ),
        (
            "uniform:2:2",
            {"latency_distribution": "uniform", "latency_s": 2.0, "latency_high_s": 2.0},
        ),
    ],
)
def test_good_specs_parse(spec: Any, fields: dict[str, Any]) -> None:
    assert parse_latency(spec) == fields


def test_canonical_form_keeps_numbers_as_numbers() -> None:
    assert canonical_latency("3.0") == 3.0 and canonical_latency(0) == 0.0
    assert canonical_latency("lognormal:2.50:0.40") == "lognormal:2.5:0.4"
    config = SweepConfig(latencies=("1", "uniform:1.0:4"))
    assert config.latencies == (1.0, "uniform:1:4")


@pytest.mark.parametrize(
    "spec",
    [
        "abc",
        "lognormal:2.5",  # too few
        "lognormal:2.5:0.4:1",  # too many
        "gamma:2:1",  # unknown kind
        "uniform:4:1",  # HI < LO
        "lognormal:2:9",  # sigma beyond 3
        "-1",
        "3601",
        "nan",
        "lognormal:inf:0.4",
        "uniform:a:b",
        "",
    ],
)
def test_bad_specs_are_one_line_naming_value_and_forms(spec: str) -> None:
    with pytest.raises(ValueError) as info:
        parse_latency(spec)
    text = str(info.value)
    assert "\n" not in text and repr(spec) in text
    assert "lognormal:MEDIAN_S:SIGMA" in text and "uniform:LO_S:HI_S" in text


def test_draws_by_hand() -> None:
    log = FaultConfig(latency_distribution="lognormal", latency_s=2.5, latency_sigma=0.4)
    assert log.draw_latency(0.5) == pytest.approx(2.5)  # the median
    # the draw whose normal quantile is 1: 2.5 e^0.4 = 3.72956 s
    assert log.draw_latency(NormalDist().cdf(1.0)) == pytest.approx(2.5 * math.exp(0.4))
    assert log.draw_latency(0.0) > 0.0  # the tail is cut, never 0 or inf
    uni = FaultConfig(latency_distribution="uniform", latency_s=1.0, latency_high_s=4.0)
    assert uni.draw_latency(0.25) == pytest.approx(1.75)
    with pytest.raises(ValueError, match="latency_high_s"):
        FaultConfig(latency_distribution="uniform", latency_s=3.0, latency_high_s=1.0)
    with pytest.raises(ValueError, match="jitter"):
        FaultConfig(latency_distribution="lognormal", latency_s=3.0, latency_jitter_s=1.0)


def _latencies(seed: int, n: int = 2000, **faults: Any) -> list[float]:
    vlm = FaultyVLM(Fixed(), seed=seed, **faults)
    return [vlm.query(SIM).latency_s for _ in range(n)]


def test_drawn_latencies_are_seeded_and_follow_the_distribution() -> None:
    log = {"latency_distribution": "lognormal", "latency_s": 2.5, "latency_sigma": 0.4}
    first = _latencies(3, **log)
    assert first == _latencies(3, **log)  # same seed: the same draws
    assert first != _latencies(4, **log)
    logs = np.log(first)
    # 2000 draws: the sample median of ln is within ~0.011 (1 sigma) of ln 2.5, the std of
    # ln within ~0.0063 of 0.4; 5 sigma bounds
    assert np.median(logs) == pytest.approx(math.log(2.5), abs=0.06)
    assert np.std(logs) == pytest.approx(0.4, abs=0.035)
    uni = _latencies(3, latency_distribution="uniform", latency_s=1.0, latency_high_s=4.0)
    assert min(uni) >= 1.0 and max(uni) < 4.0
    assert np.mean(uni) == pytest.approx(2.5, abs=0.1)  # sd of the mean 0.019


def test_a_distribution_changes_no_other_fault() -> None:
    def texts(**faults: Any) -> list[str]:
        vlm = FaultyVLM(Fixed(), seed=9, wrong_rate=0.3, **faults)
        return [vlm.query(SIM).text for _ in range(300)]

    fixed = texts(latency_s=3.0)
    assert fixed == texts(latency_distribution="lognormal", latency_s=2.5, latency_sigma=0.4)
    assert len(set(fixed)) > 1  # wrong answers were drawn


def test_faulty_spec_carries_the_distribution() -> None:
    spec = faulty_spec("oracle", "lognormal:2.5:0.4", 0.1, 7, "wrong_rate")
    assert spec == (
        "faulty:oracle?latency_s=2.5&latency_distribution=lognormal&latency_sigma=0.4"
        "&wrong_rate=0.1&seed=7"
    )
    config = make_backend(spec).config
    assert (config.latency_distribution, config.latency_s, config.latency_sigma) == (
        "lognormal",
        2.5,
        0.4,
    )
    assert faulty_spec("oracle", 3.0, 0.0, 1, "wrong_rate") == (
        "faulty:oracle?latency_s=3&wrong_rate=0&seed=1"
    )


def test_the_reflexes_axis_sets_the_option_per_task(tmp_path: Path) -> None:
    config = SweepConfig(
        scenarios=("frontal_gesture",),
        latencies=(3.0, "lognormal:2.5:0.4"),
        wrong_rates=(0.1,),
        reflexes=(True, False),
        runs=2,
    )
    tasks = make_tasks(config, tmp_path)
    assert len(tasks) == 2 * 2 * 2
    cells = [(t["latency"], t["latency_s"], t["reflexes"], t["options"]["reflexes"]) for t in tasks]
    assert cells == [
        ("3", 3.0, "on", True),
        ("3", 3.0, "on", True),
        ("3", 3.0, "off", False),
        ("3", 3.0, "off", False),
        ("lognormal:2.5:0.4", 2.5, "on", True),
        ("lognormal:2.5:0.4", 2.5, "on", True),
        ("lognormal:2.5:0.4", 2.5, "off", False),
        ("lognormal:2.5:0.4", 2.5, "off", False),
    ]
    assert tasks[2]["key"] == (
        "latency_3__wrong_0.1__reflexes_off__frontal_gesture__vlm_social_nav__0"
    )
    assert tasks[5]["key"] == (
        "latency_lognormal-2.5-0.4__wrong_0.1__reflexes_on__frontal_gesture__vlm_social_nav__1"
    )
    assert "latency_distribution=lognormal" in tasks[5]["options"]["vlm"]
    # no axis: no option, the keys of before
    (plain,) = make_tasks(SweepConfig(scenarios=("frontal_gesture",), latencies=(2.0,),
                                      wrong_rates=(0.0,), runs=1), tmp_path)  # fmt: skip
    assert "reflexes" not in plain["options"] and plain["reflexes"] == "default"
    assert plain["key"] == "latency_2__wrong_0__frontal_gesture__vlm_social_nav__0"


def _cli(args: list[str]) -> Any:
    from typer.testing import CliRunner

    from vlm_social_nav.cli import app

    return CliRunner().invoke(app, args)


@pytest.mark.parametrize(
    ("option", "value", "named"),
    [
        ("--latencies", "3,lognormal:2.5", "'lognormal:2.5'"),
        ("--latencies", "0,weibull:1:2", "'weibull:1:2'"),
        ("--reflexes", "maybe", "on, off or on,off"),
        ("--reflexes", "on,on", "on, off or on,off"),
        ("--latencies", "3,3.0", "names a value twice"),
    ],
)
def test_cli_bad_axis_is_one_line_exit_2(
    tmp_path: Path, option: str, value: str, named: str
) -> None:
    result = _cli(["sweep", "--out", str(tmp_path / "o"), "--scenarios", "frontal_gesture",
                   option, value])  # fmt: skip
    assert result.exit_code == 2
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and option in lines[0] and named in lines[0]
    assert not (tmp_path / "o" / "episodes").exists()


def _result() -> dict[str, Any]:
    """1 scenario, latencies 0 and lognormal:2.5:0.4, reflexes on (success 100, 100) and off
    (100, 50), 2 episodes per cell."""
    cells = []
    for lat, median in (("0", 0.0), ("lognormal:2.5:0.4", 2.5)):
        for reflexes in ("on", "off"):
            success = 50.0 if (lat, reflexes) == ("lognormal:2.5:0.4", "off") else 100.0
            for sc in ("all", "a"):
                cells.append(
                    {
                        "latency": lat,
                        "latency_s": median,
                        "wrong_rate": 0.0,
                        "reflexes": reflexes,
                        "scenario": sc,
                        "n": 2,
                        "success_rate": success,
                        "collision_rate": 0.0,
                    }
                )
    return {
        "cells": cells,
        "wrong_answer_kind": "wrong_rate",
        "inner": "oracle",
        "runs": 2,
        "latencies": [0.0, "lognormal:2.5:0.4"],
        "wrong_rates": [0.0],
        "reflexes": ["on", "off"],
        "scenarios": ["a"],
    }


def test_the_plot_has_a_line_style_per_reflexes_setting(tmp_path: Path) -> None:
    import matplotlib.pyplot as plt

    fig = sweep.sweep_figure(_result())
    ax = fig.get_axes()[0]
    lines = {ln.get_gid(): ln for ln in ax.get_lines() if ln.get_gid()}
    on, off = lines["success_rate:0:reflexes_on"], lines["success_rate:0:reflexes_off"]
    assert on.get_linestyle() == "-" and off.get_linestyle() == "--"
    assert list(on.get_ydata()) == [100.0, 100.0] and list(off.get_ydata()) == [100.0, 50.0]
    bottom = fig.get_axes()[1]  # the collision row carries the shared x labels
    assert [t.get_text() for t in bottom.get_xticklabels()] == ["0", "lognormal:2.5:0.4"]
    assert list(bottom.get_xticks()) == [0.0, 2.5]  # a distribution at its median
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["wrong answers: 0%, reflexes on", "wrong answers: 0%, reflexes off"]
    plt.close(fig)
    sweep.plot_sweep(_result(), tmp_path / "sweep.png")
    assert (tmp_path / "sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    markdown = sweep.sweep_markdown(_result())
    assert "| lognormal:2.5:0.4 | 0 | off | a | 2 | 50.0 | 0.0 |" in markdown


def test_a_sweep_with_a_distribution_reruns_byte_identical(tmp_path: Path) -> None:
    config = SweepConfig(
        scenarios=("frontal_gesture",), latencies=("lognormal:2.5:0.4",), wrong_rates=(0.1,),
        runs=1, jobs=1,
    )  # fmt: skip
    sweep.run_sweep(config, tmp_path / "a")
    sweep.run_sweep(config, tmp_path / "b")
    for name in ("sweep.json", "sweep.csv"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    header, row = (tmp_path / "a" / "sweep.csv").read_text().splitlines()[:2]
    columns = dict(zip(header.split(","), row.split(","), strict=True))
    assert columns["latency"] == "lognormal:2.5:0.4" and float(columns["latency_s"]) == 2.5
    assert columns["reflexes"] == "default"
