"""The contract between simulated tasks and the rest of ldips.

A *task* (robot-soccer attacker, deflector, highway passer, ...) owns a
simulator, a set of skills (the actions a policy chooses among) and the
state inputs a policy may read, each with a kind and a unit. The CLI turns
an `.asp` program into a :data:`BatchPolicy` and hands it to the task; the
task never sees the language.

Takes: a batch policy, an episode count and a seed.
Returns: :class:`RunResult` (outcome counts) or :class:`Trajectories`
(recorded demonstrations, column arrays ready for ``ldips.data.demos.write_csv``).

The episode runner lives here, once for every task (:meth:`Task.run`,
:meth:`Task.record`, :meth:`Task.run_episodes`): it splits problems
``0 .. episodes-1`` of a seed into chunks of :data:`CHUNK_EPISODES` and each
chunk into contiguous batches, hands them to an
:class:`ldips.infra.executor.Executor` (in-process, a local pool or Ray) with the
task, the policy and a :class:`Job` shipped once per worker, reports
progress as batches finish and puts the results back in problem order. A
task supplies only :meth:`Task.simulate_batch` ("simulate problems lo..hi-1
of this job"). Problem ``i`` of a seed is the same problem whatever batch or
worker runs it, so results do not depend on the executor, the number of
workers or the batch size. :meth:`Task.run` keeps only a :class:`Tally` of
the chunks done (counts, end-time sums, first episodes, digest), so its
memory does not depend on the episode count.
"""

from __future__ import annotations

import hashlib
import math
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING, Any, ClassVar, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from ldips.infra.executor import Executor

#: A policy evaluated for a whole batch of states at once.
#: ``policy(start, inputs) -> next`` where ``start`` is an int64 array (n,)
#: of action codes (indices into ``Task.actions``), ``inputs`` maps each input
#: name to a float64 array (n,) for ``num``, (n, 2) for ``vec``, or a bool
#: array (n,) for ``bool``; the result is an int64 array (n,) of action codes.
#: Policies handed to a pool or to Ray (``workers > 1``) must be picklable.
BatchPolicy = Callable[[np.ndarray, Mapping[str, np.ndarray]], np.ndarray]

#: Called with the number of episodes finished since the last call.
EpisodesDone = Callable[[int], None]


@runtime_checkable
class StatefulPolicy(Protocol):
    """A policy with per-episode memory (an LSTM, a counter, a filter).

    Simulators call ``reset(episodes)`` once per batch of episodes they
    simulate (batch-local ids ``0 .. episodes-1``), then the policy once per
    step with a third argument: ``alive``, an int64 array (m,) of the
    ascending batch-local ids of the episodes still running; row ``i`` of
    ``start`` and of every input belongs to episode ``alive[i]``. Worker
    processes each get their own pickled copy of the policy, so memory is
    never shared between batches. Stateless policies (programs) are plain
    :data:`BatchPolicy` callables and are called with two arguments.
    """

    def reset(self, episodes: int) -> None:
        """A new batch of ``episodes`` episodes begins; forget all memory."""

    def __call__(self, start: np.ndarray, inputs: Mapping[str, np.ndarray], alive: np.ndarray) -> np.ndarray:
        """The next action code of each running episode, int64 (m,)."""


@runtime_checkable
class SeededPolicy(StatefulPolicy, Protocol):
    """A stateful policy that draws random numbers (a human-like demonstrator).

    After ``reset`` simulators call ``seed_episodes(seeds)`` with one uint64
    seed per batch-local episode, derived from the problem set's seed and the
    problem's index alone, so that every draw belongs to its episode and the
    results do not depend on batching or workers.
    """

    def seed_episodes(self, seeds: np.ndarray) -> None:
        """The seeds uint64 (episodes,) of the batch just reset."""


#: What a simulator calls once per step: ``step(start, inputs, alive) -> next``.
PolicyStep = Callable[[np.ndarray, Mapping[str, np.ndarray], np.ndarray], np.ndarray]


def begin_batch(policy: BatchPolicy | StatefulPolicy, episodes: int,
                seeds: np.ndarray | None = None) -> PolicyStep:
    """Start a batch of ``episodes`` episodes: the policy as a step function.

    A :class:`StatefulPolicy` is reset and called with ``alive``; any other
    policy is called with ``(start, inputs)`` alone. A :class:`SeededPolicy`
    is given ``seeds`` (uint64 (episodes,), one per problem: see
    :class:`SeededPolicy`); a simulator that has none cannot run it
    (ValueError). Simulators call this once per batch, before the first step.
    """
    if isinstance(policy, StatefulPolicy):
        policy.reset(episodes)
        if isinstance(policy, SeededPolicy):
            if seeds is None:
                raise ValueError("this policy draws random numbers per episode, and this simulator gives no "
                                 "episode seeds")
            policy.seed_episodes(np.asarray(seeds, dtype=np.uint64).reshape(episodes))
        return policy

    def step(start: np.ndarray, inputs: Mapping[str, np.ndarray], alive: np.ndarray) -> np.ndarray:
        return policy(start, inputs)

    return step


@dataclass(frozen=True, slots=True)
class InputSpec:
    """One state input a task provides: ``input NAME : KIND UNIT``."""

    name: str
    kind: str  # "num" | "vec" | "bool"
    unit: str  # as written in .asp, e.g. "m/s"; "" for bool
    doc: str = ""

    def asp(self) -> str:
        """The header line declaring this input."""
        unit = f" {self.unit}" if self.kind != "bool" else ""
        line = f"input {self.name} : {self.kind}{unit}"
        return f"{line:<32} # {self.doc}" if self.doc else line


@dataclass(frozen=True, slots=True)
class RunResult:
    """Outcome counts of ``episodes`` seeded episodes.

    ``outcomes`` maps an outcome name to a count; the counts sum to
    ``episodes``. ``"success"`` is always present; tasks add their own
    failure kinds (``"crash"``, ``"timeout"``, ``"out"``, ...).
    """

    env: str
    episodes: int
    seed: int
    outcomes: Mapping[str, int]
    seconds: float
    extra: Mapping[str, object] = field(default_factory=dict)
    #: the first episode (problem index) that ended in each outcome that occurred
    first: Mapping[str, int] = field(default_factory=dict)

    def rate(self, outcome: str) -> float:
        return self.outcomes.get(outcome, 0) / self.episodes if self.episodes else 0.0

    def ci95(self, outcome: str = "success") -> tuple[float, float]:
        return wilson_interval(self.outcomes.get(outcome, 0), self.episodes)


@dataclass(frozen=True)
class Trajectories:
    """Recorded decisions, one row each (``ldips demos``)."""

    episode: np.ndarray  # int64 (n,)
    t: np.ndarray  # float64 (n,) [s] since the episode began
    start: np.ndarray  # int64 (n,) action codes
    next: np.ndarray  # int64 (n,) action codes
    inputs: Mapping[str, np.ndarray]  # as for BatchPolicy


def wilson_interval(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """95% Wilson score interval of a binomial proportion k/n."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


#: Units per worker the runner aims for, so that a slow batch does not leave
#: the other workers idle at the end.
UNITS_PER_WORKER = 3

#: Episodes the runner hands to the executor at a time: the standard test sets
#: (12,000 at most) fit in one chunk, and a run of any length keeps one chunk's
#: per-episode results at a time.
CHUNK_EPISODES = 24_000


@dataclass(frozen=True)
class Job:
    """What all batches of one call share (shipped once per worker with the task and policy).

    Problems ``0 .. episodes-1`` of ``seed``; ``record`` keeps every decision;
    ``options`` are task-specific switches as sorted ``(name, value)`` pairs
    (highway: ``vectorised``).
    """

    episodes: int
    seed: int
    physics: str | None = None
    record: bool = False
    options: tuple[tuple[str, Any], ...] = ()

    def option(self, name: str, default: Any = None) -> Any:
        return dict(self.options).get(name, default)


@dataclass(frozen=True)
class Batch:
    """What simulating problems ``lo .. lo+k-1`` of a job gives, in problem order."""

    outcome: np.ndarray  # int64 (k,): index into Task.outcomes
    end_s: np.ndarray  # float64 (k,): simulated time at which the episode ended [s]
    trajectories: Trajectories | None = None  # with Job.record; ``episode`` = problem index


@dataclass(frozen=True)
class Episodes:
    """Per-episode results of problems ``0 .. n-1`` of a seed, in problem order."""

    outcome: np.ndarray  # int64 (n,): index into Task.outcomes
    end_s: np.ndarray  # float64 (n,) [s]
    seconds: float  # wall time
    cpu_s: float  # CPU time of the simulation, all workers
    ran_on: Mapping[str, object]  # Executor.describe(): executor and workers
    trajectories: Trajectories | None = None

    def digest(self) -> str:
        """A fingerprint of the per-episode outcomes: equal digests, the same episodes won."""
        return hashlib.sha1(np.asarray(self.outcome, dtype=np.uint8).tobytes()).hexdigest()[:16]


class Tally:
    """What :meth:`Task.run` keeps of the episodes it ran, added chunk by chunk in problem order.

    Per outcome code: the count, the exact sum of the end times (so means do
    not depend on how the episodes were chunked) and the first episode; and
    the :meth:`Episodes.digest` of all outcomes so far.
    """

    def __init__(self, outcomes: int) -> None:
        self.episodes = 0
        self.counts = np.zeros(outcomes, dtype=np.int64)
        self.first: list[int | None] = [None] * outcomes
        self._sums: list[list[float]] = [[] for _ in range(outcomes)]
        self._sha = hashlib.sha1()

    def add(self, outcome: np.ndarray, end_s: np.ndarray) -> None:
        """The next ``len(outcome)`` episodes: outcome codes int64 (k,) and end times float64 (k,) [s]."""
        self._sha.update(np.asarray(outcome, dtype=np.uint8).tobytes())
        for code in np.unique(outcome):
            where = np.flatnonzero(outcome == code)
            c = int(code)
            self.counts[c] += len(where)
            if self.first[c] is None:
                self.first[c] = self.episodes + int(where[0])
            self._sums[c] = exact_sum(self._sums[c], end_s[where])
        self.episodes += len(outcome)

    def mean_end_s(self, codes: Sequence[int] | None = None) -> float | None:
        """The mean end time of the episodes with outcome in ``codes`` (None: all); None without any."""
        codes = range(len(self.counts)) if codes is None else codes
        n = int(sum(self.counts[c] for c in codes))
        return math.fsum(p for c in codes for p in self._sums[c]) / n if n else None

    def digest(self) -> str:
        """As :meth:`Episodes.digest` of the same episodes."""
        return self._sha.hexdigest()[:16]


def exact_sum(parts: list[float], values: np.ndarray) -> list[float]:
    """Non-overlapping floats whose sum is exactly ``sum(parts) + sum(values)``
    (``math.fsum`` of them is the correctly rounded total, whatever the order of addition)."""
    xs = parts + np.asarray(values, dtype=np.float64).tolist()
    out: list[float] = []
    while True:
        # Each fsum is exact before its one rounding: what it leaves out is the next part.
        s = math.fsum(xs + [-p for p in out])
        if s == 0.0 or not math.isfinite(s):
            return out if s == 0.0 else [s]
        out.append(s)


def batch_bounds(episodes: int, workers: int, smallest: int, largest: int) -> list[tuple[int, int]]:
    """Contiguous ``(lo, hi)`` batches covering ``0 .. episodes-1``.

    At most ``largest`` episodes each; with several workers, enough batches
    for :data:`UNITS_PER_WORKER` each as long as every batch keeps at least
    ``smallest`` episodes (below that the per-batch overhead dominates).
    """
    if episodes <= 0:
        return []
    n = -(-episodes // largest)
    if workers > 1:
        n = max(n, min(workers * UNITS_PER_WORKER, episodes // max(1, smallest)))
    return even_shares(episodes, n)


def even_shares(episodes: int, n: int) -> list[tuple[int, int]]:
    """``0 .. episodes-1`` as at most ``n`` contiguous ``(lo, hi)`` ranges of (nearly) equal size."""
    n = max(1, n)
    cuts = [episodes * k // n for k in range(n + 1)]
    return [(lo, hi) for lo, hi in zip(cuts[:-1], cuts[1:]) if hi > lo]


def concat_trajectories(parts: Sequence[Trajectories], names: Sequence[str]) -> Trajectories:
    """Batches of recorded decisions, one after the other (already in problem order)."""
    if not parts:
        empty = np.zeros(0)
        return Trajectories(np.zeros(0, dtype=np.int64), empty, np.zeros(0, dtype=np.int64),
                            np.zeros(0, dtype=np.int64), {name: empty for name in names})
    return Trajectories(
        episode=np.concatenate([p.episode for p in parts]),
        t=np.concatenate([p.t for p in parts]),
        start=np.concatenate([p.start for p in parts]),
        next=np.concatenate([p.next for p in parts]),
        inputs={name: np.concatenate([p.inputs[name] for p in parts]) for name in names},
    )


def _executor_for(workers: int) -> Executor:
    from ldips.infra.executor import LocalExecutor

    return LocalExecutor(workers)


def _simulate_unit(shared: tuple[Task, BatchPolicy, Job], unit: tuple[int, int]) -> tuple[Batch, float]:
    """Executor work unit: one batch, and the CPU seconds it took."""
    task, policy, job = shared
    lo, hi = unit
    cpu = time.process_time()
    batch = task.simulate_batch(policy, job, lo, hi)
    return batch, time.process_time() - cpu


class Capability(Enum):
    """What a task can do beyond running and recording episodes (declared in
    :attr:`Task.capabilities`; the task then overrides the method of that name)."""

    #: :meth:`Task.heatmap`: the success rate over start positions, drawn (``ldips run --heatmap``)
    HEATMAP = "heatmap"
    #: :meth:`Task.record_corrections`: the states a policy visits, labelled by a
    #: look-ahead in the simulator (``ldips demos --oracle``)
    CORRECTIONS = "corrections"


class Task(ABC):
    """A simulated task that a program can be run on."""

    #: ``--env`` name, e.g. "soccer-attacker".
    name: str
    #: Skill names, in the order of action codes.
    actions: tuple[str, ...]
    #: Inputs the task computes at every decision.
    inputs: tuple[InputSpec, ...]
    #: Outcome names, in code order (``Batch.outcome`` indexes this); "success" first.
    outcomes: tuple[str, ...]
    #: Size and seed of the standard test set (``ldips run`` default).
    standard_episodes: int
    standard_seed: int
    #: Seed of the training problems used by ``ldips demos`` by default;
    #: drawn apart from the test set.
    train_seed: int
    #: Simulated time between two decisions [s] (the policy is called once per decision);
    #: the demonstrators' times (reaction delay, ...) are converted with it.
    decision_s: float
    #: Names accepted by ``--physics``; the first is the default.
    physics_profiles: tuple[str, ...] = ("default",)
    #: Smallest and largest batch the runner makes (episodes): a batch is
    #: simulated in lock-step, so it must be large enough to amortise the
    #: per-step overhead and small enough to spread over workers.
    batch_episodes: tuple[int, int] = (1, 40)
    #: Modules the simulation imports (checked before any batch runs, so a
    #: missing extra is one clear error, not one per worker).
    requires: tuple[str, ...] = ()
    #: Modules drawing an episode or a heatmap imports (an animation needs Pillow too).
    draws_with: tuple[str, ...] = ("PIL",)
    #: What each outcome means (``ldips envs``).
    outcome_docs: ClassVar[Mapping[str, str]] = {}
    #: What the task can do beyond running and recording (:class:`Capability`).
    capabilities: frozenset[Capability] = frozenset()
    #: Keyword options ``run``/``record`` accept and pass on in ``Job.options``.
    run_options: tuple[str, ...] = ()

    def header_text(self) -> str:
        """The `.asp` header a program for this task must be written against."""
        lines = [f"actions {', '.join(self.actions)}"]
        lines += [spec.asp() for spec in self.inputs]
        return "\n".join(lines) + "\n"

    # -- what a task supplies ---------------------------------------------------

    @abstractmethod
    def simulate_batch(self, policy: BatchPolicy, job: Job, lo: int, hi: int) -> Batch:
        """Simulate problems ``lo .. hi-1`` of ``job`` as one batch (one ``begin_batch``).

        Runs in a worker process or in the caller's; must depend on nothing
        but its arguments (problem ``i`` is the same in every batch).
        """

    def summarize(self, tally: Tally, job: Job) -> dict[str, object]:
        """Task-specific entries of :attr:`RunResult.extra`, from what :meth:`run` kept of the episodes."""
        return {}

    def prepare(self, job: Job) -> None:
        """Refuse a job before any batch runs: unknown physics, a missing extra."""
        if job.physics is not None and job.physics not in self.physics_profiles:
            raise ValueError(f"unknown physics profile {job.physics!r} for {self.name}; "
                             f"known: {', '.join(self.physics_profiles)}")
        if self.requires:
            from ldips.infra.extras import require

            require(self.requires, f"the {self.name} task")

    @abstractmethod
    def render(
        self, policy: BatchPolicy, seed: int, path: str, *, physics: str | None = None, episode: int = 0
    ) -> None:
        """Draw problem ``episode`` of ``seed`` to ``path`` (.gif animation or .png last frame):
        the same episode as :meth:`run`'s of that index."""

    def heatmap(self, policy: BatchPolicy, path: str, *, episodes: int | None = None, seed: int | None = None,
                workers: int = 1, executor: Executor | None = None, physics: str | None = None,
                progress: EpisodesDone | None = None) -> np.ndarray:
        """The success rate over start positions of ``episodes`` problems of ``seed``,
        drawn to ``path`` (tasks with :attr:`Capability.HEATMAP`)."""
        raise NotImplementedError(f"{self.name} draws no heatmap")

    def record_corrections(self, policy: BatchPolicy, episodes: int, seed: int, *, physics: str | None = None,
                           progress: EpisodesDone | None = None, workers: int = 1,
                           executor: Executor | None = None) -> Trajectories:
        """The states ``policy`` visits in ``episodes`` problems of ``seed``, each labelled
        with the action a look-ahead finds best (tasks with :attr:`Capability.CORRECTIONS`)."""
        raise NotImplementedError(f"{self.name} has no corrections oracle")

    # -- the runner -------------------------------------------------------------

    def _chunks(
        self,
        policy: BatchPolicy,
        episodes: int,
        seed: int,
        *,
        ex: Executor,
        physics: str | None,
        progress: EpisodesDone | None,
        batch_size: int | None,
        record: bool,
        options: Mapping[str, Any],
    ) -> Iterator[tuple[list[Batch], float]]:
        """Problems ``0 .. episodes-1`` of ``seed``, simulated on ``ex`` a chunk at a time: each
        chunk's batches (in problem order) and their CPU seconds. See :meth:`run_episodes`."""
        unknown = sorted(set(options) - set(self.run_options))
        if unknown:
            raise TypeError(f"{self.name}: unknown option(s) {', '.join(unknown)}")
        if batch_size is not None and batch_size < 1:
            raise ValueError(f"batch_size must be at least 1, not {batch_size}")
        job = Job(episodes, seed, physics, record, tuple(sorted(options.items())))
        self.prepare(job)
        # Chunks of whole batches (with batch_size), so that the batches are those of an unchunked run.
        chunk = CHUNK_EPISODES if batch_size is None else -(-CHUNK_EPISODES // batch_size) * batch_size
        shared = (self, policy, job)  # one object: workers load it once for all chunks
        for first in range(0, episodes, chunk):
            n = min(chunk, episodes - first)
            if batch_size is not None:
                local = [(lo, min(lo + batch_size, n)) for lo in range(0, n, batch_size)]
            else:
                local = batch_bounds(n, ex.workers, *self.batch_episodes)
            bounds = [(first + lo, first + hi) for lo, hi in local]

            def tick(index: int, result: tuple[Batch, float], bounds: list[tuple[int, int]] = bounds) -> None:
                if progress is not None:
                    lo, hi = bounds[index]
                    progress(hi - lo)

            results = ex.map(_simulate_unit, bounds, shared=shared, on_result=tick)
            for (lo, hi), (b, _) in zip(bounds, results):
                if len(b.outcome) != hi - lo or len(b.end_s) != hi - lo:
                    raise RuntimeError(f"{self.name}: batch {lo}..{hi} returned {len(b.outcome)} episodes")
            yield [b for b, _ in results], float(sum(c for _, c in results))

    def run_episodes(
        self,
        policy: BatchPolicy,
        episodes: int,
        seed: int,
        *,
        workers: int = 1,
        executor: Executor | None = None,
        physics: str | None = None,
        progress: EpisodesDone | None = None,
        batch_size: int | None = None,
        record: bool = False,
        **options: Any,
    ) -> Episodes:
        """Simulate problems ``0 .. episodes-1`` of ``seed``; per-episode results in problem order.

        ``executor``: who runs the batches (kept open: the caller closes it);
        without one, a local pool of ``workers`` processes is made for this
        call (``workers=1``: in this process). ``batch_size`` fixes the batch
        size (default: :attr:`batch_episodes` and the worker count decide).
        ``progress(k)`` is called as each batch of ``k`` episodes finishes.
        ``options`` are passed to :meth:`simulate_batch` in :attr:`Job.options`.
        """
        began = time.perf_counter()
        ex = executor if executor is not None else _executor_for(workers)
        batches: list[Batch] = []
        cpu = 0.0
        try:
            for part, part_cpu in self._chunks(policy, episodes, seed, ex=ex, physics=physics,
                                               progress=progress, batch_size=batch_size, record=record,
                                               options=options):
                batches += part
                cpu += part_cpu
        finally:
            if executor is None:
                ex.close()
        empty_i, empty_f = np.zeros(0, dtype=np.int64), np.zeros(0)
        return Episodes(
            outcome=np.concatenate([empty_i] + [np.asarray(b.outcome, dtype=np.int64) for b in batches]),
            end_s=np.concatenate([empty_f] + [np.asarray(b.end_s, dtype=np.float64) for b in batches]),
            seconds=time.perf_counter() - began,
            cpu_s=cpu,
            ran_on=ex.describe(),
            trajectories=concat_trajectories([b.trajectories for b in batches if b.trajectories is not None],
                                             [spec.name for spec in self.inputs]) if record else None,
        )

    def run(
        self,
        policy: BatchPolicy,
        episodes: int,
        seed: int,
        *,
        workers: int = 1,
        executor: Executor | None = None,
        physics: str | None = None,
        progress: EpisodesDone | None = None,
        batch_size: int | None = None,
        **options: Any,
    ) -> RunResult:
        """Run ``episodes`` problems drawn from ``seed`` and count outcomes.

        The episodes stream: a chunk at a time is simulated and added to a
        :class:`Tally`, so memory does not grow with ``episodes``.
        ``extra`` holds the task's own statistics (:meth:`summarize`), the
        executor and worker count, ``cpu_s`` (simulation CPU seconds, all
        workers) and ``outcome_digest`` (:meth:`Episodes.digest`).
        """
        began = time.perf_counter()
        ex = executor if executor is not None else _executor_for(workers)
        tally = Tally(len(self.outcomes))
        cpu = 0.0
        try:
            for part, part_cpu in self._chunks(policy, episodes, seed, ex=ex, physics=physics,
                                               progress=progress, batch_size=batch_size, record=False,
                                               options=options):
                for b in part:
                    tally.add(np.asarray(b.outcome, dtype=np.int64), np.asarray(b.end_s, dtype=np.float64))
                cpu += part_cpu
        finally:
            if executor is None:
                ex.close()
        job = Job(episodes, seed, physics, False, tuple(sorted(options.items())))
        counts = {name: int(tally.counts[code]) for code, name in enumerate(self.outcomes)}
        first = {name: i for name, i in zip(self.outcomes, tally.first) if i is not None}
        extra = {**self.summarize(tally, job), **ex.describe(), "cpu_s": cpu, "outcome_digest": tally.digest()}
        return RunResult(self.name, episodes, seed, counts, time.perf_counter() - began, extra, first)

    def record(
        self,
        policy: BatchPolicy,
        episodes: int,
        seed: int,
        *,
        workers: int = 1,
        executor: Executor | None = None,
        physics: str | None = None,
        progress: EpisodesDone | None = None,
        batch_size: int | None = None,
        **options: Any,
    ) -> Trajectories:
        """Every decision of ``episodes`` problems drawn from ``seed``: rows grouped
        by episode (problem index), in time order within each."""
        eps = self.run_episodes(policy, episodes, seed, workers=workers, executor=executor, physics=physics,
                                progress=progress, batch_size=batch_size, record=True, **options)
        assert eps.trajectories is not None
        return eps.trajectories
