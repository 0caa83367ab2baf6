"""`vsn plan-demo` and `vsn bench-planner`: the DWA planner's demo and benchmark."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Annotated, Any

import typer

from vlm_social_nav.cli.app import app, fail


def _write_atomic(path: Path, write: Any) -> None:
    """Write through a temp file in the same folder, then rename: never a half-written file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}-", suffix=path.suffix)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load_planner_config(path: Path) -> Any:
    """A DWAConfig from a YAML or JSON file of its fields; errors name the file and field."""
    import yaml
    from pydantic import ValidationError

    from vlm_social_nav.planner import DWAConfig

    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ValueError(f"{path}: cannot read ({exc.strerror})") from exc
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML/JSON ({exc})") from exc
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ValueError(f"{path}: must hold a mapping of DWAConfig fields")
    try:
        return DWAConfig(**data)
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(p) for p in first["loc"]) or "(top level)"
        allowed = ", ".join(sorted(DWAConfig.model_fields))
        raise ValueError(
            f"{path}: field {where}: {first['msg']} (DWAConfig fields: {allowed})"
        ) from exc


@app.command("plan-demo")
def plan_demo_command(
    out: Annotated[Path, typer.Option("--out", help="output folder (created)")],
    config: Annotated[
        Path | None,
        typer.Option("--config", help="YAML/JSON file of DWAConfig fields (default: defaults)"),
    ] = None,
    max_steps: Annotated[int, typer.Option("--max-steps", min=1, help="control periods")] = 600,
) -> None:
    """Planner demo: a robot crosses a small room with point obstacles to a goal.

    Writes OUT/plan_demo.png (the path and candidate fans at a few steps) and
    OUT/summary.json (reached, steps, median ms per plan); prints the summary.
    """
    from vlm_social_nav.planner import DWAConfig
    from vlm_social_nav.planner.demo import DemoConfig, draw_demo, run_demo, summary

    try:
        planner_config = load_planner_config(config) if config is not None else DWAConfig()
    except ValueError as exc:
        fail(str(exc))
    demo = DemoConfig(max_steps=max_steps)
    result, points = run_demo(demo, planner_config)
    radius = planner_config.limits.radius
    report = summary(result)
    report["png"] = str(out / "plan_demo.png")
    _write_atomic(out / "plan_demo.png", lambda p: draw_demo(result, points, demo.goal, radius, p))
    _write_atomic(
        out / "summary.json", lambda p: Path(p).write_text(json.dumps(report, indent=2) + "\n")
    )
    typer.echo(json.dumps(report))


@app.command("bench-planner")
def bench_planner_command(
    textbook: Annotated[
        Path | None,
        typer.Option(
            "--textbook",
            help="local copy of PythonRobotics' dynamic_window_approach.py to time side by "
            "side (default: only our own loop rendition of it)",
        ),
    ] = None,
    runs: Annotated[int, typer.Option("--runs", min=1, help="demo-room runs for (a)")] = 3,
    states: Annotated[int, typer.Option("--states", min=1, help="textbook states for (b)")] = 30,
    repeats: Annotated[int, typer.Option("--repeats", min=1, help="repeats of ours in (b)")] = 20,
    out: Annotated[Path | None, typer.Option("--out", help="also write the JSON here")] = None,
) -> None:
    """Planner benchmark: time plan() and print one JSON object.

    (a) the default config against 360 lidar points; (b) the textbook problem of
    PythonRobotics' dynamic_window_approach.py against its pure-Python loop.
    """
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(name, "1")
    from vlm_social_nav.planner.bench import run_benchmark

    try:
        result = run_benchmark(
            textbook_path=str(textbook) if textbook is not None else None,
            runs=runs,
            textbook_states=states,
            repeats=repeats,
        )
    except ValueError as exc:
        fail(str(exc))
    text = json.dumps(result)
    if out is not None:
        _write_atomic(out, lambda p: Path(p).write_text(text + "\n"))
    typer.echo(text)
