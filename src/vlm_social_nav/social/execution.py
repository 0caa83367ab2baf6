"""How the advisor's queries run: two strategies behind one small protocol.

- `ThreadExecution` (robots): a query runs on a worker thread started ahead of time; "now" is
  `obs.t`. A query that misses its timeout is abandoned (its late answer is ignored) and its
  worker replaced, so a stalled VLM never blocks the next one.
- `SimulatedExecution` (the simulator, reproducible): the backend is called synchronously at
  the tick the query starts (`VLMRequest.simulated` is set) and its outcome is released at the
  first tick with t >= t_start + latency; a latency beyond the timeout is a timeout released
  at t_start + timeout.

The advisor hands a `Query` to `submit()` and asks `poll(query, t)` every tick; `poll` says
when and how the query finished (`Done`), or None while it has not.
"""

from __future__ import annotations

import math
import queue
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

from vlm_social_nav.social.answer import parse_answer
from vlm_social_nav.types import Behavior
from vlm_social_nav.vlm.base import (
    DEFAULT_MAX_ANSWER_CHARS,
    VLMBackend,
    VLMReply,
    VLMRequest,
    bound_reply,
)
from vlm_social_nav.vlm.replay import image_sha256


@dataclass
class Query:
    """One question in flight. The worker thread fills `reply`/`error` and sets `done`."""

    t_start: float
    prompt: str
    v_t: float
    cues: frozenset[str]
    request: VLMRequest
    done: threading.Event = field(default_factory=threading.Event)
    reply: VLMReply | None = None
    error: BaseException | None = None
    release_t: float = math.inf  # simulated: when the outcome becomes visible
    image_hash: str | None = None  # for the query log, computed by the worker
    behavior: Behavior | None = None  # the parsed reply, parsed by the worker
    urgency: int = 0  # of the cues when asked (social.reflexes.CUE_URGENCY, the rules')
    superseded: bool = False  # a newer, more urgent query was asked: its answer is dropped


@dataclass(frozen=True)
class Done:
    """A query's outcome became visible at `t`; `timeout` is its message if it timed out."""

    t: float
    timeout: str | None = None


def run_query(
    query: Query,
    backend: VLMBackend,
    hash_image: bool,
    max_answer_chars: int = DEFAULT_MAX_ANSWER_CHARS,
) -> None:
    """Ask the backend and parse its answer, off the control thread (thread mode) or inline.

    The reply is redacted and cut to `max_answer_chars` (`vlm.base.bound_reply`) before it is
    parsed, so nothing downstream (advice, events, records, the query log) holds more.
    """
    if hash_image:  # for the query log: hashed here, not on the control thread
        query.image_hash = image_sha256(query.request.image)
    try:
        query.reply = bound_reply(backend.query(query.request), max_answer_chars)
        query.behavior = parse_answer(query.reply.text)
    except Exception as exc:  # any backend failure is a failed query, never a crash
        query.error = exc
    query.done.set()


class Execution(Protocol):
    """Where and when a query runs; see the module docstring."""

    simulated: bool  # sets VLMRequest.simulated

    def submit(self, query: Query) -> None:
        """Start the query; never waits for the VLM (thread mode)."""
        ...

    def poll(self, query: Query, t: float) -> Done | None:
        """The query's outcome at time t, or None while it is not visible yet."""
        ...

    def reset(self, abandon: bool) -> None:
        """Be ready for the next query; `abandon`: the query in flight is dropped, its late
        answer must reach nobody."""
        ...

    def close(self) -> None:
        """Stop for good (a later `submit` starts afresh)."""
        ...


class _Worker:
    """A daemon thread that runs the queries handed to it; handing one over never waits.

    Started once, ahead of the first query (starting a thread waits for it to run). A worker
    stuck in a query past its timeout is retired: it ends after that query, and a new worker
    takes the next one.
    """

    def __init__(self, run: Callable[[Query], None]) -> None:
        self._inbox: queue.SimpleQueue[Query | None] = queue.SimpleQueue()
        self._run = run
        self._thread = threading.Thread(target=self._loop, name="vsn-vlm-worker", daemon=True)
        self._thread.start()

    def submit(self, query: Query) -> None:
        self._inbox.put(query)

    def retire(self) -> None:
        self._inbox.put(None)

    def _loop(self) -> None:
        while (query := self._inbox.get()) is not None:
            self._run(query)


class ThreadExecution:
    """Queries on worker threads, timed by the caller's clock; see the module docstring.

    `workers` threads are started ahead of time, one per query that may be in flight at once
    (the advisor's `max_in_flight` with reflexes, else 1); a query goes to an idle one.
    """

    simulated = False

    def __init__(self, run: Callable[[Query], None], timeout_s: float, workers: int = 1) -> None:
        self._run = run
        self.timeout_s = timeout_s
        self._workers = max(1, int(workers))
        self._idle: list[_Worker] = [_Worker(run) for _ in range(self._workers)]
        self._busy: dict[int, _Worker] = {}  # id(query) -> its worker
        self._closed = False

    def submit(self, query: Query) -> None:
        if self._closed:  # only after close()
            self._idle = [_Worker(self._run) for _ in range(self._workers)]
            self._closed = False
        # an idle worker, or a new one (the advisor bounds how many are in flight)
        worker = self._idle.pop() if self._idle else _Worker(self._run)
        self._busy[id(query)] = worker
        worker.submit(query)

    def poll(self, query: Query, t: float) -> Done | None:
        if query.done.is_set():
            self._release(query, retire=False)
            return Done(t)
        if t - query.t_start > self.timeout_s:
            self._release(query, retire=True)  # it may stay stuck in this query
            return Done(t, timeout=f"no answer within {self.timeout_s:g} s")
        return None

    def reset(self, abandon: bool) -> None:
        if abandon or self._closed:
            self.close()
            self._idle = [_Worker(self._run) for _ in range(self._workers)]
            self._closed = False

    def close(self) -> None:
        for worker in (*self._idle, *self._busy.values()):
            worker.retire()
        self._idle, self._busy = [], {}
        self._closed = True

    def _release(self, query: Query, retire: bool) -> None:
        worker = self._busy.pop(id(query), None)
        if worker is None:
            return
        if retire:
            worker.retire()
            worker = _Worker(self._run)
        if len(self._idle) < self._workers:
            self._idle.append(worker)
        else:
            worker.retire()


class SimulatedExecution:
    """Queries answered inline, released at their reported latency; see the module docstring."""

    simulated = True

    def __init__(self, run: Callable[[Query], None], timeout_s: float) -> None:
        self._run = run
        self.timeout_s = timeout_s

    def submit(self, query: Query) -> None:
        self._run(query)
        if query.reply is not None:
            latency = query.reply.latency_s
        else:
            latency = float(getattr(query.error, "latency_s", 0.0) or 0.0)
        query.release_t = query.t_start + min(latency, self.timeout_s)

    def poll(self, query: Query, t: float) -> Done | None:
        if t < query.release_t:
            return None
        reply = query.reply
        if reply is not None and reply.latency_s > self.timeout_s:
            message = f"no answer within {self.timeout_s:g} s (latency {reply.latency_s:g} s)"
            return Done(query.t_start + self.timeout_s, timeout=message)
        return Done(query.release_t)

    def reset(self, abandon: bool) -> None:
        pass  # nothing runs in the background

    def close(self) -> None:
        pass
