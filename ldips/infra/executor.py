"""Run independent work units in parallel: a local process pool or a Ray cluster.

Takes: a module-level function ``fn(shared, unit) -> result``, a sequence of
picklable work units and one picklable ``shared`` object (a policy, the
demonstrations, a task).
Returns: ``[fn(shared, u) for u in units]``, in the order of ``units``,
whichever executor ran them and however they were spread over workers.

It is the one door for every caller (``ldips run``/``demos`` episode
batches, synthesis's cross-validation searches, ``make reproduce``'s
cells), so that results never depend on who ran them: the contract is
:class:`Executor`'s (``make_executor("local" | "ray")``).
"""

from __future__ import annotations

import logging
import os
import pickle
import signal
import socket
import sys
import tempfile
import threading
import uuid
import weakref
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any, TypeVar

from ldips.errors import MissingExtra, UsageError

if TYPE_CHECKING:
    from multiprocessing.pool import Pool

U = TypeVar("U")
R = TypeVar("R")

#: Object store of a Ray instance started here [bytes]: work units and results
#: are small (index ranges, outcome arrays), so Ray's default (30% of RAM) is waste.
OBJECT_STORE_BYTES = 128 * 1024 * 1024

#: Units in flight per Ray actor: one running, one queued behind it.
RAY_DEPTH = 2

#: Seconds to wait for a cluster's head to accept a connection before giving
#: up (Ray itself retries for minutes against an address where nothing runs).
PROBE_S = 5.0

KINDS = ("local", "ray")


def default_workers() -> int:
    """The cores this process may run on (its CPU affinity), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not Linux
        return max(1, os.cpu_count() or 1)


class Executor(ABC):
    """Runs ``fn(shared, unit)`` for many units::

        with make_executor("local", workers=None) as ex:     # None: every usable core
            results = ex.map(fn, units, shared=data, on_result=callback)
        with make_executor("ray", address="10.0.0.1:6379") as ex:  # join a cluster
            ...
        with make_executor("ray") as ex:   # $RAY_ADDRESS if set, else a new local Ray
            ...

    * ``fn`` must be importable by name (a module-level function): it is pickled
      by reference. ``shared`` (picklable) is shipped **once per worker** per
      value (a file each pool worker loads once, a Ray actor's state), not once
      per unit; pass large, read-only data there and keep units small (index
      ranges, seeds).
    * ``map`` is ordered and all-or-nothing: the first exception raised by
      ``fn`` in any worker is re-raised in the caller, as the worker raised it
      (a ValueError stays a ValueError); the other units are abandoned and the
      workers stopped, and the next ``map`` starts fresh ones. KeyboardInterrupt
      does the same (no orphaned processes) and propagates.
    * ``on_result(index, result)`` is called in the caller's process as each
      unit finishes (completion order): for progress bars.
    * ``ex.workers`` is the number of units that run at once: size work so that
      there are a few units per worker (load balance) and each takes well over
      the per-unit overhead (measured: 0.05 ms on the local pool, 1.1-1.6 ms on
      Ray; start-up 0.03 s for a pool of 2 by fork, 5-10 s for a local Ray
      instance: ``benchmarks/bench_scale_out.py``).
    * A map with one unit, or on one local worker, runs in the calling process:
      no pickling, no processes. ``fn`` must therefore not rely on running in a
      fresh process, and must not keep results in globals: determinism is the
      caller's job (derive every random draw from the unit, e.g. an episode
      index, never from the worker).
    * The workers live from the first map to ``close()`` and keep their
      module-level caches (a simulator's environments, a generated problem set)
      across maps. Consecutive maps with the *same* ``shared`` object (identity)
      reuse each worker's copy, so state ``fn`` leaves in it carries over;
      another object is shipped afresh.
    * ``close()`` (or leaving the ``with`` block) stops the workers; a Ray
      instance the executor started is shut down, a cluster it joined is left
      running (only its actors are killed).

    Local pool (:class:`LocalExecutor`): ``fork`` on Linux when the process has
    no other threads (start-up in milliseconds, the parent's imports inherited),
    ``spawn`` otherwise (a forked copy of a multi-threaded process can deadlock).
    Workers ignore SIGINT: Ctrl-C in a terminal reaches the parent, which
    terminates them (as it does on SIGTERM: ``ldips.cli``). Ray (:class:`RayExecutor`, ``pip install 'ldips[ray]'``):
    one actor per worker (``num_cpus=1``), each holding ``shared``; up to two
    units in flight per actor so that none waits for the next. A new local
    instance starts without the dashboard and with a small object store
    (``OBJECT_STORE_BYTES``), usage statistics off. Every node of a joined
    cluster must have the same ldips installed.
    """

    #: "local" or "ray".
    name: str
    #: How many units run at once.
    workers: int

    @abstractmethod
    def map(
        self,
        fn: Callable[[Any, U], R],
        units: Sequence[U],
        *,
        shared: Any = None,
        on_result: Callable[[int, R], None] | None = None,
    ) -> list[R]:
        """``[fn(shared, u) for u in units]``, computed by the workers, in order."""

    def close(self) -> None:
        """Stop the workers (idempotent)."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def describe(self) -> dict[str, object]:
        """What ran the work, for reports: ``{"executor": ..., "workers": ...}``."""
        return {"executor": self.name, "workers": self.workers}


def _inline(fn: Callable, units: Sequence, shared: Any, on_result: Callable | None) -> list:
    out = []
    for i, unit in enumerate(units):
        r = fn(shared, unit)
        out.append(r)
        if on_result is not None:
            on_result(i, r)
    return out


# ----------------------------------------------------------------- local pool

#: In a pool worker: (token, shared) of the last shared object it loaded.
_WORKER_SHARED: tuple[str, Any] | None = None


def _pool_init() -> None:
    # Ctrl-C in a terminal signals the whole process group: the parent alone
    # handles it (and terminates us), so no worker prints a traceback.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # A forked worker inherits the command line's SIGTERM handler (which unwinds the
    # parent); the parent's terminate() must simply end a worker.
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _pool_call(job: tuple[int, Callable, Any, str, str]) -> tuple[int, Any]:
    global _WORKER_SHARED
    index, fn, unit, token, path = job
    if _WORKER_SHARED is None or _WORKER_SHARED[0] != token:
        # The first unit of a map this worker sees: load its shared object once.
        with open(path, "rb") as fh:
            _WORKER_SHARED = (token, pickle.load(fh))
    return index, fn(_WORKER_SHARED[1], unit)


def _unlink_quietly(path: str) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


def _start_method() -> str:
    import multiprocessing as mp

    if sys.platform.startswith("linux") and threading.active_count() == 1 and "fork" in mp.get_all_start_methods():
        return "fork"
    return "spawn"


class LocalExecutor(Executor):
    """A pool of ``workers`` processes on this machine (``None``: every usable core).

    The processes start with the first map that needs them and serve every
    later one until :meth:`close` (or an error). ``shared`` is pickled once
    per distinct object into a temporary file; each worker loads it when it
    meets the first unit that needs it, and keeps it for the later units.
    """

    name = "local"

    def __init__(self, workers: int | None = None) -> None:
        if workers is not None and workers < 1:
            raise ValueError(f"workers must be at least 1, not {workers}")
        self.workers = default_workers() if workers is None else workers
        self._pool: Pool | None = None
        self.start_method: str | None = None
        # The shared object now published, its token and its file.
        self._shared: Any = None
        self._published: tuple[str, str] | None = None
        self._remove: weakref.finalize | None = None

    def _start(self) -> Pool:
        if self._pool is None:
            import multiprocessing as mp

            self.start_method = _start_method()
            self._pool = mp.get_context(self.start_method).Pool(self.workers, initializer=_pool_init)
        return self._pool

    def _publish(self, shared: Any) -> tuple[str, str]:
        if self._published is not None and self._shared is shared:
            return self._published
        self._unpublish()
        fd, path = tempfile.mkstemp(prefix="ldips-shared-", suffix=".pickle")
        try:
            with os.fdopen(fd, "wb") as fh:
                pickle.dump(shared, fh, protocol=pickle.HIGHEST_PROTOCOL)
        except BaseException:
            os.unlink(path)
            raise
        self._shared, self._published = shared, (uuid.uuid4().hex, path)
        # Removed by _unpublish, or when the executor is collected or the
        # interpreter exits without close().
        self._remove = weakref.finalize(self, _unlink_quietly, path)
        return self._published

    def _unpublish(self) -> None:
        self._published, self._shared = None, None
        if self._remove is not None:
            self._remove()
            self._remove = None

    def map(
        self,
        fn: Callable[[Any, U], R],
        units: Sequence[U],
        *,
        shared: Any = None,
        on_result: Callable[[int, R], None] | None = None,
    ) -> list[R]:
        units = list(units)
        if self.workers == 1 or len(units) <= 1:
            return _inline(fn, units, shared, on_result)
        token, path = self._publish(shared)
        pool = self._start()
        out: list[Any] = [None] * len(units)
        ok = False
        try:
            jobs = [(i, fn, u, token, path) for i, u in enumerate(units)]
            for index, result in pool.imap_unordered(_pool_call, jobs):
                out[index] = result
                if on_result is not None:
                    on_result(index, result)
            ok = True
        finally:
            if not ok:
                # An error or Ctrl-C: the units still queued or running are
                # abandoned; terminating is the only way to stop them.
                self.close()
        return out

    def close(self) -> None:
        pool, self._pool = self._pool, None
        if pool is not None:
            pool.terminate()
            pool.join()
        self._unpublish()


# ------------------------------------------------------------------------ Ray

_ACTOR_CLASS = None


def _import_ray():  # noqa: ANN202
    try:
        import ray
    except ImportError as e:
        raise MissingExtra("ray", "ray", "--executor ray") from e
    return ray


def _probe(address: str) -> None:
    """ConnectionError unless something accepts TCP connections at ``[ray://]HOST:PORT``."""
    host, sep, port = address.split("://", 1)[-1].rpartition(":")
    if not sep or not port.isdigit():
        return  # "auto" or a form Ray resolves itself
    try:
        socket.create_connection((host or "127.0.0.1", int(port)), timeout=PROBE_S).close()
    except OSError as e:
        raise ConnectionError(f"nothing answers at {address} ({e.strerror or e})") from None


@contextmanager
def _sigint_deferred() -> Iterator[list[int]]:
    """Hold Ctrl-C back while the block runs; the yielded list is non-empty if one came.

    ``ray.init`` interrupted half-way leaves Ray's agents running with nobody
    to stop them; finishing it and then shutting down stops everything.
    """
    got: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield got
        return
    previous = signal.signal(signal.SIGINT, lambda signum, frame: got.append(signum))
    try:
        yield got
    finally:
        signal.signal(signal.SIGINT, previous)


def _actor_class(ray):  # noqa: ANN001, ANN202
    global _ACTOR_CLASS
    if _ACTOR_CLASS is None:

        class _Worker:
            """Holds ``shared`` for the units it runs (one per worker)."""

            def __init__(self, shared: Any) -> None:
                self.shared = shared

            def set_shared(self, shared: Any) -> None:
                self.shared = shared

            def run(self, fn: Callable, unit: Any) -> Any:
                return fn(self.shared, unit)

        _ACTOR_CLASS = ray.remote(num_cpus=1)(_Worker)
    return _ACTOR_CLASS


class RayExecutor(Executor):
    """Ray actors on a cluster (``address``) or on a local instance started here.

    ``address``: a cluster to join (``HOST:PORT``, ``ray://HOST:PORT`` or
    ``auto`` for the one ``ray start`` launched on this machine); ``None``
    uses ``$RAY_ADDRESS`` when set, else starts a local instance (``local``
    does so always). ``workers``: actors, one CPU each (default, and at
    most: the cluster's CPUs).
    If Ray is already initialised in this process (a test session, a user's
    script), it is used as it is and left running.
    """

    name = "ray"

    def __init__(self, workers: int | None = None, address: str | None = None) -> None:
        if workers is not None and workers < 1:
            raise ValueError(f"workers must be at least 1, not {workers}")
        ray = _import_ray()
        self._ray = ray
        self._owns = False
        self._actors: list[Any] = []
        self._shared: Any = None
        self._has_shared = False
        if not ray.is_initialized():
            # No network here (and nothing to report): keep Ray from trying.
            os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
            address = address or os.environ.get("RAY_ADDRESS") or "local"
            quiet = {"logging_level": logging.WARNING, "log_to_driver": False, "configure_logging": True}
            if address == "local":
                start = dict(address="local", num_cpus=workers or default_workers(), include_dashboard=False,
                             object_store_memory=OBJECT_STORE_BYTES, **quiet)
            else:
                _probe(address)
                start = dict(address=address, **quiet)
            with _sigint_deferred() as interrupted:
                ray.init(**start)
            self._owns = True
            if interrupted:
                self.close()
                raise KeyboardInterrupt
        # One CPU per actor: more actors than the cluster has CPUs would wait
        # for resources forever (and their units with them).
        cpus = max(1, int(ray.cluster_resources().get("CPU", 1)))
        self.workers = min(workers, cpus) if workers else cpus

    def _actors_for(self, shared: Any) -> list[Any]:
        ray = self._ray
        if not self._actors:
            ref = ray.put(shared)
            cls = _actor_class(ray)
            self._actors = [cls.remote(ref) for _ in range(self.workers)]
        elif not (self._has_shared and self._shared is shared):
            ref = ray.put(shared)
            ray.get([a.set_shared.remote(ref) for a in self._actors])
        self._shared, self._has_shared = shared, True
        return self._actors

    def map(
        self,
        fn: Callable[[Any, U], R],
        units: Sequence[U],
        *,
        shared: Any = None,
        on_result: Callable[[int, R], None] | None = None,
    ) -> list[R]:
        units = list(units)
        if not units:
            return []
        ray = self._ray
        actors = self._actors_for(shared)
        fn_ref = ray.put(fn)
        out: list[Any] = [None] * len(units)
        pending: dict[Any, tuple[int, Any]] = {}  # object ref -> (unit index, actor)
        todo = iter(range(len(units)))
        ok = False
        try:
            # Fill every actor's queue, then hand an actor its next unit as it finishes one.
            for actor in actors:
                for _ in range(RAY_DEPTH):
                    i = next(todo, None)
                    if i is None:
                        break
                    pending[actor.run.remote(fn_ref, units[i])] = (i, actor)
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                i, actor = pending.pop(done[0])
                try:
                    result = ray.get(done[0])
                except ray.exceptions.RayTaskError as e:
                    # The worker's own exception, so callers catch ValueError etc.
                    raise e.as_instanceof_cause() from None
                out[i] = result
                if on_result is not None:
                    on_result(i, result)
                nxt = next(todo, None)
                if nxt is not None:
                    pending[actor.run.remote(fn_ref, units[nxt])] = (nxt, actor)
            ok = True
        finally:
            if not ok:
                # Stop what is still queued or running (an error or Ctrl-C).
                self._kill_actors()
        return out

    def _kill_actors(self) -> None:
        actors, self._actors = self._actors, []
        self._shared, self._has_shared = None, False
        for actor in actors:
            try:
                self._ray.kill(actor)
            except Exception:  # noqa: BLE001 - already gone (cluster lost, shut down)
                pass

    def close(self) -> None:
        self._kill_actors()
        if self._owns and self._ray.is_initialized():
            self._ray.shutdown()
        self._owns = False


def make_executor(kind: str = "local", *, workers: int | None = None, address: str | None = None) -> Executor:
    """The executor ``kind`` ("local" or "ray"); ``workers=None``: all cores (local) / the cluster's CPUs (Ray).

    Raises :class:`ldips.errors.UsageError` for an unknown kind, an address given
    to the local executor, or a Ray that cannot be started or reached, and
    :class:`ldips.errors.MissingExtra` when Ray is not installed.
    """
    if kind == "local":
        if address is not None:
            raise UsageError("--address is for --executor ray")
        return LocalExecutor(workers)
    if kind == "ray":
        try:
            return RayExecutor(workers, address)
        except (ConnectionError, RuntimeError, ValueError) as e:  # Ray's own, as it reports them
            where = f"join the Ray cluster at {address}" if address else "start Ray"
            first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            raise UsageError(f"cannot {where}: {first}") from None
    raise UsageError(f"unknown executor {kind!r}; known: {', '.join(KINDS)}")
