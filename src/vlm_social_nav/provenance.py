"""What produced a result: the package, its git commit, the command, the config and the machine.

results.json, sweep.json and episode.json carry `provenance(config)`:

    {"package": "vlm-social-nav", "version": "0.1.0",
     "git": {"commit": "58b5985...", "dirty": false},   # None outside a git checkout
     "command": "vsn bench --out OUT --runs 2",         # the output folder written as OUT
     "config_sha256": "...",                            # sha256 of the config's canonical JSON
     "machine": {"cpu": ..., "cores": 16, "os": ..., "python": ..., "numpy": ..., "mujoco": ...}}

None of it is a wall-clock value, so the same command on the same machine and checkout writes
the same block, and results.json stays byte-identical between two runs (dates go to
timing.json). The output folder is written as OUT because it is where the file lies: two runs
of one command into two folders give the same file.

The commit is read only when the package runs from a git checkout (its `__init__.py` tracked
by the repository around it; an installed copy inside some other repository has none), with
a short timeout, so a missing or slow git never stops a bench.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import platform
import shlex
import subprocess
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from vlm_social_nav import __version__
from vlm_social_nav.machine import cpu_model

PACKAGE = "vlm-social-nav"
GIT_TIMEOUT_S = 2.0  # each git call gives up after this [s]; the commit is then None
OUT_OPTIONS = ("--out",)  # options whose value is the output folder, written as OUT
# options that change only how the episodes run (where, how many at once, resumed or not), not
# the results: left out of the recorded command, so a Ray or resumed run records the same
RUN_OPTIONS = ("--jobs", "--executor", "--ray-address")  # with a value
RUN_FLAGS = ("--resume", "--print", "--no-print")


def package_version() -> str:
    """The installed distribution's version, else the source tree's `__version__`."""
    from importlib import metadata

    try:
        return metadata.version(PACKAGE)
    except metadata.PackageNotFoundError:
        return __version__


def _git(args: Sequence[str], cwd: Path) -> str | None:
    try:
        done = subprocess.run(
            ["git", *args],
            cwd=cwd,
            capture_output=True,
            text=True,
            timeout=GIT_TIMEOUT_S,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


@functools.cache
def git_state(package_dir: str | None = None) -> dict[str, Any] | None:
    """{"commit": HEAD, "dirty": tracked files changed} of the checkout the package runs from;
    None when it does not run from one (or git is missing or too slow).

    Untracked files do not count as dirty: a bench's output folder inside the checkout must
    not change the next run's results.json.
    """
    where = Path(package_dir or Path(__file__).resolve().parent)
    if _git(["ls-files", "--error-unmatch", "__init__.py"], where) is None:
        return None
    commit = _git(["rev-parse", "HEAD"], where)
    if commit is None:
        return None
    status = _git(["status", "--porcelain", "--untracked-files=no"], where)
    return {"commit": commit, "dirty": None if status is None else status != ""}


def _version_of(module: str) -> str | None:
    from importlib import metadata

    try:
        return metadata.version(module)
    except metadata.PackageNotFoundError:
        return None


@functools.cache
def machine() -> dict[str, Any]:
    """The processor, core count, OS, Python and the numeric libraries' versions."""
    return {
        "cpu": cpu_model(),
        "cores": os.cpu_count(),
        "os": platform.platform(),
        "python": platform.python_version(),
        "numpy": _version_of("numpy"),
        "mujoco": _version_of("mujoco"),
    }


def command_line(argv: Sequence[str] | None = None) -> str:
    """The command as typed (`vsn ...` when run through the vsn script), the output folder
    written as OUT, without the options that change only how the episodes run (RUN_OPTIONS,
    RUN_FLAGS)."""
    args = list(sys.argv if argv is None else argv)
    if not args:
        return ""
    if Path(args[0]).name == "vsn":
        args[0] = "vsn"
    out: list[str] = []
    skip = False
    drop = False
    for arg in args:
        name = arg.split("=", 1)[0]
        if drop:
            drop = False
        elif skip:
            out.append("OUT")
            skip = False
        elif arg in RUN_FLAGS or (name in RUN_OPTIONS and "=" in arg):
            continue
        elif arg in RUN_OPTIONS:
            drop = True
        elif arg in OUT_OPTIONS:
            out.append(arg)
            skip = True
        elif arg.split("=", 1)[0] in OUT_OPTIONS and "=" in arg:
            out.append(f"{arg.split('=', 1)[0]}=OUT")
        else:
            out.append(arg)
    return shlex.join(out)


def canonical_json(data: Any) -> str:
    """Sorted keys, no spaces, no NaN: equal data gives equal text."""
    return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False, default=str)


def config_hash(config: Mapping[str, Any]) -> str:
    """sha256 (hex) of the config's canonical JSON."""
    return hashlib.sha256(canonical_json(config).encode("utf-8")).hexdigest()


def provenance(config: Mapping[str, Any], argv: Sequence[str] | None = None) -> dict[str, Any]:
    """The provenance block of a result made from `config` (see the module docstring)."""
    return {
        "package": PACKAGE,
        "version": package_version(),
        "git": git_state(),
        "command": command_line(argv),
        "config_sha256": config_hash(config),
        "machine": machine(),
    }


def version_text() -> str:
    """`vsn --version`: the package version, the commit when known, Python and the platform."""
    git = git_state()
    commit = ""
    if git is not None:
        commit = f" (git {git['commit'][:12]}{', dirty' if git['dirty'] else ''})"
    return (
        f"{PACKAGE} {package_version()}{commit}\n"
        f"Python {platform.python_version()} on {platform.platform()}"
    )
