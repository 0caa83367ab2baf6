"""The social advisor: when to ask the VLM, off the control thread, and what its advice is worth.

`SocialAdvisor.observe(obs, detections, state)` is called at every control tick and returns
the current `Advice` (or None) at once, whatever the VLM is doing. Per tick, in this order:

1. Gating: the cues are the kinds of detection that pass (`person` boxes at least
   `min_person_height_px` tall, any `gesture` or `door`, all with score >= `min_score`).
2. Collect a finished query. A reply becomes advice: `parse_answer`, then the preferred
   action (eq. 3) from the linear velocity the robot had when asked. No reply within
   `query_timeout_s`, an error, or an unparseable answer is a failure (counted by kind) and
   leaves the current advice as it was.
3. Drop the advice at its time to live (`ttl_s`) or when no cue has been seen for
   `cue_lost_s` (the person is gone: no social cost).
4. Ask a new question when there are cues, none is in flight, `min_interval_s` has passed since
   the last one (`failure_backoff_s` since the last failure), and there is no advice, or it is
   older than `refresh_after_s`, or the cues changed kind since it was asked.
5. Return the advice with weight 0.5 ** (age / half_life_s).

Modes. "thread" (robots): queries run on a worker thread started ahead of time and "now" is
`obs.t`; a query that misses its timeout is abandoned (its late answer is ignored) and its
worker replaced, so a stalled VLM never blocks the next one. "simulated" (the simulator,
reproducible): the backend is called synchronously inside `observe()` at the tick the query
starts, with `VLMRequest.simulated` set, and its answer is released at the first tick with
obs.t >= t_query + reply.latency_s; a latency beyond the timeout is a timeout released at
t_query + query_timeout_s.

Imports: `vlm_social_nav.types`, the rest of `social`, and the VLM protocol and query log
(`vlm.base`, `vlm.replay`), which import nothing of `social`.
"""

from __future__ import annotations

import contextlib
import math
import queue
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from vlm_social_nav.social.answer import parse_answer
from vlm_social_nav.social.prompt import PromptConfig, build_prompt
from vlm_social_nav.social.scoring import ScoringConfig, preferred_action
from vlm_social_nav.types import (
    DETECTION_KINDS,
    Advice,
    Behavior,
    Detection,
    Observation,
    QueryEvent,
    RobotLimits,
    RobotState,
)
from vlm_social_nav.vlm.base import VLMBackend, VLMError, VLMReply, VLMRequest
from vlm_social_nav.vlm.replay import QueryLog, image_sha256, query_key

AdvisorMode = Literal["thread", "simulated"]
FAILURE_KINDS = ("timeout", "http_error", "connection_error", "unparseable", "error")


class AdvisorConfig(BaseModel):
    """Gating, timing and logging of the VLM queries."""

    model_config = ConfigDict(extra="forbid")

    min_person_height_px: float = Field(
        80.0, ge=0, description="a person counts as a cue from this box height [px] (public port)"
    )
    min_score: float = Field(0.25, ge=0, le=1, description="minimum detection confidence")
    cue_kinds: list[str] = Field(
        default_factory=lambda: list(DETECTION_KINDS),
        description="detection kinds that are social cues: any of person, gesture, door",
    )
    min_interval_s: float = Field(1.0, ge=0, description="minimum time between query starts [s]")
    failure_backoff_s: float = Field(
        2.0, ge=0, description="minimum time after a failed query before the next [s]"
    )
    refresh_after_s: float | None = Field(
        2.0,
        gt=0,
        description="ask again while the cues last once the advice is this old [s]; "
        "None: only when it expires or the cues change",
    )
    requery_on_cue_change: bool = Field(
        True, description="ask again when the set of cue kinds differs from the advice's"
    )
    query_timeout_s: float = Field(
        10.0, gt=0, description="a query without an answer after this long is a timeout [s]"
    )
    ttl_s: float = Field(5.0, gt=0, description="advice time to live after its answer [s]")
    half_life_s: float = Field(
        2.5, gt=0, description="the advice's weight halves every half_life_s of age [s]"
    )
    cue_lost_s: float = Field(
        0.5, ge=0, description="the advice ends when no cue was seen for this long [s]"
    )
    prompt: PromptConfig = Field(default_factory=PromptConfig, description="the prompt")
    scoring: ScoringConfig = Field(default_factory=ScoringConfig, description="eq. 3 tables")
    log_path: str | None = Field(
        None, description="JSONL file to append every finished query to (input of replay:)"
    )
    log_images: bool = Field(
        False, description="also save each queried frame as PNG beside the log"
    )

    @model_validator(mode="after")
    def _check(self) -> AdvisorConfig:
        bad = [k for k in self.cue_kinds if k not in DETECTION_KINDS]
        if bad:
            raise ValueError(
                f"AdvisorConfig.cue_kinds has {bad}; allowed are {list(DETECTION_KINDS)}"
            )
        return self


@dataclass
class _Query:
    """One question in flight. The worker thread fills `reply`/`error` and sets `done`."""

    t_start: float
    prompt: str
    v_t: float
    cues: frozenset[str]
    request: VLMRequest
    done: threading.Event = field(default_factory=threading.Event)
    reply: VLMReply | None = None
    error: BaseException | None = None
    release_t: float = math.inf  # simulated mode: when the outcome becomes visible
    image_hash: str | None = None  # for the query log, computed by the worker
    behavior: Behavior | None = None  # the parsed reply, parsed by the worker


@dataclass
class _Current:
    """The advice in force."""

    behavior: Behavior
    answer: str
    issued_at: float
    latency_s: float | None
    v_h: float
    w_h: float
    cues: frozenset[str]


class _Worker:
    """A daemon thread that runs the queries handed to it; handing one over never waits.

    Started once, ahead of the first query (starting a thread waits for it to run). A worker
    stuck in a query past its timeout is retired: it ends after that query, and a new worker
    takes the next one, so a stalled VLM never holds up the following queries.
    """

    def __init__(self, run: Callable[[_Query], None]) -> None:
        self._inbox: queue.SimpleQueue[_Query | None] = queue.SimpleQueue()
        self._run = run
        self._thread = threading.Thread(target=self._loop, name="vsn-vlm-worker", daemon=True)
        self._thread.start()

    def submit(self, query: _Query) -> None:
        self._inbox.put(query)

    def retire(self) -> None:
        self._inbox.put(None)

    def _loop(self) -> None:
        while (query := self._inbox.get()) is not None:
            self._run(query)


def cue_kinds(detections: Sequence[Detection], config: AdvisorConfig) -> frozenset[str]:
    """The kinds of social cue among the detections (step 1 of the module docstring)."""
    kinds = set()
    for d in detections:
        if d.kind not in config.cue_kinds or d.score < config.min_score:
            continue
        if d.kind == "person" and d.height < config.min_person_height_px:
            continue
        kinds.add(d.kind)
    return frozenset(kinds)


def advice_weight(age: float, half_life_s: float) -> float:
    """Exponential decay: 1 when fresh, 0.5 after one half-life."""
    return float(0.5 ** (max(age, 0.0) / half_life_s))


def _percentile(values: list[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if values else None


class SocialAdvisor:
    """Non-blocking VLM advice for the planner's social critic; see the module docstring."""

    def __init__(
        self,
        backend: VLMBackend,
        config: AdvisorConfig | None = None,
        limits: RobotLimits | None = None,
        mode: AdvisorMode = "thread",
    ) -> None:
        if mode not in ("thread", "simulated"):
            raise ValueError(f"SocialAdvisor mode={mode!r}: allowed are 'thread', 'simulated'")
        self.backend = backend
        self.config = config or AdvisorConfig()
        self.limits = limits or RobotLimits()
        self.mode: AdvisorMode = mode
        self._rules = self.config.prompt.rule_lines()
        self._log: QueryLog | None = None
        if self.config.log_path:
            self._log = QueryLog(self.config.log_path, self.config.log_images)
        self._worker: _Worker | None = None
        self.reset()

    # -- state -------------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the advice, the query in flight (abandoned), the statistics and the events."""
        self._log_in_flight()
        if getattr(self, "_query", None) is not None:
            self._retire_worker()  # it may be stuck in the abandoned query
        if self.mode == "thread" and self._worker is None:
            self._worker = _Worker(self._run_query)
        self._query: _Query | None = None
        self._current: _Current | None = None
        self._last_query_t = -math.inf
        self._last_failure_t = -math.inf
        self._last_cue_t = -math.inf
        self._events: list[QueryEvent] = []
        self._queries = 0
        self._answered = 0
        self._failures = dict.fromkeys(FAILURE_KINDS, 0)
        self._latencies: list[float] = []
        self._ticks = 0
        self._active_ticks = 0

    def close(self) -> None:
        """Flush the query log. A query still in flight is abandoned (and logged as such)."""
        self._log_in_flight()
        self._query = None
        self._retire_worker()
        if self._log is not None:
            self._log.close()
            self._log = None

    # -- the control tick --------------------------------------------------------------------
    def observe(
        self, obs: Observation, detections: Sequence[Detection], state: RobotState | None = None
    ) -> Advice | None:
        """The advice for this tick; never waits for the VLM."""
        t = float(obs.t)
        state = state or obs.state
        cues = cue_kinds(detections, self.config)
        if cues:
            self._last_cue_t = t
        self._ticks += 1

        self._collect(t)
        self._expire(t)
        if cues and self._should_ask(t, cues):
            self._ask(t, obs, state, cues)
            self._collect(t)  # simulated mode: an instant answer is usable at once

        current = self._current
        if current is None:
            return None
        self._active_ticks += 1
        age = t - current.issued_at
        return Advice(
            v_h=current.v_h,
            w_h=current.w_h,
            weight=advice_weight(age, self.config.half_life_s),
            behavior=current.behavior,
            answer=current.answer,
            issued_at=current.issued_at,
            age=age,
            latency_s=current.latency_s,
        )

    def _should_ask(self, t: float, cues: frozenset[str]) -> bool:
        c = self.config
        if self._query is not None:
            return False
        if t - self._last_query_t < c.min_interval_s or t - self._last_failure_t < (
            c.failure_backoff_s
        ):
            return False
        current = self._current
        if current is None:
            return True
        if c.refresh_after_s is not None and t - current.issued_at >= c.refresh_after_s:
            return True
        return c.requery_on_cue_change and cues != current.cues

    def _expire(self, t: float) -> None:
        current = self._current
        if current is None:
            return
        if t - current.issued_at >= self.config.ttl_s:
            self._current = None
            self._events.append(QueryEvent(t=t, event="advice_expired"))
        elif t - self._last_cue_t > self.config.cue_lost_s:
            self._current = None
            self._events.append(QueryEvent(t=t, event="advice_dropped", reason="cues_gone"))

    # -- asking ------------------------------------------------------------------------------
    def _ask(self, t: float, obs: Observation, state: RobotState, cues: frozenset[str]) -> None:
        prompt = build_prompt(state.v, state.w, self.config.prompt, rules=self._rules)
        request = VLMRequest(
            prompt=prompt,
            image=obs.image(),
            scene=obs.scene,
            simulated=self.mode == "simulated",
        )
        query = _Query(t_start=t, prompt=prompt, v_t=state.v, cues=cues, request=request)
        self._query = query
        self._last_query_t = t
        self._queries += 1
        self._events.append(
            QueryEvent(t=t, event="query_started", cues=tuple(sorted(cues)), v=state.v, w=state.w)
        )
        if self.mode == "simulated":
            self._run_query(query)
            self._schedule_release(query)
        else:
            if self._worker is None:  # only after close()
                self._worker = _Worker(self._run_query)
            self._worker.submit(query)

    def _retire_worker(self) -> None:
        if self._worker is not None:
            self._worker.retire()
            self._worker = None

    def _run_query(self, query: _Query) -> None:
        """Runs on the worker thread (thread mode) or inline (simulated mode)."""
        if self._log is not None:  # hash the frame here, not on the control thread
            query.image_hash = image_sha256(query.request.image)
        try:
            query.reply = self.backend.query(query.request)
            query.behavior = parse_answer(query.reply.text)  # off the control thread
        except Exception as exc:  # any backend failure is a failed query, never a crash
            query.error = exc
        query.done.set()

    def _schedule_release(self, query: _Query) -> None:
        if query.reply is not None:
            latency = query.reply.latency_s
        else:
            latency = float(getattr(query.error, "latency_s", 0.0) or 0.0)
        query.release_t = query.t_start + min(latency, self.config.query_timeout_s)

    # -- collecting --------------------------------------------------------------------------
    def _collect(self, t: float) -> None:
        query = self._query
        if query is None:
            return
        timeout = self.config.query_timeout_s
        if self.mode == "simulated":
            if t < query.release_t:
                return
            if query.reply is not None and query.reply.latency_s > timeout:
                self._finish_failed(
                    query,
                    query.t_start + timeout,
                    "timeout",
                    f"no answer within {timeout:g} s (latency {query.reply.latency_s:g} s)",
                )
            else:
                self._finish(query, query.release_t)
            return
        if query.done.is_set():
            self._finish(query, t)
        elif t - query.t_start > timeout:
            self._finish_failed(query, t, "timeout", f"no answer within {timeout:g} s")
            self._retire_worker()
            self._worker = _Worker(self._run_query)

    def _finish(self, query: _Query, t_done: float) -> None:
        if query.error is not None:
            error = query.error
            kind = error.kind if isinstance(error, VLMError) else "error"
            kind = kind if kind in FAILURE_KINDS else "error"
            message = str(error).splitlines()[0] if str(error) else type(error).__name__
            self._finish_failed(query, t_done, kind, message)
            return
        reply = query.reply
        assert reply is not None
        self._latencies.append(reply.latency_s)
        behavior = query.behavior
        if behavior is None:
            self._finish_failed(query, t_done, "unparseable", "no single 'Move X with Y' answer")
            return
        v_h, w_h = preferred_action(behavior, query.v_t, self.limits, self.config.scoring)
        self._current = _Current(
            behavior, reply.text, t_done, reply.latency_s, v_h, w_h, query.cues
        )
        self._query = None
        self._answered += 1
        self._events.append(
            QueryEvent(
                t=t_done,
                event="query_answered",
                t_start=query.t_start,
                answer=reply.text,
                behavior=behavior,
                v_h=v_h,
                w_h=w_h,
                latency_s=reply.latency_s,
            )
        )
        self._write_log(query, t_done, behavior, None, None)

    def _finish_failed(self, query: _Query, t_done: float, kind: str, message: str) -> None:
        self._query = None
        self._last_failure_t = t_done
        self._failures[kind] += 1
        reply = query.reply
        self._events.append(
            QueryEvent(
                t=t_done,
                event="query_failed",
                t_start=query.t_start,
                kind=kind,
                message=message,
                answer=None if reply is None else reply.text,
                latency_s=None if reply is None else reply.latency_s,
            )
        )
        self._write_log(query, t_done, None, kind, message)

    def _write_log(
        self,
        query: _Query,
        t_done: float,
        behavior: Behavior | None,
        kind: str | None,
        message: str | None,
    ) -> None:
        if self._log is None:
            return
        # The worker hashed the frame (unless it was cut off first); the log's own thread
        # writes the file.
        image_hash = query.image_hash
        if image_hash is None and query.request.image is not None:
            image_hash = image_sha256(query.request.image)
        reply = query.reply
        latency = reply.latency_s if reply is not None else None
        if latency is None and query.error is not None:
            latency = getattr(query.error, "latency_s", None)
        if latency is not None and not math.isfinite(latency):
            latency = None
        record = {
            "t": query.t_start,
            "t_done": t_done,
            "backend": getattr(self.backend, "name", type(self.backend).__name__),
            "prompt": query.prompt,
            "image_sha256": image_hash,
            "image_file": self._log.image_file(image_hash),
            "key": query_key(query.prompt, image_hash),
            "answer": reply.text if reply is not None else None,
            "behavior": None
            if behavior is None
            else {"direction": behavior.direction, "speed": behavior.speed},
            "latency_s": latency,
            "error": kind,
            "message": message,
        }
        with contextlib.suppress(Exception):  # the log must never stop the robot
            self._log.write(record, query.request.image)

    def _log_in_flight(self) -> None:
        """Log a query cut off by reset() or close(), so that a replay asks it too.

        In simulated mode its answer is already known and is logged with it.
        """
        query = getattr(self, "_query", None)
        if query is not None:
            t_end = query.release_t if math.isfinite(query.release_t) else query.t_start
            self._write_log(query, t_end, None, "in_flight", "cut off by reset() or close()")

    # -- reporting ---------------------------------------------------------------------------
    def drain_events(self) -> list[QueryEvent]:
        """The query and advice events since the last call (`QueryEvent.to_dict` for JSON)."""
        events, self._events = self._events, []
        return events

    def stats(self) -> dict[str, Any]:
        """Counts, failures by kind, latency percentiles and the fraction of advised ticks."""
        return {
            "queries": self._queries,
            "answered": self._answered,
            "failures": dict(self._failures),
            "in_flight": self._query is not None,
            "latency_p50_s": _percentile(self._latencies, 50),
            "latency_p95_s": _percentile(self._latencies, 95),
            "ticks": self._ticks,
            "active_fraction": self._active_ticks / self._ticks if self._ticks else 0.0,
        }
