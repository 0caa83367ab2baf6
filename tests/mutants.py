"""Mutation testing of the core modules with mutmut: `make mutants [MODULE=social/answer.py]`.

For each module of tests/mutants.toml this copies src/, tests/, examples/, benchmarks/ and
pyproject.toml into a scratch folder (out/mutants/work/<module>/), adds a [tool.mutmut] section
that mutates only that module and selects only its test files, and runs `mutmut run` there. The
checkout itself is never mutated: an interrupted run leaves only the scratch folder behind. It
then prints, and writes to out/mutants/report.md, the kill rate per module, and lists every
survivor with its diff.

Kill rate = (killed + timeout) / total; "no tests" (a mutated function none of the selected tests
calls) and "other" (suspicious, segfault, skipped) count as not killed. Survivors listed in
tests/mutants_accepted.txt (equivalent mutants: no test can tell them from the original) are
subtracted from the total for the second rate, when their fingerprint (a hash of the mutated
lines) still matches: an accepted line whose mutant changed or vanished is reported as stale.

Usage: python tests/mutants.py [--module social/answer.py ...] [--jobs 2] [--report-only]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import resource
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10: pytest's own dependency
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent
TABLE = ROOT / "tests" / "mutants.toml"
ACCEPTED = ROOT / "tests" / "mutants_accepted.txt"
PACKAGE = "src/vlm_social_nav"
ALSO_COPY = ("examples", "benchmarks")  # tests import helpers from these (tests/planner_loop.py)

# mutmut's exit codes per mutant (mutmut.stats.status_by_exit_code of mutmut 3.10) in our groups.
KILLED = {"killed"}
TIMEOUT = {"timeout"}
SURVIVED = {"survived"}
NO_TESTS = {"no tests"}


@dataclass
class ModuleResult:
    """The outcome of one module's mutation run."""

    module: str
    seconds: float = 0.0
    cpu_seconds: float = 0.0
    status_by_mutant: dict[str, str] = field(default_factory=dict)
    diff_by_survivor: dict[str, str] = field(default_factory=dict)
    error: str = ""

    def count(self, statuses: set[str]) -> int:
        return sum(1 for s in self.status_by_mutant.values() if s in statuses)


def load_table(path: Path = TABLE) -> tuple[dict[str, list[str]], dict[str, list[str]]]:
    """From tests/mutants.toml: {module under src/vlm_social_nav/: [test file, ...]} and
    {module: [extra pytest argument, ...]} (e.g. -k to leave out tests that run `vsn`)."""
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    modules, extra = data["modules"], data.get("pytest_args", {})
    for module in extra:
        if module not in modules:
            raise SystemExit(f"{path.name}: [pytest_args] names {module!r}, not in [modules]")
    for module, tests in modules.items():
        if not (ROOT / PACKAGE / module).is_file():
            raise SystemExit(f"{path.name}: module {module!r} is not a file under {PACKAGE}/")
        for test in tests:
            if not (ROOT / test).is_file():
                raise SystemExit(f"{path.name}: module {module!r}: test file {test!r} not found")
    return modules, extra


def load_accepted(path: Path = ACCEPTED) -> dict[str, tuple[str, str]]:
    """{mutant name: (fingerprint, reason)} from the accepted-survivors list."""
    accepted: dict[str, tuple[str, str]] = {}
    for number, raw in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        parts = line.split(maxsplit=2)
        if len(parts) < 3:
            raise SystemExit(
                f"{path.name}:{number}: expected 'MUTANT_NAME FINGERPRINT reason', got {line!r}"
            )
        accepted[parts[0]] = (parts[1], parts[2])
    return accepted


def fingerprint(diff: str) -> str:
    """8 hex digits of the mutated lines only (not their position), so edits elsewhere keep it."""
    changed = [
        line[1:].strip()
        for line in diff.splitlines()
        if line[:1] in "+-" and not line.startswith(("+++", "---"))
    ]
    return hashlib.sha1("\n".join(changed).encode()).hexdigest()[:8]


def slug(module: str) -> str:
    return module.removesuffix(".py").replace("/", ".")


def prepare(scratch: Path, module: str, tests: list[str], pytest_args: list[str]) -> None:
    """A fresh scratch copy of the project whose pyproject.toml configures mutmut for `module`."""
    if scratch.exists():
        shutil.rmtree(scratch)
    scratch.mkdir(parents=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", "*.pyc")
    shutil.copytree(ROOT / "src", scratch / "src", ignore=ignore)
    for folder in ("tests", *ALSO_COPY):
        shutil.copytree(ROOT / folder, scratch / folder, ignore=ignore)
    section = {
        "source_paths": [PACKAGE],
        "also_copy": list(ALSO_COPY),
        "only_mutate": [f"{PACKAGE}/{module}"],
        "pytest_add_cli_args_test_selection": tests,
        "pytest_add_cli_args": ["-p", "no:cacheprovider", "-q", "-x", *pytest_args],
        "use_git_change_detection": False,
    }
    lines = ["", "[tool.mutmut]"]
    lines += [f"{key} = {json.dumps(value)}" for key, value in section.items()]
    pyproject = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    if "[tool.mutmut]" in pyproject:
        raise SystemExit("pyproject.toml: [tool.mutmut] is written per module by tests/mutants.py")
    (scratch / "pyproject.toml").write_text(pyproject + "\n".join(lines) + "\n", encoding="utf-8")
    # mutmut copies src/ there; it must exist before Python starts, which caches a missing
    # PYTHONPATH entry as absent (see run_mutmut).
    (scratch / "mutants" / "src").mkdir(parents=True)


def load_env(path: Path = TABLE) -> dict[str, dict[str, str]]:
    """From tests/mutants.toml's [env]: {module: {variable: value}} set for its run (e.g.
    NUMBA_DISABLE_JIT=1, so the planner's kernels run as the Python mutmut mutates)."""
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    env = data.get("env", {})
    for module in env:
        if module not in data["modules"]:
            raise SystemExit(f"{path.name}: [env] names {module!r}, not in [modules]")
    return {module: {k: str(v) for k, v in values.items()} for module, values in env.items()}


def run_mutmut(
    scratch: Path, jobs: int, log: Path, extra_env: dict[str, str] | None = None
) -> tuple[float, float, int]:
    """`mutmut run` in the scratch copy, output to `log`, with `extra_env` set; (wall
    seconds, CPU seconds of mutmut and its workers, exit status)."""
    # mutmut puts its copy (mutants/src) first on the tests' sys.path; a test's subprocess
    # (`vsn ...`) imports the same copy, never the checkout or another editable install.
    env = {**os.environ, **(extra_env or {})}
    env["PYTHONPATH"] = str((scratch / "mutants" / "src").resolve())
    command = [sys.executable, "-m", "mutmut", "run", "--max-children", str(jobs)]
    start, cpu = time.monotonic(), _children_cpu()
    with log.open("w", encoding="utf-8") as out:
        status = subprocess.run(command, cwd=scratch, env=env, stdout=out, stderr=subprocess.STDOUT)
    return time.monotonic() - start, _children_cpu() - cpu, status.returncode


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def collect(scratch: Path, module: str) -> ModuleResult:
    """The per-mutant statuses of a finished run, and the diffs of its survivors."""
    from mutmut.configuration import reset_config
    from mutmut.mutation.diff_apply import get_diff_for_mutant
    from mutmut.stats import status_by_exit_code

    result = ModuleResult(module=module)
    meta = scratch / "mutants" / PACKAGE / f"{module}.meta"
    if not scratch.is_dir():
        result.error = "not run"
        return result
    if not meta.is_file():
        result.error = f"no results ({meta} missing): see the log"
        return result
    codes = json.loads(meta.read_text(encoding="utf-8"))["exit_code_by_key"]
    result.status_by_mutant = {name: status_by_exit_code[code] for name, code in codes.items()}
    here = Path.cwd()
    os.chdir(scratch)
    try:
        reset_config()
        for name, status in sorted(result.status_by_mutant.items()):
            if status not in KILLED | TIMEOUT:
                result.diff_by_survivor[name] = get_diff_for_mutant(
                    name, path=f"{PACKAGE}/{module}"
                )
    finally:
        reset_config()
        os.chdir(here)
    return result


def rate(caught: int, total: int) -> str:
    return f"{100.0 * caught / total:.1f} %" if total else "-"


def report(results: list[ModuleResult], accepted: dict[str, tuple[str, str]]) -> str:
    """The markdown report: the table per module, then each survivor with its diff."""
    header = (
        "| module | mutants | killed | timeout | survived | no tests | other | accepted "
        "| kill rate | without accepted | wall | CPU |"
    )
    rows = [header, "|" + "---|" * 12]
    survivors: list[str] = []
    stale: list[str] = []
    totals = [0] * 7
    for r in results:
        if r.error:
            rows.append(f"| {r.module} | {r.error} |" + " |" * 10)
            continue
        total = len(r.status_by_mutant)
        killed, timeout = r.count(KILLED), r.count(TIMEOUT)
        survived, no_tests = r.count(SURVIVED), r.count(NO_TESTS)
        other = total - killed - timeout - survived - no_tests
        n_accepted = 0
        for name, diff in r.diff_by_survivor.items():
            mark = fingerprint(diff)
            if name in accepted and accepted[name][0] == mark:
                n_accepted += 1
                continue
            note = (
                f" (accepted line stale: fingerprint was {accepted[name][0]})"
                if name in accepted
                else ""
            )
            survivors.append(
                f"### {name} {mark} ({r.status_by_mutant[name]}){note}\n\n```diff\n{diff}\n```\n"
            )
        caught = killed + timeout
        rows.append(
            f"| {r.module} | {total} | {killed} | {timeout} | {survived} | {no_tests} | {other} "
            f"| {n_accepted} | {rate(caught, total)} | {rate(caught, total - n_accepted)} "
            f"| {r.seconds:.0f} s | {r.cpu_seconds:.0f} s |"
        )
        for i, n in enumerate((total, killed, timeout, survived, no_tests, other, n_accepted)):
            totals[i] += n
    total, killed, timeout, survived, no_tests, other, n_accepted = totals
    seconds = sum(r.seconds for r in results)
    cpu = sum(r.cpu_seconds for r in results)
    rows.append(
        f"| **all** | {total} | {killed} | {timeout} | {survived} | {no_tests} | {other} "
        f"| {n_accepted} | {rate(killed + timeout, total)} "
        f"| {rate(killed + timeout, total - n_accepted)} | {seconds:.0f} s | {cpu:.0f} s |"
    )
    modules = {r.module for r in results}
    for name, (mark, _) in sorted(accepted.items()):
        module = name.removeprefix("vlm_social_nav.").rsplit(".", 1)[0].replace(".", "/") + ".py"
        found = any(name in r.diff_by_survivor for r in results)
        if module in modules and not found:
            stale.append(f"- {name} {mark}: no longer a survivor (killed, renamed or gone)")
    text = "# Mutation testing\n\n" + "\n".join(rows) + "\n\n"
    text += "Kill rate = (killed + timeout) / mutants; without accepted: / (mutants - accepted).\n"
    text += "wall: the module's run; CPU: of mutmut and its workers (0: not measured).\n"
    if stale:
        text += "\n## Stale accepted lines\n\n" + "\n".join(stale) + "\n"
    text += f"\n## Survivors not accepted ({len(survivors)})\n\n" + "\n".join(survivors)
    return text


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--module", action="append", help="a module of tests/mutants.toml (repeatable; default all)"
    )
    parser.add_argument("--jobs", type=int, default=2, help="mutants tested at once (default 2)")
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "mutants", help="output folder")
    parser.add_argument(
        "--report-only", action="store_true", help="rebuild the report from the last runs"
    )
    args = parser.parse_args(argv)
    table, pytest_args = load_table()
    module_env = load_env()
    accepted = load_accepted()
    modules = args.module or list(table)
    unknown = [m for m in modules if m not in table]
    if unknown:
        parser.error(f"--module: {unknown} not in tests/mutants.toml; allowed: {list(table)}")
    args.out.mkdir(parents=True, exist_ok=True)
    results = []
    for module in modules:
        scratch = args.out / "work" / slug(module)
        log = args.out / f"{slug(module)}.log"
        run_file = args.out / "work" / f"{slug(module)}.json"
        if args.report_only:
            run = json.loads(run_file.read_text()) if run_file.is_file() else {}
            seconds, cpu, status = (
                run.get("seconds", 0.0),
                run.get("cpu", 0.0),
                run.get("status", 0),
            )
        else:
            print(f"mutants: {module} ({', '.join(table[module])})", flush=True)
            prepare(scratch, module, table[module], pytest_args.get(module, []))
            seconds, cpu, status = run_mutmut(scratch, args.jobs, log, module_env.get(module))
            run = {"seconds": round(seconds, 1), "cpu": round(cpu, 1), "status": status}
            run_file.write_text(json.dumps(run))
        result = collect(scratch, module)
        result.seconds, result.cpu_seconds = seconds, cpu
        if status != 0:
            result.error = f"mutmut exited {status}: see {log}"
            print(f"  {result.error}", flush=True)
        results.append(result)
    text = report(results, accepted)
    (args.out / "report.md").write_text(text, encoding="utf-8")
    print(text.split("\n## ")[0])
    print(f"report: {args.out / 'report.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
