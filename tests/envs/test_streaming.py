"""``Task.run`` streams its episodes (issue 22, item 3): a chunk at a time is simulated and
tallied, so memory does not grow with the count, and the results are those of the
per-episode arrays whatever the chunk size, the batch size or the worker count."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import ldips.envs.base as base
from ldips.envs.base import Tally, exact_sum
from ldips.envs.soccer.task import SUCCESS, AttackerRule, AttackerTask, DeflectorRule, DeflectorTask, ProblemReader
from ldips.infra.executor import LocalExecutor

FIELDS = ("p_r", "th_r", "p_b", "v_b", "release_s", "cell", "noise_seed")


def _summary(r: base.RunResult) -> tuple:
    return (dict(r.outcomes), r.extra["outcome_digest"], r.extra["mean_goal_time_s"], dict(r.first))


@pytest.mark.parametrize("task, rule", [(AttackerTask(), AttackerRule()), (DeflectorTask(), DeflectorRule())],
                         ids=["attacker", "deflector"])
def test_chunked_runs_equal_the_unchunked_one(monkeypatch: pytest.MonkeyPatch, task, rule) -> None:  # noqa: ANN001
    whole = task.run(rule, 200, 4)
    eps = task.run_episodes(rule, 200, 4)
    # What the tally keeps is what the per-episode arrays say.
    assert dict(whole.outcomes) == {k: int(np.sum(eps.outcome == c)) for c, k in enumerate(task.outcomes)}
    assert whole.extra["outcome_digest"] == eps.digest()
    assert whole.extra["mean_goal_time_s"] == pytest.approx(float(eps.end_s[eps.outcome == SUCCESS].mean()),
                                                            rel=1e-12)
    assert whole.first["success"] == int(np.flatnonzero(eps.outcome == SUCCESS)[0])
    assert whole.first["out"] == int(np.flatnonzero(eps.outcome == task.outcomes.index("out"))[0])
    monkeypatch.setattr(base, "CHUNK_EPISODES", 70)  # 3 chunks, the last of 60
    assert _summary(task.run(rule, 200, 4)) == _summary(whole)
    with LocalExecutor(2) as ex:  # batches of 20 spread over two workers, 3 chunks
        assert _summary(task.run(rule, 200, 4, executor=ex, batch_size=20)) == _summary(whole)
    chunked = task.run_episodes(rule, 200, 4)
    assert np.array_equal(chunked.outcome, eps.outcome) and np.array_equal(chunked.end_s, eps.end_s)


def test_progress_counts_every_episode_of_every_chunk(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(base, "CHUNK_EPISODES", 50)
    ticks: list[int] = []
    AttackerTask().run(AttackerRule(), 120, 0, progress=ticks.append)
    assert sum(ticks) == 120 and len(ticks) == 3


def test_a_run_of_any_length_starts_at_once() -> None:
    """10^12 episodes: the first batch is simulated and reported at once (before streaming,
    the batch list and the problem set of every episode were built first: minutes, gigabytes)."""

    class Enough(Exception):
        pass

    def stop(k: int) -> None:
        raise Enough(k)

    with pytest.raises(Enough):
        AttackerTask().run(AttackerRule(), 10**12, 0, progress=stop, batch_size=10)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(min_value=-1e12, max_value=1e12, allow_nan=False), max_size=60),
       st.lists(st.integers(min_value=0, max_value=60), max_size=6))
def test_exact_sum_does_not_depend_on_the_chunks(values: list[float], cuts: list[int]) -> None:
    parts: list[float] = []
    edges = sorted({0, len(values), *(min(c, len(values)) for c in cuts)})
    for lo, hi in zip(edges[:-1], edges[1:]):
        parts = exact_sum(parts, np.array(values[lo:hi]))
    assert math.fsum(parts) == math.fsum(values)


def test_tally_means_and_firsts() -> None:
    t = Tally(3)
    t.add(np.array([2, 0, 2]), np.array([1.0, 2.0, 3.0]))
    t.add(np.array([0, 0]), np.array([0.1, 0.2]))
    assert t.counts.tolist() == [3, 0, 2] and t.first == [1, None, 0]
    assert t.mean_end_s([0]) == pytest.approx(2.3 / 3, rel=1e-15) and t.mean_end_s([1]) is None
    assert t.mean_end_s() == pytest.approx(6.3 / 5, rel=1e-15)


@pytest.mark.parametrize("task", [AttackerTask(), DeflectorTask()], ids=["attacker", "deflector"])
def test_problem_ranges_are_the_prefix_problems(task) -> None:  # noqa: ANN001
    """Problem i depends on the seed and i alone (the attacker's second round of the grid included)."""
    whole = task.problems(25_000, 7)
    reader = ProblemReader(task, 7)
    for lo, hi in [(0, 3), (3, 11_999), (11_999, 12_001), (24_000, 25_000), (100, 100), (5, 9)]:
        got = reader.take(lo, hi)
        assert all(np.array_equal(getattr(got, f), getattr(whole, f)[lo:hi]) for f in FIELDS), (lo, hi)
    assert all(np.array_equal(getattr(task.problems(13_000, 7), f), getattr(whole, f)[:13_000]) for f in FIELDS)
