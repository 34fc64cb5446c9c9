"""The executors (``ldips.infra.executor``) and the episode runner on them (``ldips.envs.base``).

* ``map`` is ordered, ships ``shared`` once per worker, re-raises a worker's
  exception as it was raised, and the executor stays usable afterwards.
* Same seed -> the same episodes won and the same demonstrations byte for
  byte, in-process, on a local pool of 2 and on Ray, with different batch
  sizes; a stateful policy too.
* Batches cover every problem once, contiguously.

The Ray tests share one local Ray instance (started once for this module)
and are skipped, saying why, only where Ray cannot be imported. The CLI's
Ctrl-C and missing-extra behaviour are in ``test_executor_cli.py``.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Mapping

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ldips.envs.base import batch_bounds
from ldips.envs.soccer.task import AttackerRule, AttackerTask, DeflectorRule, DeflectorTask
from ldips.errors import UsageError
from ldips.infra.executor import LocalExecutor, default_workers, make_executor

# -- work units for the executor tests (module level: pickled by reference) ---------------


class Counter:
    """Shared data that counts the units its copy has seen."""

    def __init__(self, k: int) -> None:
        self.k, self.calls = k, 0


def scaled(shared: Counter, unit: int) -> tuple[int, int, int]:
    shared.calls += 1
    time.sleep(0.002 * ((unit * 7) % 5))  # finish out of order
    return unit * shared.k, os.getpid(), shared.calls


def fails_on_three(shared: object, unit: int) -> int:
    if unit == 3:
        raise ValueError(f"bad unit {unit}")
    return unit


class StepCounter:
    """A stateful policy: ``first`` until an episode's own count of decisions passes ``switch``."""

    def __init__(self, inner, first: int, switch: int) -> None:  # noqa: ANN001
        self.inner, self.first, self.switch = inner, first, switch
        self.count = np.zeros(0, dtype=np.int64)

    def reset(self, episodes: int) -> None:
        self.count = np.zeros(episodes, dtype=np.int64)

    def __call__(self, start: np.ndarray, inputs: Mapping[str, np.ndarray], alive: np.ndarray) -> np.ndarray:
        self.count[alive] += 1
        return np.where(self.count[alive] <= self.switch, self.first, self.inner(start, inputs)).astype(np.int64)


# -- fixtures ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def ray_ex():
    """One local Ray instance with 2 CPUs for every Ray test of this module."""
    ray = pytest.importorskip("ray", reason="Ray is not installed here (pip install 'ldips[ray]')")
    # Ray workers import work units by name; this test module is not on their
    # path, so its classes travel by value.
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    from ldips.infra.executor import RayExecutor

    ex = RayExecutor(workers=2, address="local")
    yield ex
    ex.close()
    assert not ray.is_initialized()


@pytest.fixture(scope="module")
def pool2():
    with LocalExecutor(2) as ex:
        yield ex


def _executors(request, names):  # noqa: ANN001, ANN202
    return [request.getfixturevalue(n) if n != "inline" else LocalExecutor(1) for n in names]


# -- the executor contract ---------------------------------------------------------------------


def test_default_workers_are_the_usable_cores():
    assert default_workers() == len(os.sched_getaffinity(0))
    assert LocalExecutor().workers == default_workers()
    with pytest.raises(ValueError):
        LocalExecutor(0)
    with pytest.raises(UsageError, match="--address"):
        make_executor("local", address="127.0.0.1:6379")
    with pytest.raises(UsageError, match="unknown executor"):
        make_executor("dask")


@pytest.mark.parametrize("name", ["inline", "pool2", "ray_ex"])
def test_map_is_ordered_and_ships_shared_once_per_worker(request, name):
    ex = _executors(request, [name])[0]
    shared = Counter(3)
    seen: list[int] = []
    units = list(range(12))
    out = ex.map(scaled, units, shared=shared, on_result=lambda i, r: seen.append(i))
    assert [r[0] for r in out] == [3 * u for u in units]
    assert sorted(seen) == units
    # Every worker kept one copy of `shared` for all its units: its call
    # counts run 1, 2, 3, ... (a copy per unit would count 1 every time).
    by_worker: dict[int, list[int]] = {}
    for _, pid, calls in out:
        by_worker.setdefault(pid, []).append(calls)
    assert len(by_worker) <= ex.workers
    for calls in by_worker.values():
        assert sorted(calls) == list(range(1, len(calls) + 1))
    if name == "inline":
        assert list(by_worker) == [os.getpid()] and shared.calls == 12
    else:
        assert os.getpid() not in by_worker and shared.calls == 0
    # The same shared object again: the same workers, and they kept their copies.
    again = ex.map(scaled, [0, 1, 2], shared=shared)
    assert all(pid in by_worker and calls > len(by_worker[pid]) for _, pid, calls in again)
    # Another shared object reaches every worker afresh.
    fresh = ex.map(scaled, list(range(6)), shared=Counter(5))
    assert [r[0] for r in fresh] == [5 * u for u in range(6)]


@pytest.mark.parametrize("name", ["inline", "pool", "ray_ex"])
def test_a_worker_error_is_raised_as_it_was_and_the_executor_stays_usable(request, name):
    # A pool of its own: an error stops the workers, and the shared pool2 should stay forked.
    ex = LocalExecutor(2) if name == "pool" else _executors(request, [name])[0]
    try:
        with pytest.raises(ValueError, match="bad unit 3"):
            ex.map(fails_on_three, list(range(8)))
        assert ex.map(fails_on_three, [0, 1, 2]) == [0, 1, 2]
        assert ex.map(fails_on_three, []) == []
    finally:
        if name == "pool":
            ex.close()


@given(episodes=st.integers(0, 50_000), workers=st.integers(1, 64), smallest=st.integers(1, 3000),
       extra=st.integers(0, 5000))
def test_batches_cover_every_problem_once(episodes, workers, smallest, extra):
    largest = smallest + extra
    bounds = batch_bounds(episodes, workers, smallest, largest)
    assert [lo for lo, _ in bounds] == ([0] + [hi for _, hi in bounds[:-1]] if bounds else [])
    assert (bounds[-1][1] if bounds else 0) == episodes
    assert all(0 < hi - lo <= largest for lo, hi in bounds)
    if workers > 1 and len(bounds) > -(-episodes // largest):
        assert all(hi - lo >= smallest for lo, hi in bounds)  # split for workers, never below smallest


def test_batches_for_the_standard_sets():
    # attacker, 2 workers: 6 batches of 2,000; one worker: 4 of 3,000; passer: 124 of 40
    assert batch_bounds(12_000, 2, 1000, 3000) == [(k * 2000, (k + 1) * 2000) for k in range(6)]
    assert len(batch_bounds(12_000, 1, 1000, 3000)) == 4
    assert batch_bounds(4960, 2, 1, 40) == [(k * 40, (k + 1) * 40) for k in range(124)]
    assert batch_bounds(10, 2, 1000, 3000) == [(0, 10)]


# -- identical results whichever executor runs them -------------------------------------------


def test_attacker_outcomes_are_the_same_on_every_executor(request):
    task, rule = AttackerTask(), AttackerRule()
    runs = [
        task.run_episodes(rule, 600, 7),  # in-process, one batch
        task.run_episodes(rule, 600, 7, executor=request.getfixturevalue("pool2"), batch_size=250),
        task.run_episodes(rule, 600, 7, executor=request.getfixturevalue("ray_ex"), batch_size=170),
    ]
    ref = runs[0]
    assert 0.5 < float(np.mean(ref.outcome == 0)) < 1.0  # a mix of outcomes, or equality says little
    for other in runs[1:]:
        np.testing.assert_array_equal(other.outcome, ref.outcome)
        np.testing.assert_array_equal(other.end_s, ref.end_s)
        assert other.digest() == ref.digest()
    assert [r.ran_on["executor"] for r in runs] == ["local", "local", "ray"]
    assert [r.ran_on["workers"] for r in runs] == [1, 2, 2]


def _csv(task, traj) -> str:  # noqa: ANN001
    from ldips.api import task_header
    from ldips.data.demos import to_csv

    return to_csv(task_header(task), traj.start, traj.next, traj.inputs, traj.episode, traj.t)


def test_recorded_demonstrations_are_byte_for_byte_the_same(request):
    task, rule = DeflectorTask(), DeflectorRule()
    one = _csv(task, task.record(rule, 30, task.train_seed))
    two = _csv(task, task.record(rule, 30, task.train_seed, executor=request.getfixturevalue("pool2"), batch_size=7))
    ray = _csv(task, task.record(rule, 30, task.train_seed, executor=request.getfixturevalue("ray_ex"), batch_size=4))
    assert one.count("\n") > 1000
    assert one == two == ray


def test_a_stateful_policy_gives_the_same_results_on_every_executor(request):
    task = AttackerTask()
    results = [
        task.record(StepCounter(AttackerRule(), 0, 40), 24, 3, batch_size=24),
        task.record(StepCounter(AttackerRule(), 0, 40), 24, 3, batch_size=5, executor=request.getfixturevalue("pool2")),
        task.record(StepCounter(AttackerRule(), 0, 40), 24, 3, batch_size=7, executor=request.getfixturevalue("ray_ex")),
    ]
    texts = [_csv(task, r) for r in results]
    assert texts[0] == texts[1] == texts[2]
    stateless = _csv(task, task.record(AttackerRule(), 24, 3))
    assert stateless != texts[0]  # the memory changes decisions


def test_highway_results_are_the_same_on_every_executor(request):
    pytest.importorskip("highway_env")
    from ldips.envs.highway.task import PasserTask
    from ldips.envs.highway.policies import ReferencePolicy

    task, ref = PasserTask(), ReferencePolicy()
    runs = [
        task.run(ref, 5, 11),
        task.run(ref, 5, 11, executor=request.getfixturevalue("pool2"), batch_size=2),
        task.run(ref, 5, 11, executor=request.getfixturevalue("ray_ex"), batch_size=3),
    ]
    assert runs[0].outcomes == runs[1].outcomes == runs[2].outcomes
    assert len([k for k, v in runs[0].outcomes.items() if v]) > 1  # a mix of outcomes
    assert len({r.extra["outcome_digest"] for r in runs}) == 1
    texts = [_csv(task, task.record(ref, 2, task.train_seed, batch_size=b, executor=ex))
             for b, ex in ((2, None), (1, request.getfixturevalue("pool2")), (1, request.getfixturevalue("ray_ex")))]
    assert texts[0] == texts[1] == texts[2]
