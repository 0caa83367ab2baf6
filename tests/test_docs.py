"""The docs' command examples still run (`make docs-check`; also part of `make test`).

Extracted from README.md and docs/*.md: every line of a fenced ```bash / ```sh block
(continuation lines joined, comments dropped), every `$ ` line of a ```console block, and the
example column of README's commands table (optional `[...]` parts dropped). The examples of
one block run in order, in one fresh temporary directory, so a later example may use what an
earlier one wrote (demos, then a model trained on them).

The rule, by what an example needs (`plan`):
- `vsn ...` that needs no API key, robot, GPU or model weights runs with a reduced workload
  (REDUCED: `vsn bench` one frontal-approach seed per policy, no video; `vsn sweep` one cell;
  fewer BC episodes and epochs) and must exit 0. That takes minutes (about 4 min of CPU), so
  it runs in `make docs-check` (DOCS_CHECK_FULL=1); inside `make test` the examples that run
  episodes (SIMULATING, `python examples/`) run as `--help` instead;
- `vsn ...` that needs one (an `openai:` or `hf:` VLM, an API key or server in its
  environment, YOLO weights, an input file the example does not create: your image, video,
  bag or config) runs as `vsn COMMAND --help`, so the command and its options still exist;
- `python examples/*.py` runs as written; `python benchmarks/*.py` (they time things for
  minutes) runs with `--help`;
- `make TARGET` runs as `make -n TARGET` (a dry run: the target exists);
- `echo`, `mkdir` run as written; programs of SKIPPED (ROS, system packages, a model server)
  are not run. Any other program fails the test: add it to the rule.
A failure names the file, line and command.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
TIMEOUT_S = 180  # per example [s]; the reduced bench takes about 15 s on a loaded 2-core box

# options appended to a command that would run for minutes (the last value of an option wins)
REDUCED: dict[tuple[str, ...], list[str]] = {
    ("bench",): ["--runs", "1", "--scenarios", "frontal_approach", "--jobs", "1", "--no-video"],
    ("sweep",): [
        *("--runs", "1", "--scenarios", "frontal_approach", "--latencies", "0"),
        *("--wrong-rates", "0", "--jobs", "1"),
    ],
    ("ablate",): ["--runs", "1", "--scenarios", "frontal_approach", "--jobs", "1"],
    ("bc", "collect"): ["--episodes", "2"],
    ("bc", "train"): ["--epochs", "2"],
    ("distill", "collect"): ["--scenarios", "narrow_doorway", "--seeds", "0", "--timeout", "3"],
    ("distill", "train"): ["--epochs", "1"],
}
# programs not run, and why
SKIPPED = {
    "apt-get": "installs system packages",
    "pip": "installs Python packages (make test installs every extra)",
    "ray": "starts a Ray cluster",
    "rerun": "opens the Rerun viewer",
    "roscore": "needs ROS 1",
    "vsn-ros1": "needs ROS 1",
    "vsn-ros2": "needs ROS 2",
    "transformers": "serves a model",
    "export": "sets an API key",
}
SHELL = {"echo", "mkdir"}
# the vsn commands that run episodes: `--help` only, unless DOCS_CHECK_FULL=1
SIMULATING = {
    ("bench",),
    ("sweep",),
    ("ablate",),
    ("run",),
    ("bc", "collect"),
    ("bc", "train"),
    ("distill", "collect"),
    ("distill", "train"),
    ("distill", "eval"),  # reads what a collect before it wrote
}
FULL = os.environ.get("DOCS_CHECK_FULL") == "1"
# an example needs an external resource when its text has one of these
EXTERNAL = re.compile(r"openai:|hf:|OPENAI_|--weights|--pose-weights|--base-url|--ray-address")
# options whose value is written, not read
OUTPUT_OPTIONS = {"--out", "-o", "--bag"}
FILE_LIKE = re.compile(r"\.(png|jpe?g|mp4|bag|mcap|db3|ya?ml|json|jsonl|npz|pt|csv)$")


@dataclass(frozen=True)
class Example:
    file: Path
    line: int
    command: str

    def where(self) -> str:
        return f"{self.file.relative_to(ROOT)}:{self.line}: {self.command}"


def _strip_comment(line: str) -> str:
    """The line without a trailing `# ...` comment (a `#` outside quotes, after a space)."""
    quote = None
    for i, ch in enumerate(line):
        if quote:
            quote = None if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch == "#" and (i == 0 or line[i - 1].isspace()):
            return line[:i].rstrip()
    return line.rstrip()


def extract(path: Path) -> list[list[Example]]:
    """The examples of one file, grouped by block (the commands table is one block)."""
    blocks: list[list[Example]] = []
    lines = path.read_text().splitlines()
    fence: str | None = None
    current: list[Example] = []
    pending, start = "", 0
    table: list[Example] = []
    for number, raw in enumerate(lines, 1):
        stripped = raw.strip()
        if stripped.startswith("```"):
            if fence is None:
                fence = stripped[3:].strip()
                current = []
            else:
                if current:
                    blocks.append(current)
                fence = None
            continue
        if fence in ("bash", "sh"):
            text = _strip_comment(raw).strip()
            if not pending:
                start = number
            if text.endswith("\\"):
                pending += text[:-1] + " "
                continue
            command = (pending + text).strip()
            pending = ""
            if command:
                current.append(Example(path, start, command))
        elif fence == "console" and stripped.startswith("$ "):
            current.append(Example(path, number, _strip_comment(stripped[2:]).strip()))
        elif fence is None and path.name == "README.md" and stripped.startswith("| `"):
            cells = [c.strip() for c in stripped.strip("|").split("|")]
            if len(cells) >= 2 and cells[1].startswith("`") and cells[1].endswith("`"):
                example = re.sub(r"\s*\[[^\]]*\]", "", cells[1].strip("`")).strip()
                table.append(Example(path, number, example))
    if table:
        blocks.append(table)
    return blocks


def _subcommand(tokens: list[str]) -> tuple[str, ...]:
    """The command path after `vsn`: ("bench",), ("bc", "train"), ..."""
    path: list[str] = []
    for token in tokens[1:3]:
        if not re.fullmatch(r"[a-z][a-z0-9-]*", token):
            break
        path.append(token)
        if token not in ("bc", "distill"):
            break
    return tuple(path)


def _missing_input(tokens: list[str], cwd: Path) -> str | None:
    """The first input file an example names that is not there, or None."""
    for before, token in zip(["", *tokens], tokens, strict=False):
        if before in OUTPUT_OPTIONS or token.startswith("-"):
            continue
        name = token.split(":", 1)[1] if re.match(r"[a-z]+:", token) else token
        if FILE_LIKE.search(name) and not (cwd / name).exists():
            return name
    return None


def plan(example: Example, cwd: Path, full: bool = False) -> tuple[list[str] | str, Path] | str:
    """What to run for an example: (argv, or a shell line, and the directory), or why not;
    `full` (or DOCS_CHECK_FULL=1) runs the simulating examples with their reduced workload."""
    tokens = shlex.split(example.command)
    while re.fullmatch(r"[A-Z_][A-Z0-9_]*=.*", tokens[0]):  # VAR=value before the program
        tokens = tokens[1:]
    program = tokens[0]
    if program in SKIPPED:
        return f"not run: {SKIPPED[program]}"
    if program in SHELL:
        return example.command, cwd
    if program == "make":
        return ["make", "-n", *tokens[1:]], ROOT
    if program == "python":
        script = ROOT / tokens[1]
        argv = [sys.executable, str(script), *tokens[2:]]
        slow = tokens[1].startswith("benchmarks/") or not (full or FULL)
        if slow or _missing_input(tokens[2:], cwd):
            argv = [sys.executable, str(script), "--help"]
        return argv, cwd
    if program == "vsn":
        vsn = str(Path(sys.executable).with_name("vsn"))
        sub = _subcommand(tokens)
        slow = sub in SIMULATING and not (full or FULL)
        if slow or EXTERNAL.search(example.command) or _missing_input(tokens[1:], cwd):
            return [vsn, *sub, "--help"], cwd
        return [vsn, *tokens[1:], *REDUCED.get(sub, [])], cwd
    pytest.fail(f"{example.where()}\nunknown program {program!r}: add it to the docs-check rule")


def _blocks() -> list[pytest.param]:
    params = []
    for path in DOCS:
        for block in extract(path):
            first = block[0]
            params.append(pytest.param(block, id=f"{path.relative_to(ROOT)}:{first.line}"))
    return params


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        p for p in (str(ROOT / "src"), os.environ.get("PYTHONPATH", "")) if p
    )
    for key in ("MUJOCO_GL", "PYOPENGL_PLATFORM"):
        env.setdefault(key, "egl")
    for key in ("HF_HUB_OFFLINE", "TRANSFORMERS_OFFLINE", "YOLO_OFFLINE"):
        env[key] = "1"
    env["YOLO_AUTOINSTALL"] = "0"
    env.pop("OPENAI_API_KEY", None)
    return env


@pytest.mark.parametrize("block", _blocks())
def test_doc_examples_run(block: list[Example], tmp_path: Path) -> None:
    env = _env()
    for example in block:
        what = plan(example, tmp_path)
        if isinstance(what, str):
            continue
        argv, cwd = what
        try:
            done = subprocess.run(
                argv,
                cwd=cwd,
                env=env,
                shell=isinstance(argv, str),
                capture_output=True,
                text=True,
                timeout=TIMEOUT_S,
            )
        except subprocess.TimeoutExpired:
            pytest.fail(f"{example.where()}\nran as {argv}\nlonger than {TIMEOUT_S} s")
        if done.returncode != 0:
            tail = (done.stdout + done.stderr)[-2000:]
            pytest.fail(f"{example.where()}\nran as {argv}\nexit code {done.returncode}\n{tail}")


def test_extract_reads_blocks_tables_and_continuations(tmp_path: Path) -> None:
    doc = tmp_path / "README.md"
    doc.write_text(
        "text\n"
        "```bash\n"
        "# a comment line\n"
        "vsn bench --out out/x \\\n"
        "    --runs 5   # five seeds\n"
        "```\n"
        "```console\n"
        "$ vsn scenarios --json\n"
        '{"not": "a command"}\n'
        "```\n"
        "```python\n"
        "vsn = 1\n"
        "```\n"
        "| command | example | what |\n"
        "|---|---|---|\n"
        "| `vsn run` | `vsn run --scenario x [--video] --out o` | one episode |\n"
    )
    blocks = extract(doc)
    got = [[(e.line, e.command) for e in b] for b in blocks]
    assert got == [
        [(4, "vsn bench --out out/x  --runs 5")],
        [(8, "vsn scenarios --json")],
        [(16, "vsn run --scenario x --out o")],
    ]


def test_plan_follows_the_rule(tmp_path: Path) -> None:
    def run(command: str) -> object:
        what = plan(Example(ROOT / "README.md", 1, command), tmp_path, full=True)
        return what if isinstance(what, str) else what[0]

    vsn = str(Path(sys.executable).with_name("vsn"))
    assert run("vsn bench --out o --runs 21") == [
        vsn,
        *("bench", "--out", "o", "--runs", "21"),
        *REDUCED[("bench",)],
    ]
    assert run("vsn ask frame.png --vlm openai:gpt-4o") == [vsn, "ask", "--help"]
    assert run("vsn bc topics scand_run.bag") == [vsn, "bc", "topics", "--help"]
    assert run("vsn ask frame.png --vlm replay:q.jsonl") == [vsn, "ask", "--help"]
    (tmp_path / "model.npz").write_bytes(b"")
    assert run("vsn bench --out o --policies bc --bc-weights model.npz")[-1] == "--no-video"
    assert run("vsn run --scenario s --out o --bag out/b")[:2] == [vsn, "run"]
    assert run("make run") == ["make", "-n", "run"]
    assert run("roscore &") == "not run: needs ROS 1"
    quick = plan(Example(ROOT / "README.md", 1, "vsn bench --out o"), tmp_path, full=False)
    if not FULL:
        assert quick == ([vsn, "bench", "--help"], tmp_path)
