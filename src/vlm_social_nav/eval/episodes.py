"""Results that survive: each finished episode on disk at once, `--resume`, and a clean stop.

`vsn bench` and `vsn sweep` run their episodes through `EpisodeSession`:

- each finished episode is written as OUT/episodes/NAME.json (NAME = SCENARIO__POLICY__SEED,
  a sweep's prefixed with its cell), atomically, from the executor's `progress` callback: the
  row, the trajectory the report plots, and `config_hash`, a hash of everything that decides
  the episode (the scenario file's content, the policy and its options, the seed, the metric
  thresholds, a sweep cell's fault settings), not of where it was written;
- `resume=True` loads the episodes whose file exists with the same hash and runs the rest; an
  episode file with another hash stops the run with one line (mixing configurations would
  give a results.json no single run gives). A resumed bench's results.json is byte-identical
  to an uninterrupted one: the rows round-trip through JSON exactly;
- SIGINT (Ctrl-C) or SIGTERM terminates the worker processes (SIGKILL after `STOP_GRACE_S`),
  removes temp files, markers and the query logs of unfinished episodes, and raises
  `Interrupted` with the number of episodes kept; the final files (results.json, ...) are
  removed when the run starts and written only at the end, so none is left that could be
  taken for complete;
- a worker process that dies (killed, out of memory) is `WorkerDied` naming its episode:
  each worker writes OUT/episodes/.NAME.running (its pid) when it starts an episode and
  removes it when the episode ends or the pool terminates it (`install_worker_signals`), so
  the marker left behind is the dead worker's.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel

from vlm_social_nav.io import InputError, write_json_atomic
from vlm_social_nav.types import DoorZone

EPISODES_DIR = "episodes"  # OUT/episodes/NAME.json
QUERIES_DIR = "queries"  # OUT/queries/NAME.jsonl, the query logs of a non-deterministic VLM
STOP_GRACE_S = 1.0  # [s] a worker gets after SIGTERM before SIGKILL
MARKER_SUFFIX = ".running"
# task keys that say where outputs go, not what the episode is: left out of its hash
_WHERE_KEYS = ("key", "marker", "query_log", "video")

Progress = Callable[[int, int, dict[str, Any]], None]
RunTasks = Callable[[Sequence[dict[str, Any]], int, Progress | None], list[dict[str, Any]]]


class Interrupted(Exception):
    """SIGINT or SIGTERM stopped the run; `finished` of `total` episodes are kept on disk."""

    def __init__(self, signal_name: str, finished: int, total: int, folder: Path) -> None:
        super().__init__(f"{signal_name}: {finished} of {total} episodes finished")
        self.signal_name, self.finished, self.total, self.folder = (
            signal_name,
            finished,
            total,
            folder,
        )


class WorkerDied(Exception):
    """A worker process died while running `episodes` (names); the finished ones are kept."""

    def __init__(self, episodes: list[str], finished: int, total: int, folder: Path) -> None:
        what = ", ".join(episodes) if episodes else "an unknown episode"
        super().__init__(f"a worker process died while running {what}")
        self.episodes, self.finished, self.total, self.folder = episodes, finished, total, folder


class _Stop(BaseException):
    """Raised in the main thread by the signal handler (a BaseException, like Ctrl-C's, so no
    `except Exception` on the way swallows it)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


# -- what an episode is -----------------------------------------------------------------------


def episode_label(name: str) -> str:
    """'frontal_approach__dwa__3' -> 'frontal_approach / dwa / seed 3' (for messages)."""
    parts = name.split("__")
    if len(parts) >= 3 and parts[-1].isdigit():
        return " / ".join([*parts[:-1], f"seed {parts[-1]}"])
    return name


def scenario_content(spec: str) -> dict[str, Any]:
    """The scenario a name or YAML path stands for, as JSON data."""
    from vlm_social_nav.sim.scenario import load_scenario

    return load_scenario(spec).model_dump(mode="json")


def task_identity(
    task: dict[str, Any], scenarios: dict[str, dict[str, Any]] | None = None
) -> dict[str, Any]:
    """Everything that decides a task's result: the task without its output paths, with the
    scenario's content in place of its name or path (an edited scenario file is another
    episode). `scenarios`: spec -> `scenario_content`, already loaded (30 ms a load)."""
    identity = {k: v for k, v in task.items() if k not in _WHERE_KEYS}
    options = to_jsonable(dict(identity.get("options") or {}))
    advisor = {k: v for k, v in (options.pop("advisor", None) or {}).items() if k != "log_path"}
    if advisor:  # where the query log goes is no part of the episode
        options["advisor"] = advisor
    identity["options"] = options
    spec = task["scenario"]
    identity["scenario"] = scenarios[spec] if scenarios else scenario_content(spec)
    identity["filmed"] = task.get("video") is not None
    return identity


def task_hash(task: dict[str, Any], scenarios: dict[str, dict[str, Any]] | None = None) -> str:
    """sha256 (first 16 hex digits) of the task's canonical JSON identity."""
    identity = task_identity(task, scenarios)
    text = json.dumps(to_jsonable(identity), sort_keys=True, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def to_jsonable(value: Any) -> Any:
    """numpy scalars -> Python numbers, DoorZones and pydantic models -> dicts, tuples ->
    lists (exactly: a float goes through JSON unchanged, NaN and infinities included)."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_jsonable(v) for v in value]
    if isinstance(value, DoorZone):
        return value.to_dict()
    if isinstance(value, BaseModel):
        return value.model_dump(mode="json")
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


def _result_from_json(data: dict[str, Any]) -> dict[str, Any]:
    result = dict(data["result"])
    path = result.get("trajectory")
    if isinstance(path, dict):
        path = dict(path)
        path["doors"] = [DoorZone.from_dict(d) for d in path.get("doors") or []]
        result["trajectory"] = path
    return result


# -- the worker side --------------------------------------------------------------------------

_current_marker: Path | None = None


def _terminated(signum: int, frame: Any) -> None:
    """A worker told to stop (by the pool after another worker died, or by the bench on
    Ctrl-C): remove its marker, so the marker left is the worker that died, and exit now."""
    if _current_marker is not None:
        with contextlib.suppress(OSError):
            _current_marker.unlink()
    os._exit(128 + signum)


ORPHAN_CHECK_S = 1.0  # a worker checks this often whether its parent is still alive [s]


def install_worker_signals() -> None:
    """In a worker process (a multiprocessing child): Ctrl-C goes to the parent, which stops
    the workers itself; SIGTERM exits at once; and a worker whose parent died (killed with
    SIGKILL, or by a time-out that ended only it) exits within ORPHAN_CHECK_S instead of
    running the rest of the bench as an orphan. No effect in the main process."""
    if multiprocessing.parent_process() is None:
        return
    _exit_with_parent(os.getppid())
    if threading.current_thread() is not threading.main_thread():
        return
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _terminated)


def _exit_with_parent(parent: int) -> None:
    """A daemon thread that ends this process when it is re-parented (its parent died)."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(ORPHAN_CHECK_S)
        os._exit(1)

    threading.Thread(target=watch, name="vsn-orphan-watch", daemon=True).start()


def mark_started(task: dict[str, Any]) -> None:
    """Write the task's marker (this process's pid) when the task names one."""
    global _current_marker
    marker = task.get("marker")
    if marker is None:
        return
    _current_marker = Path(marker)
    with contextlib.suppress(OSError):
        _current_marker.write_text(f"{os.getpid()}\n")


def mark_finished(task: dict[str, Any]) -> None:
    """Remove the task's marker: the episode ended in this process."""
    global _current_marker
    marker = task.get("marker")
    if marker is not None:
        with contextlib.suppress(OSError):
            Path(marker).unlink()
    _current_marker = None


# -- stopping ---------------------------------------------------------------------------------


def stop_children(grace_s: float = STOP_GRACE_S) -> None:
    """SIGTERM every multiprocessing child of this process, SIGKILL those alive after
    `grace_s` [s]."""
    children = multiprocessing.active_children()
    for child in children:
        with contextlib.suppress(OSError, ValueError):
            child.terminate()
    deadline = time.monotonic() + grace_s
    while time.monotonic() < deadline and any(c.exitcode is None for c in children):
        time.sleep(0.02)
    for child in children:
        if child.exitcode is None:
            with contextlib.suppress(OSError, ValueError):
                child.kill()


@contextlib.contextmanager
def stop_on_signals() -> Iterator[None]:
    """While inside: SIGINT or SIGTERM stops the worker processes and raises `_Stop` in the
    main thread (a second signal while stopping is ignored). Outside the main thread: nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    stopping: list[int] = []

    def handler(signum: int, frame: Any) -> None:
        if stopping:
            return
        stopping.append(signum)
        stop_children()
        raise _Stop(signum)

    previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, old in previous.items():
            signal.signal(s, old)


# -- the session ------------------------------------------------------------------------------


class EpisodeSession:
    """The tasks of one bench or sweep run and their files under `out` (module docstring).

    Each task has a unique "key" (NAME); the session adds "marker" to each. `outputs` are
    the run's final files (results.json, ...): removed now, written by the caller at the end
    inside `finishing()`.
    """

    def __init__(
        self,
        tasks: Sequence[dict[str, Any]],
        out: str | Path,
        outputs: Sequence[str],
        resume: bool = False,
    ) -> None:
        self.out = Path(out)
        self.folder = self.out / EPISODES_DIR
        self.folder.mkdir(parents=True, exist_ok=True)
        self.outputs = [self.out / name for name in outputs]
        self.tasks = [
            {**t, "marker": str(self.folder / f".{t['key']}{MARKER_SUFFIX}")} for t in tasks
        ]
        scenarios = {spec: scenario_content(spec) for spec in {t["scenario"] for t in tasks}}
        self.hashes = [task_hash(t, scenarios) for t in self.tasks]
        self.results: list[dict[str, Any] | None] = [None] * len(self.tasks)
        self._index: dict[str, int] = {}
        self._clean()
        for path in self.outputs:
            path.unlink(missing_ok=True)
        if resume:
            self._load()
        self.resumed = self.episodes_finished  # episodes taken from an earlier run
        for i, task in enumerate(self.tasks):
            if self.results[i] is None:
                self.path(task).unlink(missing_ok=True)
                _unlink(task.get("query_log"))

    def path(self, task: dict[str, Any]) -> Path:
        return self.folder / f"{task['key']}.json"

    def _load(self) -> None:
        other: list[str] = []
        for i, task in enumerate(self.tasks):
            path = self.path(task)
            try:
                data = json.loads(path.read_text(encoding="utf-8"))
            except FileNotFoundError:
                continue
            except (OSError, ValueError):
                continue  # unreadable (a file cut short by hand): run the episode again
            if data.get("config_hash") != self.hashes[i]:
                other.append(path.name)
                continue
            if task.get("video") is not None and not Path(task["video"]).is_file():
                continue
            self.results[i] = _result_from_json(data)
        if other:
            raise InputError(
                f"--resume: {len(other)} episode file(s) in {self.folder} were written with "
                f"another configuration (e.g. {other[0]}); rerun with the same options, or "
                "without --resume to start over"
            )

    def save(self, result: dict[str, Any]) -> None:
        """Keep one finished task's result (called from the executor's progress callback)."""
        i = self._index[result["key"]]
        write_json_atomic(
            self.path(self.tasks[i]),
            {"config_hash": self.hashes[i], "result": to_jsonable(result)},
        )
        self.results[i] = _result_from_json({"result": to_jsonable(result)})

    def run(self, run_tasks: RunTasks, jobs: int, progress: Progress | None = None) -> None:
        """Run the tasks not done yet with `run_tasks` (suite.run_tasks or another executor
        with its signature), saving each as it finishes."""
        todo = [i for i, r in enumerate(self.results) if r is None]
        self._index = {self.tasks[i]["key"]: i for i in todo}

        def finished(done: int, total: int, result: dict[str, Any]) -> None:
            self.save(result)
            if progress is not None:
                progress(done, total, result)

        try:
            with stop_on_signals():
                returned = run_tasks([self.tasks[i] for i in todo], jobs, finished)
        except _Stop as stop:
            self._abandon()
            raise Interrupted(
                stop.args[0], self.episodes_finished, self.episodes, self.folder
            ) from None
        except BrokenProcessPool:
            dead = self._running()
            self._abandon()
            raise WorkerDied(dead, self.episodes_finished, self.episodes, self.folder) from None
        except BaseException:  # an error in an episode: no markers or temp files left
            self._clean()
            raise
        for result in returned:  # an executor that skipped the callback for some
            if self.results[self._index[result["key"]]] is None:
                self.save(result)

    def all_results(self) -> list[dict[str, Any]]:
        """Every task's result, in task order (after `run`), each as read back from its file."""
        missing = [t["key"] for t, r in zip(self.tasks, self.results, strict=True) if r is None]
        if missing:
            raise RuntimeError(f"no result for {', '.join(missing[:3])}")
        return list(self.results)  # type: ignore[arg-type]

    @contextlib.contextmanager
    def finishing(self) -> Iterator[None]:
        """Write the final files inside: a signal there removes whatever of them was written."""
        try:
            with stop_on_signals():
                yield
        except _Stop as stop:
            for path in self.outputs:
                path.unlink(missing_ok=True)
            self._clean()
            raise Interrupted(
                stop.args[0], self.episodes_finished, self.episodes, self.folder
            ) from None

    @property
    def episodes(self) -> int:
        """Episodes of the run: one per task."""
        return len(self.tasks)

    @property
    def episodes_finished(self) -> int:
        return sum(r is not None for r in self.results)

    def _running(self) -> list[str]:
        """The episodes whose worker died: their markers are still there."""
        return sorted(
            episode_label(p.name[1 : -len(MARKER_SUFFIX)])
            for p in self.folder.glob(f".*{MARKER_SUFFIX}")
        )

    def _abandon(self) -> None:
        """After a stop: no markers or temp files, no query log of an unfinished episode."""
        for task, result in zip(self.tasks, self.results, strict=True):
            if result is None:
                _unlink(task.get("query_log"))
        self._clean()

    def _clean(self) -> None:
        """Markers and temp files (`io.atomic_path`'s) a killed process may have left."""
        for folder in (self.out, self.folder, self.out / QUERIES_DIR):
            if not folder.is_dir():
                continue
            for path in [*folder.glob(f".*{MARKER_SUFFIX}"), *folder.glob(".*.partial-*")]:
                with contextlib.suppress(OSError):
                    path.unlink()


def _unlink(path: str | None) -> None:
    if path:
        Path(path).unlink(missing_ok=True)
