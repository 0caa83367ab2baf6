"""The JSONL query log and the `replay:FILE.jsonl` backend that answers from it.

The advisor (`social.advisor`, `AdvisorConfig.log_path`) appends one JSON object per finished
query (as queries finish: with the fast layer's two queries in flight a later one can finish
first; `replay:` reads the records in the order the queries were started, by `t`):

    {"t": 12.3,                  # clock time the query was started [s] (obs.t)
     "t_done": 15.1,             # clock time it was answered or given up [s]
     "backend": "openai:gpt-4o", # the backend's name
     "prompt": "Task: ...",      # the exact prompt
     "image_sha256": "ab12...",  # image_sha256() of the frame, null without a camera
     "image_file": null,         # "<sha256>.png" beside the log when images are logged
     "key": "cd34...",           # query_key(prompt, image_sha256)
     "answer": "Move right with slow down",   # raw text, null when none came back
                                 # (cut to AdvisorConfig.max_answer_chars, secrets redacted)
     "dropped_chars": 0,         # characters of the answer cut by the caps
     "behavior": {"direction": "right", "speed": "slow down"},   # or null
     "latency_s": 2.8,           # the backend's reported latency [s], null when unknown
     "error": null,              # null, or a failure kind: timeout, http_error,
                                 # connection_error, unparseable, error, or in_flight
                                 # (cut off by the advisor's reset() or close())
     "message": null}            # the failure's one-line message (never an API key)

`replay:` answers deterministically. With `match="key"` (the default) each query is looked up
by `key` = sha256 of the prompt and the image hash, and successive queries with the same key
get that key's records in their logged order (the last one repeats when they run out), so a
re-run that asks the same questions gets the same answers whatever the order, and a query the
log never saw is a `ReplayMissError` error. With `match="order"` the records are returned in file
order, whatever the question (for re-runs whose frames differ in the last bit, e.g. rendered
on another GPU). Each answer comes back with its logged latency: reported, not slept, on
simulated time; slept only with `realtime=True` on a real clock. A logged failure without an
answer is raised again as the same kind of `VLMError`.

`replay:DIR` names a folder of logs, one per episode: `vsn bench` and `vsn sweep` write
OUT/queries/SCENARIO__POLICY__SEED.jsonl for a non-deterministic VLM, and given `--vlm
replay:OUT` (or `replay:OUT/queries`) each episode replays its own (`episode_log`).
"""

from __future__ import annotations

import hashlib
import json
import os
import queue
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ConfigDict, Field, ValidationError

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.io import InputError, atomic_path, format_validation_error
from vlm_social_nav.vlm.base import (
    VLMConnectionError,
    VLMError,
    VLMHTTPError,
    VLMReply,
    VLMRequest,
    VLMTimeout,
    register_backend,
)


class ReplayMissError(VLMError):
    """The replay log holds no answer for this question."""

    kind = "replay_miss"


ERRORS_BY_KIND: dict[str, type[VLMError]] = {
    "timeout": VLMTimeout,
    "http_error": VLMHTTPError,
    "connection_error": VLMConnectionError,
    "replay_miss": ReplayMissError,
}


def image_sha256(image: np.ndarray | None) -> str | None:
    """A hash of the frame's shape, dtype and pixels (independent of any file encoding)."""
    if image is None:
        return None
    array = np.ascontiguousarray(image)
    digest = hashlib.sha256(f"{array.shape}|{array.dtype}|".encode())
    digest.update(memoryview(array).cast("B"))
    return digest.hexdigest()


def query_key(prompt: str, image_hash: str | None) -> str:
    """The replay key of a question: sha256 of the prompt and the image hash."""
    return hashlib.sha256(f"{prompt}\n{image_hash or 'no-image'}".encode()).hexdigest()


def _write_png(path: Path, image: np.ndarray) -> None:
    import imageio.v3 as iio

    if path.exists():
        return
    with atomic_path(path) as tmp:
        iio.imwrite(tmp, np.asarray(image, dtype=np.uint8), extension=".png")


class QueryLog:
    """Appends query records to a JSONL file from a writer thread, so callers never wait on disk.

    Each record is one line written whole and flushed; `images=True` also saves each frame once
    as `<log stem>.images/<sha256>.png` (written to a temp file, then renamed).
    """

    def __init__(self, path: str | os.PathLike[str], images: bool = False) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.image_dir = self.path.with_name(f"{self.path.stem}.images") if images else None
        if self.image_dir is not None:
            self.image_dir.mkdir(parents=True, exist_ok=True)
        self._queue: queue.Queue[tuple[dict[str, Any], np.ndarray | None] | None] = queue.Queue()
        self._file = self.path.open("a", encoding="utf-8")
        self._thread = threading.Thread(target=self._run, name="vsn-query-log", daemon=True)
        self._thread.start()

    def image_file(self, image_hash: str | None) -> str | None:
        """The file name an image will have (relative to the log's folder), or None."""
        if self.image_dir is None or image_hash is None:
            return None
        return f"{self.image_dir.name}/{image_hash}.png"

    def write(self, record: dict[str, Any], image: np.ndarray | None = None) -> None:
        """Queue one record (and its frame when images are logged); returns at once."""
        self._queue.put((record, image if self.image_dir is not None else None))

    def _run(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                return
            record, image = item
            if image is not None and record.get("image_file"):
                try:
                    _write_png(self.path.parent / record["image_file"], image)
                except Exception as exc:  # a full disk must not stop the log
                    record = {**record, "image_file": None, "image_error": str(exc)}
            self._file.write(json.dumps(record, allow_nan=False, default=str) + "\n")
            self._file.flush()

    def close(self) -> None:
        """Write everything queued, then close the file."""
        if self._thread.is_alive():
            self._queue.put(None)
            self._thread.join()
        self._file.close()


class ReplayRecord(FiniteModel):
    """The fields of a query record that replay reads (the others are kept as they are)."""

    model_config = ConfigDict(extra="allow")

    key: str = Field(description="query_key(prompt, image_sha256)")
    answer: str | None = Field(description="the raw answer text, null when none came back")
    latency_s: float | None = Field(None, ge=0.0, description="reported latency [s], or null")
    error: str | None = Field(None, description="the failure kind, or null")
    message: str | None = Field(None, description="the failure's one-line message, or null")


def read_log(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The records of a query log; a truncated last line (a crash mid-write) is skipped.

    Every other line must be one JSON object with the `ReplayRecord` fields (finite numbers);
    InputError naming the file, the line number and the field otherwise."""
    path = Path(path)
    try:
        lines = path.read_bytes().splitlines()
    except OSError as exc:
        raise InputError(
            f"replay log {str(path)!r} cannot be read: {exc.strerror or exc}"
        ) from None
    records = []
    for number, raw in enumerate(lines, start=1):
        where = f"replay log {str(path)!r} line {number}"
        if not raw.strip():
            continue
        try:
            record = json.loads(raw.decode("utf-8"))
        except UnicodeDecodeError:
            raise InputError(f"{where}: not UTF-8 text") from None
        except (json.JSONDecodeError, RecursionError):
            if number == len(lines):
                break
            raise InputError(f"{where}: not valid JSON (or nested too deeply)") from None
        if not isinstance(record, dict):
            raise InputError(
                f"{where}: expected a JSON object (a query record), got {type(record).__name__}"
            )
        missing = [name for name in ("key", "answer") if name not in record]
        if missing:
            raise InputError(
                f"{where}: field '{missing[0]}': required field is missing (a query record "
                "needs the fields 'key' and 'answer', see vlm_social_nav.vlm.replay)"
            )
        try:
            ReplayRecord.model_validate(record)
        except ValidationError as exc:
            raise InputError(format_validation_error(where, exc, ReplayRecord)) from None
        records.append(record)
    return records


def start_order(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The records in the order their queries were started (`t`, file order for ties); a log
    whose records do not all have a numeric `t` is kept in file order."""
    if all(
        isinstance(r.get("t"), int | float) and not isinstance(r.get("t"), bool) for r in records
    ):
        return sorted(records, key=lambda r: float(r["t"]))
    return records


class ReplayVLM:
    """Answers from a query log, deterministically (see the module docstring)."""

    def __init__(self, path: str, match: str = "key", realtime: bool = False) -> None:
        if match not in ("key", "order"):
            raise ValueError(f"replay option match={match!r}: allowed are 'key', 'order'")
        self.name = f"replay:{path}"
        self.match = match
        self.realtime = realtime
        self.records = start_order(read_log(path))
        self._by_key: dict[str, list[dict[str, Any]]] = {}
        for record in self.records:
            self._by_key.setdefault(record["key"], []).append(record)
        self._used: dict[str, int] = {}
        self._lock = threading.Lock()

    def _next_record(self, key: str) -> dict[str, Any]:
        with self._lock:
            bucket = "" if self.match == "order" else key
            records = self.records if self.match == "order" else self._by_key.get(key)
            if not records:
                raise ReplayMissError(
                    f"{self.name}: no recorded answer for this prompt and image (key {key[:12]})"
                )
            index = self._used.get(bucket, 0)
            self._used[bucket] = index + 1
            return records[min(index, len(records) - 1)]

    def query(self, request: VLMRequest) -> VLMReply:
        record = self._next_record(query_key(request.prompt, image_sha256(request.image)))
        latency = float(record.get("latency_s") or 0.0)
        if self.realtime and not request.simulated:
            time.sleep(latency)
        if record.get("answer") is None:
            error = ERRORS_BY_KIND.get(str(record.get("error")), VLMError)(
                f"replayed failure: {record.get('message') or record.get('error')}"
            )
            error.latency_s = latency  # type: ignore[attr-defined]
            raise error
        dropped = int(record.get("dropped_chars") or 0)
        return VLMReply(text=str(record["answer"]), latency_s=latency, dropped_chars=dropped)


def episode_log_name(scenario: str, policy: str, seed: int) -> str:
    """The file name of one episode's query log in a bench's OUT/queries folder."""
    return f"{scenario}__{policy}__{seed}.jsonl"


def episode_log(folder: str | os.PathLike[str], name: str) -> Path:
    """The query log of episode `name` (`episode_log_name`, without its suffix or with) in a
    replay folder: FOLDER/NAME.jsonl, else FOLDER/queries/NAME.jsonl (FOLDER is then a bench's
    OUT), else FOLDER/queries.jsonl (a `vsn run` OUT). ValueError naming what was looked for
    when none exists."""
    folder = Path(folder)
    stem = name.removesuffix(".jsonl")
    candidates = [folder / f"{stem}.jsonl", folder / "queries" / f"{stem}.jsonl"]
    candidates.append(folder / "queries.jsonl")
    for path in candidates:
        if path.is_file():
            return path
    raise ValueError(
        f"replay:{folder}: no query log for episode {stem} "
        f"(looked for {', '.join(str(c) for c in candidates)})"
    )


def resolve_replay_spec(spec: str, name: str) -> str:
    """`replay:DIR` -> `replay:DIR/<the episode's log>` (`episode_log`); any other spec as is."""
    scheme, _, arg = spec.partition(":")
    if scheme != "replay" or not arg or not Path(arg).is_dir():
        return spec
    return f"replay:{episode_log(arg, name)}"


@register_backend("replay", deterministic=True)
def make_replay(arg: str, match: str = "key", realtime: bool = False) -> ReplayVLM:
    """`replay:FILE.jsonl`: a query log written by the advisor."""
    if not arg:
        raise ValueError("VLM spec 'replay:FILE.jsonl' needs the path of a query log")
    if Path(arg).is_dir():
        raise ValueError(
            f"replay:{arg} is a folder: `vsn bench`, `vsn sweep` and `vsn run` pick each "
            "episode's log in it (SCENARIO__POLICY__SEED.jsonl); elsewhere give one log file"
        )
    if not Path(arg).is_file():
        raise ValueError(f"replay log {arg!r} not found")
    return ReplayVLM(arg, match=match, realtime=realtime)
