"""The social advisor: when to ask the VLM, off the control thread, and what its advice is worth.

`SocialAdvisor.observe(obs, detections, state, people)` is called at every control tick and
returns the current `Advice` (or None) at once, whatever the VLM is doing. Per tick, in this
order:

1. Gating: the cues are the kinds of detection that pass (`person` boxes at least
   `min_person_height_px` tall, any `gesture` or `door`, all with score >= `min_score`), and,
   beyond the paper, a `person` cue while a tracked person (`people`, from the lidar) is within
   `track_cue_range` of the robot, in the camera's view or not: the advice about a person who
   walks beside or behind the robot outlives the camera's view, with its TTL and decay.
2. Collect a finished query. A reply becomes advice: `parse_answer`, then the preferred
   action (eq. 3) from the linear velocity the robot had when asked. No reply within
   `query_timeout_s`, an error, or an unparseable answer is a failure (counted by kind) and
   leaves the current advice as it was.
3. Drop the advice at its time to live (`ttl_s`) or when no cue has been seen for
   `cue_lost_s` (the person is gone: no social cost).
4. Ask a new question when there are cues, none is in flight, `min_interval_s` has passed since
   the last one (`failure_backoff_s` since the last failure), and there is no advice, or it is
   older than `refresh_after_s`, or the cues changed kind since it was asked. The camera
   frame goes with the question only when the backend reads it (`vlm.base.reads_image`: the
   oracle does not) or the query log keeps it; otherwise the simulator renders nothing.
5. Return the advice with weight 0.5 ** (age / half_life_s).

The fast layer (beyond the paper; `reflexes`, on by default; `reflexes=False` runs exactly the
steps above, the paper's advisor):

- Reflexes (`social.reflexes`): each tick every rule in `reflex_rules` checks its cue; the
  acting reflex (of those active, the one asking the lowest preferred speed: a stop is the
  safe side) is returned as an `Advice` with source "reflex:NAME", weight 1, its preferred
  action computed by eq. 3 from the speed at the cue's onset, while no VLM advice is in force,
  or (a rule with `overrides_vlm`, the default) while the advice in force was asked before
  the cue appeared. A VLM answer to a question asked after the onset always wins.
- Pre-emption: a tick whose urgency (the cue kinds' and the firing rules', gesture 3 >
  approach 2 > door 1 > person 0) is above that of every query in flight starts a query at
  once (no `min_interval_s` wait), while fewer than `max_in_flight` are in flight; the older
  ones are superseded: their answers are dropped when they arrive (event
  `query_superseded`, query log error "superseded"; a failed one counts as its failure). An
  answer from a query older than the advice in force is dropped the same way (a newer answer
  always wins).
- Eq. 3's v_t is `scoring.velocity_at`: the speed when the answer arrives (default with
  reflexes) or when the question was asked (the paper; the default without).
- An answer's DIRECTION is `scoring.heading`: against the way to the goal ("path", default with
  reflexes: "straight" means on along the way, so a "left" followed by "straight"s cannot hold
  the robot on a course into a wall) or the robot's own turn rate (the paper; without).

Modes. "thread" (robots) and "simulated" (the simulator, reproducible) are two strategies of
`social.execution` (`ThreadExecution`, `SimulatedExecution`): where the backend runs and when
its outcome becomes visible. Everything above is the same in both. The JSONL query log is
`social.querylog`.

Imports: `vlm_social_nav.types`, the rest of `social`, and the VLM protocol and query log
(`vlm.base`, `vlm.replay`), which import nothing of `social`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any, Literal

import numpy as np
from pydantic import ConfigDict, Field, model_validator

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.secrets import redact
from vlm_social_nav.social.execution import (
    Execution,
    Query,
    SimulatedExecution,
    ThreadExecution,
    run_query,
)
from vlm_social_nav.social.prompt import PromptConfig, build_prompt, describe_people
from vlm_social_nav.social.querylog import AdvisorQueryLog
from vlm_social_nav.social.reflexes import (
    CUE_URGENCY,
    DEFAULT_REFLEXES,
    ReflexContext,
    ReflexRule,
    make_reflexes,
)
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
    TrackedPerson,
)
from vlm_social_nav.vlm.base import (
    DEFAULT_MAX_ANSWER_CHARS,
    VLMBackend,
    VLMError,
    VLMRequest,
    reads_image,
)

AdvisorMode = Literal["thread", "simulated"]
FAILURE_KINDS = ("timeout", "http_error", "connection_error", "unparseable", "error")


class AdvisorConfig(FiniteModel):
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
    max_answer_chars: int = Field(
        DEFAULT_MAX_ANSWER_CHARS,
        ge=64,
        description="answer text kept for parsing, logs and records; the rest is dropped and "
        "counted (VLMReply.dropped_chars) [characters]",
    )
    ttl_s: float = Field(5.0, gt=0, description="advice time to live after its answer [s]")
    half_life_s: float = Field(
        2.5, gt=0, description="the advice's weight halves every half_life_s of age [s]"
    )
    cue_lost_s: float = Field(
        0.5, ge=0, description="the advice ends when no cue was seen for this long [s]"
    )
    track_cue_range: float | None = Field(
        3.0,
        gt=0,
        description="a tracked person this close to the robot is a 'person' cue, in the "
        "camera's view or not (beyond the paper) [m]; None: camera cues only (the paper)",
    )
    reflexes: bool = Field(
        True,
        description="the fast layer (beyond the paper; default on): reflexes, pre-emption, "
        "eq. 3 at the answer's arrival, directions against the way; False: the paper's "
        "advisor exactly",
    )
    reflex_rules: dict[str, dict[str, Any]] = Field(
        default_factory=lambda: {k: dict(v) for k, v in DEFAULT_REFLEXES.items()},
        description="the reflex rules (social.reflexes): name -> mapping of its config's "
        "fields; default gesture, approach, door with their defaults",
    )
    max_in_flight: int = Field(
        2, ge=1, le=8, description="at most this many queries in flight (with reflexes)"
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
        make_reflexes(self.reflex_rules, "AdvisorConfig.reflex_rules")
        return self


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
    t_start: float = -math.inf  # when its query started [s]


@dataclass
class _Reflex:
    """A reflex rule's cue: since when it fires, when it was last seen, its preferred action."""

    rule: ReflexRule
    onset: float
    last_seen: float
    v_h: float
    w_h: float


def reflex_acts(reflex: _Reflex, current: _Current | None) -> bool:
    """Whether the reflex, rather than the advice in force, guides this tick: with no advice;
    over advice asked before its cue appeared (`overrides_vlm`); and, for a `firm` rule, over
    any answer asking more speed than the reflex does (v_h higher)."""
    if current is None:
        return True
    config = reflex.rule.config
    if config.overrides_vlm and current.t_start < reflex.onset:
        return True
    return config.firm and current.v_h > reflex.v_h


@dataclass
class QueryStats:
    """What `SocialAdvisor.stats()` reports, counted since the last reset."""

    queries: int = 0
    answered: int = 0
    failures: dict[str, int] = field(default_factory=lambda: dict.fromkeys(FAILURE_KINDS, 0))
    latencies: list[float] = field(default_factory=list)  # of the replies [s]
    ticks: int = 0
    active_ticks: int = 0  # ticks with advice in force
    superseded: int = 0  # answers dropped: a newer, more urgent query was asked
    reflex_ticks: int = 0  # ticks whose advice was a reflex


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


def track_cues(
    people: Sequence[TrackedPerson], state: RobotState, config: AdvisorConfig
) -> frozenset[str]:
    """{"person"} while a tracked person is within `track_cue_range` of the robot (step 1)."""
    if config.track_cue_range is None or "person" not in config.cue_kinds:
        return frozenset()
    near = any(math.hypot(p.x - state.x, p.y - state.y) <= config.track_cue_range for p in people)
    return frozenset({"person"}) if near else frozenset()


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
        self._log: AdvisorQueryLog | None = None
        if self.config.log_path:
            backend_name = getattr(backend, "name", type(backend).__name__)
            self._log = AdvisorQueryLog(self.config.log_path, self.config.log_images, backend_name)
        # the camera frame goes with a question when the backend reads it or the query log
        # keeps it (hash, image file); otherwise none is rendered (the oracle)
        self._send_image = reads_image(backend) or self._log is not None
        run = partial(
            run_query,
            backend=backend,
            hash_image=self._log is not None,
            max_answer_chars=self.config.max_answer_chars,
        )
        timeout = self.config.query_timeout_s
        fast = self.config.reflexes
        self._max_in_flight = self.config.max_in_flight if fast else 1
        self._execution: Execution = (
            SimulatedExecution(run, timeout)
            if mode == "simulated"
            else ThreadExecution(run, timeout, workers=self._max_in_flight)
        )
        self._rules_fast = (
            make_reflexes(self.config.reflex_rules, "AdvisorConfig.reflex_rules") if fast else []
        )
        self._side = "left" if self.config.prompt.rules == "left-hand" else "right"
        velocity_at = self.config.scoring.velocity_at
        self._velocity_at = velocity_at or ("answer" if fast else "query")
        heading = self.config.scoring.heading
        self._heading: Literal["robot", "path"] = heading or ("path" if fast else "robot")
        self._reflexes: dict[str, _Reflex] = {}
        self._queries: list[Query] = []  # in flight, oldest first
        self._current: _Current | None = None
        self._last_query_t = -math.inf
        self._last_failure_t = -math.inf
        self._last_cue_t = -math.inf
        self._events: list[QueryEvent] = []
        self._stats = QueryStats()
        self._people: tuple[TrackedPerson, ...] | None = None  # this tick's (None: no tracker)
        self.last_prompt: str | None = None  # the prompt of the last query asked

    # -- state -------------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the advice, the query in flight (abandoned), the statistics and the events."""
        self._log_in_flight()
        self._execution.reset(abandon=bool(self._queries))
        self._queries = []
        self._reflexes = {}
        self._current = None
        self._last_query_t = self._last_failure_t = self._last_cue_t = -math.inf
        self._events = []
        self._stats = QueryStats()
        self._people = None
        self.last_prompt = None

    def close(self) -> None:
        """Flush the query log. A query still in flight is abandoned (and logged as such)."""
        self._log_in_flight()
        self._queries = []
        self._execution.close()
        if self._log is not None:
            self._log.close()
            self._log = None

    # -- the control tick --------------------------------------------------------------------
    def observe(
        self,
        obs: Observation,
        detections: Sequence[Detection],
        state: RobotState | None = None,
        people: Sequence[TrackedPerson] | None = None,
    ) -> Advice | None:
        """The advice for this tick; never waits for the VLM. `people`: the tracked people
        (world frame), described in the prompt and cues while near (module docstring)."""
        t = float(obs.t)
        state = state or obs.state
        self._people = None if people is None else tuple(people)
        cues = cue_kinds(detections, self.config) | track_cues(people or (), state, self.config)
        if cues:
            self._last_cue_t = t
        self._stats.ticks += 1
        urgency = self._update_reflexes(t, detections, state, cues)

        self._collect(t, state.v)
        self._expire(t)
        if cues and self._should_ask(t, cues, urgency):
            self._ask(t, obs, state, cues, urgency)
            self._collect(t, state.v)  # simulated mode: an instant answer is usable at once

        current = self._current
        reflex = self._acting_reflex(t)
        if reflex is not None and reflex_acts(reflex, current):
            self._stats.active_ticks += 1
            self._stats.reflex_ticks += 1
            behavior = reflex.rule.behavior(self._side)
            return Advice(
                v_h=reflex.v_h,
                w_h=reflex.w_h,
                weight=1.0,
                behavior=behavior,
                answer=None,
                issued_at=reflex.onset,
                age=t - reflex.onset,
                latency_s=None,
                source=f"reflex:{reflex.rule.name}",
                heading=self._heading,
                cues=tuple(sorted(cues | {reflex.rule.cue})),
            )
        if current is None:
            return None
        self._stats.active_ticks += 1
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
            heading=self._heading,
            cues=tuple(sorted(current.cues)),
        )

    # -- reflexes ----------------------------------------------------------------------------
    def _update_reflexes(
        self,
        t: float,
        detections: Sequence[Detection],
        state: RobotState,
        cues: frozenset[str],
    ) -> int:
        """Check every reflex rule; this tick's urgency (cue kinds' and firing rules')."""
        urgency = max((CUE_URGENCY.get(k, 0) for k in cues), default=-1)
        if not self._rules_fast:
            return urgency
        context = ReflexContext(detections, self._people or (), state, self.config.min_score)
        for rule in self._rules_fast:
            active = self._reflexes.get(rule.name)
            if active is not None and t - active.last_seen > rule.config.hold_s:
                del self._reflexes[rule.name]
                active = None
            if not rule.fires(context):
                continue
            urgency = max(urgency, rule.urgency)
            if active is None:
                behavior = rule.behavior(self._side)
                v_h, w_h = preferred_action(behavior, state.v, self.limits, self.config.scoring)
                self._reflexes[rule.name] = _Reflex(rule, t, t, v_h, w_h)
            else:
                active.last_seen = t
        return urgency

    def _acting_reflex(self, t: float) -> _Reflex | None:
        """Of the active reflexes, the one asking the lowest speed (then the most urgent)."""
        active = [r for r in self._reflexes.values() if t - r.last_seen <= r.rule.config.hold_s]
        if not active:
            return None
        return min(active, key=lambda r: (r.v_h, -r.rule.urgency))

    # -- asking, when ------------------------------------------------------------------------
    def _should_ask(self, t: float, cues: frozenset[str], urgency: int) -> bool:
        c = self.config
        if len(self._queries) >= self._max_in_flight:
            return False
        live = [q.urgency for q in self._queries if not q.superseded]
        if live:
            # pre-emption (reflexes on): a cue more urgent than any query in flight asks now
            return urgency > max(live)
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
    def _ask(
        self, t: float, obs: Observation, state: RobotState, cues: frozenset[str], urgency: int
    ) -> None:
        config = self.config.prompt
        people = None if self._people is None else describe_people(self._people, state, config)
        prompt = build_prompt(state.v, state.w, config, rules=self._rules, people=people)
        self.last_prompt = prompt
        request = VLMRequest(
            prompt=prompt,
            image=obs.image() if self._send_image else None,
            scene=obs.scene,
            simulated=self._execution.simulated,
            timeout_s=self.config.query_timeout_s,  # a backend need not wait longer
            people=self._people,
            state=state,
        )
        query = Query(
            t_start=t, prompt=prompt, v_t=state.v, cues=cues, request=request, urgency=urgency
        )
        for older in self._queries:
            older.superseded = True  # only a more urgent query is asked beside others
        self._queries.append(query)
        self._last_query_t = t
        self._stats.queries += 1
        self._events.append(
            QueryEvent(t=t, event="query_started", cues=tuple(sorted(cues)), v=state.v, w=state.w)
        )
        self._execution.submit(query)

    # -- collecting --------------------------------------------------------------------------
    def _collect(self, t: float, v_now: float) -> None:
        for query in list(self._queries):
            done = self._execution.poll(query, t)
            if done is None:
                continue
            self._queries.remove(query)
            current = self._current
            stale = query.superseded or (current is not None and query.t_start < current.t_start)
            if done.timeout is not None:
                self._finish_failed(query, done.t, "timeout", done.timeout)
            elif stale and query.error is None and query.behavior is not None:
                self._drop_superseded(query, done.t)  # a failure is still counted as one
            else:
                self._finish(query, done.t, v_now)

    def _drop_superseded(self, query: Query, t_done: float) -> None:
        self._stats.superseded += 1
        reply = query.reply
        latency = None if reply is None else reply.latency_s
        self._events.append(
            QueryEvent(
                t=t_done,
                event="query_superseded",
                t_start=query.t_start,
                answer=None if reply is None else reply.text,
                latency_s=latency,
                reason="a newer, more urgent query was asked",
            )
        )
        if self._log is not None:
            self._log.write(query, t_done, None, "superseded", "a newer query was asked")

    def _finish(self, query: Query, t_done: float, v_now: float) -> None:
        if query.error is not None:
            error = query.error
            kind = error.kind if isinstance(error, VLMError) else "error"
            kind = kind if kind in FAILURE_KINDS else "error"
            text = str(error)
            # one line, secrets redacted, no longer than an answer
            message = redact(text.splitlines()[0]) if text.strip() else type(error).__name__
            message = message[: self.config.max_answer_chars]
            self._finish_failed(query, t_done, kind, message)
            return
        reply = query.reply
        assert reply is not None
        self._stats.latencies.append(reply.latency_s)
        behavior = query.behavior
        if behavior is None:
            self._finish_failed(query, t_done, "unparseable", "no single 'Move X with Y' answer")
            return
        v_t = query.v_t if self._velocity_at == "query" else v_now
        v_h, w_h = preferred_action(behavior, v_t, self.limits, self.config.scoring)
        self._current = _Current(
            behavior, reply.text, t_done, reply.latency_s, v_h, w_h, query.cues, query.t_start
        )
        self._stats.answered += 1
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
        if self._log is not None:
            self._log.write(query, t_done, behavior, None, None)

    def _finish_failed(self, query: Query, t_done: float, kind: str, message: str) -> None:
        self._last_failure_t = t_done
        self._stats.failures[kind] += 1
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
        if self._log is not None:
            self._log.write(query, t_done, None, kind, message)

    def _log_in_flight(self) -> None:
        """Log a query cut off by reset() or close(), so that a replay asks it too.

        In simulated mode its answer is already known and is logged with it.
        """
        if self._log is None:
            return
        for query in self._queries:
            t_end = query.release_t if math.isfinite(query.release_t) else query.t_start
            self._log.write(query, t_end, None, "in_flight", "cut off by reset() or close()")

    # -- reporting ---------------------------------------------------------------------------
    def drain_events(self) -> list[QueryEvent]:
        """The query and advice events since the last call (`QueryEvent.to_dict` for JSON)."""
        events, self._events = self._events, []
        return events

    def stats(self) -> dict[str, Any]:
        """Counts, failures by kind, latency percentiles and the fraction of advised ticks."""
        s = self._stats
        fast = (
            {
                "superseded": s.superseded,
                "reflex_fraction": s.reflex_ticks / s.ticks if s.ticks else 0.0,
            }
            if self.config.reflexes
            else {}
        )
        return {
            "queries": s.queries,
            "answered": s.answered,
            "failures": dict(s.failures),
            "in_flight": bool(self._queries),
            "latency_p50_s": _percentile(s.latencies, 50),
            "latency_p95_s": _percentile(s.latencies, 95),
            "ticks": s.ticks,
            "active_fraction": s.active_ticks / s.ticks if s.ticks else 0.0,
            **fast,
        }
