"""The typer application shared by the command modules, and small helpers for clean errors.

Errors follow `vlm_social_nav.errors` (docs/errors.md): `CommandGroup` catches whatever a
command raises, and a bad option value (click's usage errors), and prints one line; `fail()`
is the same for a message a command writes itself.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, Any, NoReturn

import typer
from rich.console import Console
from rich.markup import escape
from typer import _click
from typer.core import TyperGroup

from vlm_social_nav import errors
from vlm_social_nav.secrets import redact


class CommandGroup(TyperGroup):
    """The `vsn` group: an exception from a command (or from parsing its options) is reported
    by `errors.report` (one line, exit 2 for bad input, 1 for a bug, 130 for Ctrl-C), never as
    a traceback or a multi-line usage box. `--help`, a command group without its subcommand
    (its help) and typer.Exit pass through."""

    def make_context(self, *args: Any, **kwargs: Any) -> _click.Context:
        try:
            return super().make_context(*args, **kwargs)
        except _PASS_THROUGH:
            raise
        except _click.exceptions.ClickException as exc:
            _usage_error(exc)

    def invoke(self, ctx: _click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except _PASS_THROUGH:
            raise
        except _click.exceptions.ClickException as exc:
            _usage_error(exc)
        except BaseException as exc:
            raise typer.Exit(errors.report(exc, "vsn")) from None


_PASS_THROUGH = (
    SystemExit,
    typer.Exit,
    typer.Abort,
    _click.exceptions.NoArgsIsHelpError,
    BrokenPipeError,
)


def _usage_error(exc: _click.exceptions.ClickException) -> NoReturn:
    """A bad option or command (click's message): one line and exit 2."""
    ctx = getattr(exc, "ctx", None)
    command = ctx.command_path if ctx is not None else "vsn"
    errors.print_line(f"error: {exc.format_message()} (see `{command} --help`)")
    raise typer.Exit(errors.EXIT_USAGE) from None


app = typer.Typer(
    name="vsn",
    cls=CommandGroup,
    help="vlm-social-nav: socially aware navigation with a VLM's advice inside a DWA planner.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
err_console = Console(stderr=True, emoji=False)  # "openai:m: ..." must not become an emoji


one_line = errors.one_line


def fail(message: str | BaseException, code: int = errors.EXIT_USAGE) -> NoReturn:
    """Print a one-line error (no traceback, secrets redacted) and exit non-zero; in debug
    mode an exception's traceback first."""
    if isinstance(message, BaseException) and errors.debug_enabled():
        errors.print_traceback(message)
    text = escape(errors.clip(redact(one_line(message))))
    err_console.print(f"[bold red]error:[/] {text}", highlight=False, soft_wrap=True)
    raise typer.Exit(code)


def check_out_dir(path: Path, option: str = "--out") -> None:
    """`option` names a directory that is there or can be made: not an existing file, not
    below one, and writable. One line and exit 2 otherwise, before anything runs (nothing is
    created here)."""
    if path.exists() and not path.is_dir():
        fail(f"{option} {str(path)!r} is a file, not a directory: give a directory")
    check_parent_writable(path, option)


def check_out_file(path: Path, option: str = "--out") -> None:
    """`option` names a file that can be written: not a directory, in a folder that is there
    or can be made, writable. One line and exit 2 otherwise."""
    if path.is_dir():
        fail(f"{option} {str(path)!r} is a directory: give a file path")
    check_parent_writable(path.parent, option, path)


def check_parent_writable(folder: Path, option: str, named: Path | None = None) -> None:
    """The nearest existing folder at or above `folder` is a writable directory (so `folder`
    can be made there); one line naming `option` and exit 2 otherwise."""
    given = str(named if named is not None else folder)
    parent = folder
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        fail(f"{option} {given!r}: {str(parent)!r} is a file, no directory can be made there")
    if not os.access(parent, os.W_OK | os.X_OK):
        fail(f"{option} {given!r}: {str(parent)!r} is not writable")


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
    debug: Annotated[
        bool,
        typer.Option(
            "--debug",
            help="on an error, print the full traceback (else one line; a bug's traceback goes "
            "to a file, docs/errors.md)",
        ),
    ] = False,
) -> None:
    """vlm-social-nav: socially aware navigation with a VLM's advice inside a DWA planner."""
    if debug:
        errors.set_debug()
