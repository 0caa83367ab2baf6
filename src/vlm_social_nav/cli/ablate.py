"""`vsn ablate`: one bench per value of one parameter, and one table (eval/ablate.py)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from vlm_social_nav.cli.app import app, check_out_dir, fail
from vlm_social_nav.cli.eval import (
    PolicyConfigOption,
    SetOption,
    WorldConfigOption,
    _check_names,
    _Progress,
    _split,
    settings,
)


def parse_values(text: str) -> tuple[Any, ...]:
    """`0,0.5,1,2` -> (0, 0.5, 1, 2): each comma-separated item read as a YAML scalar."""
    import yaml

    items = _split(text, "--values")
    try:
        return tuple(yaml.safe_load(item) for item in items)
    except yaml.YAMLError:
        fail(f"--values={text!r}: expected comma-separated values, e.g. 0,0.5,1,2")


@app.command("ablate")
def ablate_command(
    param: Annotated[
        str,
        typer.Option(
            "--param",
            help="the dotted --set key varied, e.g. vlm_social_nav.planner.gamma or "
            "vlm_social_nav.advisor.half_life_s",
        ),
    ],
    values: Annotated[str, typer.Option("--values", help="comma-separated values, e.g. 0,0.5,1,2")],
    out: Annotated[Path, typer.Option("--out", help="output directory (created if missing)")],
    scenarios: Annotated[
        str, typer.Option("--scenarios", help="comma-separated scenario names or YAML paths")
    ] = "frontal_approach,frontal_gesture,intersection,narrow_doorway",
    policies: Annotated[
        str | None,
        typer.Option(
            "--policies",
            help="comma-separated policies; default: the policy PARAM names "
            "(dwa,bc,vlm_social_nav for a world.* PARAM)",
        ),
    ] = None,
    runs: Annotated[int, typer.Option("--runs", min=1, help="seeds 0..runs-1 per cell")] = 21,
    vlm: Annotated[str, typer.Option("--vlm", help="VLM spec for vlm_social_nav")] = "oracle",
    jobs: Annotated[int, typer.Option("--jobs", min=0, help="processes; 0 = CPU cores")] = 0,
    policy_config: PolicyConfigOption = None,
    world_config: WorldConfigOption = None,
    assignments: SetOption = None,
) -> None:
    """Run one bench per value of PARAM (OUT/<name>=<value>/, each a `vsn bench` folder) and
    write OUT/ablation.json and OUT/ablation.md: a row per value, each scenario's success /
    collision % and mean minimum clearance, and all scenarios pooled."""
    from vlm_social_nav.eval.ablate import AblationConfig, run_ablation
    from vlm_social_nav.eval.overrides import WORLD
    from vlm_social_nav.eval.suite import POLICIES, BenchConfig

    check_out_dir(out)
    head = param.split(".", 1)[0]
    if policies is not None:
        pol = _split(policies, "--policies")
    else:
        pol = POLICIES if head == WORLD else (head,)
    sc = _split(scenarios, "--scenarios")
    _check_names(sc, pol)
    options, world = settings(pol, policy_config, world_config, assignments)
    bench = BenchConfig(
        scenarios=sc,
        policies=pol,
        runs=runs,
        vlm=vlm,
        jobs=jobs,
        video=False,
        policy_options=options,
        world_config=world,
    )
    config = AblationConfig(param=param, values=parse_values(values), bench=bench)
    total = len(config.values) * len(sc) * len(pol) * runs
    count = 0

    def one_more(value: Any, done: int, of: int, result: dict[str, Any]) -> None:
        nonlocal count
        count += 1
        progress(count, total, result)

    try:
        with _Progress("ablate") as progress:
            run_ablation(config, out, one_more)
    except ValueError as exc:
        fail(exc)
    typer.echo((out / "ablation.md").read_text())
    typer.echo(f"wrote {out}/ablation.json, ablation.md and one bench folder per value")
