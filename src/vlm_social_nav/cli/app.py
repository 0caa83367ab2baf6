"""The typer application shared by the command modules, and small helpers for clean errors."""

from __future__ import annotations

from typing import Annotated, NoReturn

import typer
from rich.console import Console
from rich.markup import escape

app = typer.Typer(
    name="vsn",
    help="vlm-social-nav: socially aware navigation with a VLM's advice inside a DWA planner.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
err_console = Console(stderr=True, emoji=False)  # "openai:m: ..." must not become an emoji


def one_line(message: str | BaseException) -> str:
    """A message folded onto one line; pydantic's "For further information" links dropped."""
    lines = [line.strip() for line in str(message).splitlines()]
    return "; ".join(x for x in lines if x and not x.startswith("For further information"))


def fail(message: str | BaseException, code: int = 2) -> NoReturn:
    """Print a one-line error (no traceback) and exit non-zero."""
    text = escape(one_line(message))
    err_console.print(f"[bold red]error:[/] {text}", highlight=False, soft_wrap=True)
    raise typer.Exit(code)


def _print_version(value: bool) -> None:
    if value:
        from vlm_social_nav.provenance import version_text

        typer.echo(version_text())
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[
        bool,
        typer.Option(
            "--version",
            callback=_print_version,
            is_eager=True,
            help="print the version (and git commit), Python and platform, and exit",
        ),
    ] = False,
) -> None:
    """vlm-social-nav: socially aware navigation with a VLM's advice inside a DWA planner."""
