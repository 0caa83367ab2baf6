"""Where the bench's episodes run: `--executor local` (processes on this machine) or
`--executor ray` (Ray tasks, on this machine or a cluster).

    executor = make_executor("ray", jobs=2, address="head:6379")
    for index, result in executor.run(run_task, tasks):   # in the order they finish
        ...

An executor only runs a picklable function over a list of tasks and yields `(index, result)`
as each task finishes; the caller puts the results back in task order, so results.json does
not depend on the executor, the number of workers or the order the tasks finish in. A third
executor is one class registered in EXECUTORS.

Ray is an optional extra (`pip install -e '.[ray]'`), imported only when the Ray executor
runs. Its address is checked with a plain TCP connect first: `ray.init` with an address that
does not answer retries for minutes, and the user should get one line within seconds instead.
"""

from __future__ import annotations

import os
import socket
import sys
from collections.abc import Callable, Generator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from multiprocessing import get_context
from typing import Any, Protocol, TypeVar

from vlm_social_nav.io import InputError
from vlm_social_nav.registry import Registry

T = TypeVar("T")
R = TypeVar("R")

CONNECT_TIMEOUT_S = 3.0  # [s] how long the Ray address gets to accept a TCP connection
RAY_MISSING = "the ray executor needs Ray: pip install -e '.[ray]'"
# Set before Ray is imported: no usage statistics sent; for a local head, every server on
# 127.0.0.1 only (Ray's single-node mode; otherwise it binds every interface), token
# authentication, Ray's default for a new cluster, named so that Ray does not warn about it,
# and the workers at the driver's own priority: Ray's raylet renices its workers by +15 by
# default (`worker_niceness`), which on a machine shared with other jobs left the episodes
# about 40 % slower than the local executor's processes (docs/eval.md).
RAY_ENV = {"RAY_USAGE_STATS_ENABLED": "0"}
RAY_LOCAL_ENV = {
    **RAY_ENV,
    "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0",
    "RAY_AUTH_MODE": "token",
    "RAY_worker_niceness": "0",
}


# (index into tasks, result) as each task finishes; a generator, so that the caller can close
# it early and the workers stop at once
Finished = Generator[tuple[int, R], None, None]


class Executor(Protocol):
    """Runs `fn` over `tasks`, yielding `(index into tasks, result)` as each one finishes.

    Every task is run exactly once; the first task that raises stops the run and its
    exception propagates (the tasks still pending are cancelled)."""

    def run(self, fn: Callable[[T], R], tasks: Sequence[T]) -> Finished[R]: ...


# name -> class; called as cls(jobs=..., address=..., initializer=...)
EXECUTORS: Registry[Callable[..., Executor]] = Registry("executor")


def make_executor(
    name: str,
    jobs: int,
    address: str | None = None,
    initializer: Callable[[], None] | None = None,
) -> Executor:
    """The executor registered as `name` with `jobs` workers; `address` is a cluster's (only
    an executor that talks to one takes it); `initializer` runs in every worker before its
    tasks. InputError for an unknown name or an address the executor cannot take."""
    try:
        cls = EXECUTORS.get(name)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    return cls(jobs=jobs, address=address, initializer=initializer)


@EXECUTORS.register("local")
@dataclass(frozen=True)
class LocalExecutor:
    """`jobs` spawned worker processes on this machine (jobs <= 1: in this process).

    Spawned, not forked: a worker must not inherit the parent's MuJoCo/OpenGL state.
    `initializer` runs once in each worker before any task (the bench sets its rendering
    environment there, before mujoco is imported)."""

    jobs: int
    address: None = None
    initializer: Callable[[], None] | None = None

    def __post_init__(self) -> None:
        if self.address is not None:
            raise InputError(f"the local executor takes no address (got {self.address!r})")

    def run(self, fn: Callable[[T], R], tasks: Sequence[T]) -> Finished[R]:
        if self.jobs <= 1:
            if self.initializer is not None:
                self.initializer()
            for i, task in enumerate(tasks):
                yield i, fn(task)
            return
        pool = ProcessPoolExecutor(
            max_workers=self.jobs, mp_context=get_context("spawn"), initializer=self.initializer
        )
        try:
            futures = {pool.submit(fn, task): i for i, task in enumerate(tasks)}
            for future in as_completed(futures):
                yield futures[future], future.result()
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


@EXECUTORS.register("ray")
@dataclass(frozen=True)
class RayExecutor:
    """Every task a Ray task running `fn`, on the cluster at `address` (HOST:PORT of a head
    started with `ray start --head`), or with no address on a Ray head started here for the
    run: bound to 127.0.0.1, `jobs` CPUs, no dashboard, shut down when the run ends.

    `fn` travels by reference (module and name), so every node needs this package installed
    (the same version: the episode is a pure function of the task only if the code is the
    same). `initializer` runs at the start of every Ray task (a Ray worker has no start-up
    hook of its own); it must be cheap and idempotent, as the bench's is.
    """

    jobs: int
    address: str | None = None
    initializer: Callable[[], None] | None = None

    def run(self, fn: Callable[[T], R], tasks: Sequence[T]) -> Finished[R]:
        if self.address is not None:
            check_address(self.address)
        ray = import_ray(local_head=self.address is None)
        if self.address is not None:
            ray.init(address=self.address, log_to_driver=False, logging_level="WARNING")
        else:
            ray.init(
                address="local",
                num_cpus=max(self.jobs, 1),
                include_dashboard=False,
                log_to_driver=False,
                logging_level="WARNING",
            )
        try:
            remote = ray.remote(num_cpus=1, max_retries=0)(call_task)
            pending = {remote.remote(self.initializer, fn, task): i for i, task in enumerate(tasks)}
            try:
                while pending:
                    (ready,), _ = ray.wait(list(pending), num_returns=1)
                    index = pending.pop(ready)
                    try:
                        result = ray.get(ready)
                    except ray.exceptions.RayTaskError as exc:
                        # the task's own exception (a ValueError stays a ValueError), not
                        # Ray's wrapper with the remote traceback folded into its message
                        cause = exc.cause if isinstance(exc.cause, Exception) else exc
                        raise cause from exc
                    yield index, result
            finally:
                for ref in pending:
                    ray.cancel(ref, force=True)
        finally:
            ray.shutdown()


def call_task(initializer: Callable[[], None] | None, fn: Callable[[T], R], task: T) -> R:
    """One Ray task: the worker environment first, then the task."""
    if initializer is not None:
        initializer()
    return fn(task)


def import_ray(local_head: bool = False) -> Any:
    """The `ray` module, usage statistics off (and, for `local_head`, RAY_LOCAL_ENV's
    loopback-only mode: a driver that joins a cluster must advertise a reachable address);
    variables the user set win. InputError with the install line when the extra is missing."""
    if "ray" not in sys.modules:
        env = RAY_LOCAL_ENV if local_head else RAY_ENV
        for key, value in env.items():
            os.environ.setdefault(key, value)
    try:
        import ray
    except ImportError:
        raise InputError(RAY_MISSING) from None
    return ray


def split_address(address: str) -> tuple[str, int]:
    """(host, port) of `HOST:PORT` or `ray://HOST:PORT`; InputError naming it otherwise."""
    rest = address.removeprefix("ray://")
    host, sep, port = rest.rpartition(":")
    host = host.strip("[]")  # [::1]:6379
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise InputError(f"--ray-address {address!r}: expected HOST:PORT, e.g. 10.0.0.5:6379")
    return host, int(port)


def check_address(address: str, timeout_s: float = CONNECT_TIMEOUT_S) -> None:
    """InputError naming `address` unless something accepts a TCP connection there within
    `timeout_s` [s]: a quick answer where `ray.init` would keep retrying."""
    host, port = split_address(address)
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            pass
    except OSError as exc:
        reason = (
            f"no answer within {timeout_s:g} s"
            if isinstance(exc, TimeoutError)
            else (exc.strerror or str(exc)).lower()
        )
        raise InputError(
            f"--ray-address {address}: no Ray head reachable there ({reason}); "
            f"start one with `ray start --head --port {port}`"
        ) from None
