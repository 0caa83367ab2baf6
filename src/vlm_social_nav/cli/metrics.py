"""`vsn metrics EPISODE.json`: the judged outcome of one episode and every metric of it."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Any

import typer

from vlm_social_nav.cli.app import app, fail


def episode_report(path: Path) -> dict[str, Any]:
    """{"verdict": {outcome, reason, step}, "metrics": the bench's episodes.csv row} of the
    episode.json at `path`, judged and measured with the bench's defaults (MetricsConfig()).
    ValueError, one line, for a file that is not an episode record."""
    from vlm_social_nav.eval.config import MetricsConfig
    from vlm_social_nav.eval.judge import judge
    from vlm_social_nav.eval.record import EpisodeRecord
    from vlm_social_nav.eval.suite import csv_columns, episode_row
    from vlm_social_nav.io import InputError

    try:
        record = EpisodeRecord.load(path)
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise ValueError(f"{path}: is a folder, expected an episode.json") from None
    except InputError:
        raise  # names the file and the field already
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON ({exc.msg}, line {exc.lineno})") from None
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise ValueError(f"{path}: not an episode record (vsn run's episode.json): {exc}") from None
    if not record.steps:
        raise ValueError(f"{path}: the episode has no steps")
    config = MetricsConfig()
    verdict = judge(record, config)
    row = episode_row(record, config)
    return {
        "verdict": {"outcome": verdict.outcome, "reason": verdict.reason, "step": verdict.step},
        "metrics": {k: _plain(row[k]) for k in csv_columns([row])},  # the CSV's column order
    }


def _plain(value: Any) -> Any:
    """NaN -> None (JSON has no NaN); numpy scalars -> Python."""
    if hasattr(value, "item"):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _text(value: Any) -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


@app.command("metrics")
def metrics_command(
    episode: Annotated[Path, typer.Argument(help="an episode.json written by `vsn run`")],
    as_json: Annotated[bool, typer.Option("--json", help="one JSON object, not a table")] = False,
) -> None:
    """The judged outcome of one episode with its reason (eval/judge.py) and every metric
    (eval/metrics.py), as the bench computes them for its episodes.csv row."""
    try:
        report = episode_report(episode)
    except ValueError as exc:
        fail(exc)
    if as_json:
        typer.echo(json.dumps(report, indent=1))  # in episodes.csv order
        return
    from rich.console import Console
    from rich.table import Table

    m = report["metrics"]
    table = Table(
        "metric",
        "value",
        title=f"{m['scenario']}  policy={m['policy']}  seed={m['seed']}",
        caption=f"judged: {report['verdict']['reason']}",
    )
    for name, value in m.items():
        table.add_row(name, _text(value))
    Console().print(table)
