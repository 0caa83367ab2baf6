"""One error policy for every entry point (`vsn`, `vsn-ros1`, `vsn-ros2`); docs/errors.md.

- An expected failure, one the user can fix (`is_expected`: bad input, `InputError` and every
  other ValueError, pydantic's ValidationError; a missing, unreadable or misplaced file, every
  OSError; a VLM server that fails, `VLMError`; a missing optional package, ImportError; no
  ROS master, `ExpectedError`; no OpenGL, `gl.RenderingUnavailable`), prints ONE line on
  stderr, `error: ...`, and exits with `EXIT_USAGE` (2).
- An unexpected one (a bug) prints one line, `internal error: TYPE: MESSAGE; full traceback
  in PATH`, writes the traceback to PATH (`traceback_dir()`) and exits with `EXIT_INTERNAL`
  (1).
- Ctrl-C (KeyboardInterrupt) prints `interrupted` and exits with `EXIT_INTERRUPTED` (130).
- Debug mode (`vsn --debug ...`, `vsn-ros1 --debug`, or `VSN_DEBUG=1` for any of them) prints
  the traceback inline on stderr, before the line, and writes no file.

Everything printed or written goes through `secrets.redact`, so no secret environment value
(an API key) leaves the process this way. A line is folded (`one_line`) and cut at
`MAX_LINE_CHARS`.

Imports only gl, io and secrets of vlm_social_nav at module level (VLMError lazily).
"""

from __future__ import annotations

import datetime as _dt
import os
import sys
import tempfile
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

from vlm_social_nav.gl import RenderingUnavailable
from vlm_social_nav.io import write_text_atomic
from vlm_social_nav.secrets import redact

EXIT_USAGE = 2  # bad input, missing file, unreachable server or master: the user can fix it
EXIT_INTERNAL = 1  # a bug: the traceback went to a file
EXIT_INTERRUPTED = 130  # Ctrl-C (128 + SIGINT), as shells report it
DEBUG_ENV = "VSN_DEBUG"  # "1" (or true/yes/on): tracebacks inline, for every entry point
MAX_LINE_CHARS = 2000  # a printed error line is cut here [characters]
TRACEBACK_SUBDIR = "vlm-social-nav/tracebacks"  # under $XDG_CACHE_HOME (default ~/.cache)

_debug = False


class ExpectedError(Exception):
    """A failure the user can fix that is no ValueError or OSError (no ROS master, no
    renderer, ...): its message is one line meant for the user."""


def set_debug(on: bool = True) -> None:
    """Debug mode for this process (`--debug`): tracebacks inline."""
    global _debug
    _debug = on


def debug_enabled() -> bool:
    """Debug mode: `set_debug` was called or $VSN_DEBUG is 1/true/yes/on."""
    return _debug or os.environ.get(DEBUG_ENV, "").strip().lower() in ("1", "true", "yes", "on")


def one_line(message: str | BaseException) -> str:
    """A message folded onto one line; pydantic's "For further information" links dropped."""
    lines = [line.strip() for line in str(message).splitlines()]
    return "; ".join(x for x in lines if x and not x.startswith("For further information"))


def clip(text: str, limit: int = MAX_LINE_CHARS) -> str:
    """`text` cut at `limit` characters, saying how many were dropped."""
    if len(text) <= limit:
        return text
    return f"{text[:limit]}... ({len(text) - limit} more characters)"


def is_expected(error: BaseException) -> bool:
    """Whether `error` is an expected failure (see the module docstring)."""
    from vlm_social_nav.vlm.base import VLMError

    if isinstance(error, (RecursionError, MemoryError)):
        return False
    expected = (ValueError, OSError, ImportError, VLMError, ExpectedError, RenderingUnavailable)
    return isinstance(error, expected)


def describe(error: BaseException) -> str:
    """The one-line text of an expected failure: an OSError as "FILE: REASON", else its
    message (its type's name when it has none)."""
    if isinstance(error, OSError) and error.filename is not None and error.strerror:
        where = str(error.filename)
        if error.filename2 is not None:
            where += f" -> {error.filename2}"
        return f"{where}: {error.strerror}"
    return one_line(error) or type(error).__name__


def traceback_dir() -> Path:
    """Where tracebacks go: $XDG_CACHE_HOME/vlm-social-nav/tracebacks (default
    ~/.cache/...); the system temp dir's vlm-social-nav/tracebacks when that is not writable."""
    cache = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(cache) / TRACEBACK_SUBDIR


def write_traceback(error: BaseException, program: str) -> Path:
    """Write `error`'s traceback (redacted, with the command line) to a new file; its path."""
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    name = f"{program}-{stamp}-{os.getpid()}.txt"
    text = redact(
        "command: "
        + " ".join(sys.argv)
        + "\n\n"
        + "".join(traceback.format_exception(type(error), error, error.__traceback__))
    )
    fallback = Path(tempfile.gettempdir()) / TRACEBACK_SUBDIR
    for folder in (traceback_dir(), fallback):
        try:
            write_text_atomic(folder / name, text)
            return folder / name
        except OSError:
            continue
    raise OSError(f"cannot write a traceback file in {traceback_dir()} or {fallback}")


def _stdout_closed() -> bool:
    """Whether stdout's reader went away (then stdout is pointed at /dev/null, so the exit
    flush raises nothing)."""
    try:
        sys.stdout.flush()
        return False
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return True


def print_line(text: str) -> None:
    """One line on stderr, redacted and clipped."""
    print(clip(redact(one_line(text))), file=sys.stderr, flush=True)


def print_traceback(error: BaseException) -> None:
    """`error`'s traceback on stderr, redacted (debug mode)."""
    inline = traceback.format_exception(type(error), error, error.__traceback__)
    sys.stderr.write(redact("".join(inline)))
    sys.stderr.flush()


def report(error: BaseException, program: str) -> int:
    """Print what the policy says for `error` (one line; the traceback inline in debug mode,
    else in a file for a bug); the exit code."""
    if isinstance(error, KeyboardInterrupt):
        print_line("interrupted")
        return EXIT_INTERRUPTED
    if isinstance(error, BrokenPipeError) and _stdout_closed():
        return EXIT_INTERNAL  # `vsn ... | head`: the reader left, nothing to say
    debug = debug_enabled()
    if debug:
        print_traceback(error)
    if is_expected(error):
        print_line(f"error: {describe(error)}")
        return EXIT_USAGE
    summary = f"{type(error).__name__}: {one_line(error)}"
    if debug:
        print_line(f"internal error: {summary}")
        return EXIT_INTERNAL
    try:
        where = f"full traceback in {write_traceback(error, program)}"
    except OSError as exc:
        where = f"no traceback file ({exc}); rerun with {DEBUG_ENV}=1 to see it"
    print_line(f"internal error: {summary}; {where}")
    return EXIT_INTERNAL


def run_main(main: Callable[[], int | None], program: str) -> NoReturn:
    """Run an entry point under the policy: `sys.exit` with its return value (None: 0), or
    with `report`'s code for an exception. SystemExit passes through."""
    try:
        code = main()
    except SystemExit:
        raise
    except BaseException as exc:
        code = report(exc, program)
    sys.exit(code or 0)
