"""The advisor's two execution strategies: release times, timeouts at their boundary, and the
worker thread's life (started ahead, replaced, retired, restarted): the cases that tell the
mutants of social/execution.py apart (make mutants MODULE=social/execution.py).

Thread tests wait on events with generous deadlines only (returned within 5 s).
"""

from __future__ import annotations

import hashlib
import threading
import time

import numpy as np

from vlm_social_nav.social.execution import (
    Done,
    Query,
    SimulatedExecution,
    ThreadExecution,
    run_query,
)
from vlm_social_nav.vlm.base import VLMError, VLMReply, VLMRequest

DEADLINE = 5.0


def query(t_start: float = 0.0, image=None, prompt: str = "prompt") -> Query:
    return Query(t_start, prompt, 0.4, frozenset({"person"}), VLMRequest(prompt, image))


class Backend:
    name = "b"

    def __init__(self, latency_s: float = 0.0, error: Exception | None = None) -> None:
        self.latency_s, self.error = latency_s, error

    def query(self, request: VLMRequest) -> VLMReply:
        if self.error is not None:
            raise self.error
        return VLMReply("Move left with stop", self.latency_s)


def run_with(backend) -> callable:
    return lambda q: run_query(q, backend, hash_image=False)


def workers() -> set[threading.Thread]:
    return {t for t in threading.enumerate() if t.name == "vsn-vlm-worker" and t.is_alive()}


def wait_done(q: Query) -> bool:
    return q.done.wait(DEADLINE)


# -- run_query and the simulated strategy -----------------------------------------------------


def test_run_query_hashes_the_frame_when_asked() -> None:
    image = np.zeros((2, 3, 3), dtype=np.uint8)
    image[1, 2, 0] = 7
    q = query(image=image)
    run_query(q, Backend(), hash_image=True)
    # the hash of shape, dtype and pixels (vlm.replay.image_sha256), by hand
    expected = hashlib.sha256(b"(2, 3, 3)|uint8|" + image.tobytes()).hexdigest()
    assert q.image_hash == expected
    q = query(image=image)
    run_query(q, Backend(), hash_image=False)
    assert q.image_hash is None


def test_simulated_latency_exactly_the_timeout_is_an_answer() -> None:
    execution = SimulatedExecution(run_with(Backend(latency_s=1.0)), timeout_s=1.0)
    q = query(t_start=2.0)
    execution.submit(q)
    assert q.release_t == 3.0
    assert execution.poll(q, 2.75) is None
    done = execution.poll(q, 3.0)
    assert done.t == 3.0 and done.timeout is None


def test_simulated_error_is_released_at_its_reported_latency() -> None:
    class Slow(VLMError):
        latency_s = 0.5

    execution = SimulatedExecution(run_with(Backend(error=Slow("late"))), timeout_s=2.0)
    q = query(t_start=1.0)
    execution.submit(q)
    assert q.release_t == 1.5 and execution.poll(q, 1.25) is None
    assert execution.poll(q, 1.5).t == 1.5
    # an error without a latency (or None) is visible at once
    q = query(t_start=1.0)
    SimulatedExecution(run_with(Backend(error=VLMError("x"))), timeout_s=2.0).submit(q)
    assert q.release_t == 1.0


# -- the thread strategy ----------------------------------------------------------------------


def test_the_worker_starts_ahead_as_a_named_daemon_and_is_reused() -> None:
    before = workers()
    execution = ThreadExecution(run_with(Backend()), timeout_s=5.0)
    try:
        started = workers() - before
        assert len(started) == 1 and next(iter(started)).daemon
        first, second = query(), query()
        execution.submit(first)
        assert wait_done(first)
        assert execution.poll(first, first.t_start) is not None  # done: its worker is idle again
        execution.submit(second)
        assert wait_done(second)
        assert execution.poll(second, second.t_start) is not None
        execution.reset(abandon=False)  # nothing stuck: the same worker stays
        assert workers() - before == started
    finally:
        execution.close()


def test_the_timeout_is_strictly_after_timeout_s() -> None:
    release = threading.Event()
    execution = ThreadExecution(lambda q: release.wait(DEADLINE), timeout_s=1.0)
    try:
        q = query(t_start=2.0)
        execution.submit(q)
        assert execution.poll(q, 3.0) is None  # exactly 1.0 s: not yet
        done = execution.poll(q, 3.25)
        assert done.t == 3.25 and done.timeout == "no answer within 1 s"
    finally:
        release.set()
        execution.close()


def stuck_then_quick():
    """A run on which a query with the prompt "stuck" hangs until the event is set; the others
    answer at once."""
    release = threading.Event()

    def run(q: Query) -> None:
        if q.prompt == "stuck":
            release.wait(30.0)
        q.reply = VLMReply("Move left with stop", 0.0)
        q.done.set()

    return run, release


def test_a_timed_out_query_gets_its_worker_replaced() -> None:
    run, release = stuck_then_quick()
    before = workers()
    execution = ThreadExecution(run, timeout_s=1.0)
    try:
        stuck = query(t_start=0.0, prompt="stuck")
        execution.submit(stuck)
        assert execution.poll(stuck, 2.0).timeout is not None
        assert len(workers() - before) == 2  # the stuck one and its replacement
        fresh = query(t_start=2.0)
        execution.submit(fresh)
        assert wait_done(fresh)
    finally:
        release.set()
        execution.close()


def test_reset_with_abandon_replaces_a_stuck_worker() -> None:
    run, release = stuck_then_quick()
    execution = ThreadExecution(run, timeout_s=30.0)
    try:
        execution.submit(query(prompt="stuck"))
        execution.reset(abandon=True)
        fresh = query()
        execution.submit(fresh)
        assert wait_done(fresh)
    finally:
        release.set()
        execution.close()


def test_close_retires_the_worker_and_a_later_submit_starts_one() -> None:
    before = workers()
    execution = ThreadExecution(run_with(Backend()), timeout_s=5.0)
    (worker,) = workers() - before
    execution.close()
    worker.join(DEADLINE)
    assert not worker.is_alive()
    q = query()
    execution.submit(q)
    assert wait_done(q) and q.reply.text == "Move left with stop"
    execution.close()
    deadline = time.monotonic() + DEADLINE
    while workers() - before and time.monotonic() < deadline:
        time.sleep(0.01)
    assert not workers() - before


# -- several workers (the fast layer: one per query that may be in flight) ---------------------


def wait_for_workers(before: set[threading.Thread], count: int) -> int:
    """The number of new workers once it is `count` (retired ones end on their own), or
    what it is at the deadline."""
    deadline = time.monotonic() + DEADLINE
    while len(workers() - before) != count and time.monotonic() < deadline:
        time.sleep(0.01)
    return len(workers() - before)


def test_workers_are_started_ahead_at_least_one() -> None:
    """`workers` threads start with the execution; 0 (or less) still starts one."""
    for asked, expected in ((3, 3), (0, 1)):
        before = workers()
        execution = ThreadExecution(run_with(Backend()), timeout_s=5.0, workers=asked)
        try:
            assert len(workers() - before) == expected, asked
        finally:
            execution.close()


def test_two_queries_in_flight_run_at_once_and_the_pool_keeps_its_size() -> None:
    """Two workers: a stuck query does not hold up the second one, which its own worker
    answers. With one worker a second query in flight gets an extra worker, and once both
    are released the pool is back to one (the extra one retired)."""
    run, release = stuck_then_quick()
    before = workers()
    execution = ThreadExecution(run, timeout_s=30.0, workers=2)
    try:
        stuck, quick = query(prompt="stuck"), query()
        execution.submit(stuck)
        execution.submit(quick)
        assert wait_done(quick) and not stuck.done.is_set()
        assert execution.poll(quick, 0.0) == Done(0.0)
        assert execution.poll(stuck, 0.0) is None  # still in flight (timeout 30 s)
    finally:
        release.set()
        execution.close()
    assert wait_for_workers(before, 0) == 0
    # one worker, two queries in flight: an extra worker for the second
    before = workers()
    execution = ThreadExecution(run_with(Backend()), timeout_s=5.0, workers=1)
    try:
        first, second = query(), query()
        execution.submit(first)
        execution.submit(second)
        assert len(workers() - before) == 2
        assert wait_done(first) and wait_done(second)
        assert execution.poll(first, 0.0) is not None
        assert execution.poll(second, 0.0) is not None
        assert wait_for_workers(before, 1) == 1  # the pool keeps one
    finally:
        execution.close()


def test_after_close_submit_and_reset_start_the_full_pool() -> None:
    """close() retires every worker; the next submit starts `workers` (2) again and hands the
    query to one of them; so does reset() after close (no query needed)."""
    before = workers()
    execution = ThreadExecution(run_with(Backend()), timeout_s=5.0, workers=2)
    execution.close()
    assert wait_for_workers(before, 0) == 0
    q = query()
    execution.submit(q)
    assert wait_done(q)
    assert len(workers() - before) == 2
    # the restarted pool serves the next query too: no third and fourth worker
    assert execution.poll(q, 0.0) is not None
    second = query()
    execution.submit(second)
    assert wait_done(second)
    assert wait_for_workers(before, 2) == 2
    execution.close()
    assert wait_for_workers(before, 0) == 0
    execution.reset(abandon=False)
    assert len(workers() - before) == 2
    execution.close()
    assert wait_for_workers(before, 0) == 0


def test_reset_with_abandon_leaves_exactly_the_fresh_pool() -> None:
    """reset(abandon=True) retires the pool (2 workers) and starts a fresh one (2); the next
    submit uses it rather than starting yet another: 2 workers alive, not 4."""
    before = workers()
    execution = ThreadExecution(run_with(Backend()), timeout_s=5.0, workers=2)
    try:
        execution.reset(abandon=True)
        q = query()
        execution.submit(q)
        assert wait_done(q)
        assert execution.poll(q, 0.0) is not None
        assert wait_for_workers(before, 2) == 2
    finally:
        execution.close()


def test_polling_a_finished_query_again_gives_its_outcome_again() -> None:
    """poll() after the outcome was released (its worker back in the pool) still says done;
    so does a poll after reset() forgot the query."""
    execution = ThreadExecution(run_with(Backend()), timeout_s=5.0, workers=1)
    try:
        q = query(t_start=1.0)
        execution.submit(q)
        assert wait_done(q)
        assert execution.poll(q, 1.25) == Done(1.25)
        assert execution.poll(q, 1.5) == Done(1.5)
        other = query(t_start=2.0)
        execution.submit(other)
        assert wait_done(other)
        execution.reset(abandon=True)
        assert execution.poll(other, 2.25) == Done(2.25)
    finally:
        execution.close()
