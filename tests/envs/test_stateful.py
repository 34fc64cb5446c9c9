"""The StatefulPolicy protocol (``ldips.envs.base``): both simulators reset a
policy with memory once per batch and tell it which episodes each row of a
step belongs to.

The probe policy counts the steps of every episode and changes its decision
once an episode's own count passes a threshold. If a simulator passed wrong
ids (row positions instead of episode ids once an episode has finished, or
ids from another batch), counts would be charged to the wrong episodes and
the decisions of the batch would differ from those of the same episodes
simulated one at a time (where the only id is 0). The per-episode counts
must also equal the number of decisions recorded for each episode.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pytest

from ldips.envs.base import StatefulPolicy, begin_batch
from ldips.envs.soccer.task import AttackerRule, AttackerTask, DeflectorRule, DeflectorTask
from ldips.envs.soccer.physics import get_physics


class StepCounter:
    """``first`` until an episode has made ``switch`` decisions, then ``inner``'s choice.

    Keeps every batch's final counts in ``history`` and checks the protocol's
    promises on every call.
    """

    def __init__(self, inner, first: int, switch: int) -> None:  # noqa: ANN001
        self.inner, self.first, self.switch = inner, first, switch
        self.count = np.zeros(0, dtype=np.int64)
        self.resets: list[int] = []
        self.history: list[np.ndarray] = []

    def reset(self, episodes: int) -> None:
        if self.resets:
            self.history.append(self.count.copy())
        self.resets.append(episodes)
        self.count = np.zeros(episodes, dtype=np.int64)

    def __call__(self, start: np.ndarray, inputs: Mapping[str, np.ndarray], alive: np.ndarray) -> np.ndarray:
        assert alive.dtype == np.int64 and alive.shape == start.shape
        assert np.all(np.diff(alive) > 0), "alive must be ascending and unique"
        assert alive.size == 0 or (alive[0] >= 0 and alive[-1] < len(self.count))
        self.count[alive] += 1
        chosen = self.inner(start, inputs)
        return np.where(self.count[alive] <= self.switch, self.first, chosen).astype(np.int64)

    def final_counts(self) -> list[np.ndarray]:
        return [*self.history, self.count.copy()]


def test_the_protocol_is_recognised_and_stateless_policies_are_left_alone():
    probe = StepCounter(AttackerRule(), 0, 3)
    assert isinstance(probe, StatefulPolicy)
    assert not isinstance(AttackerRule(), StatefulPolicy)
    step = begin_batch(probe, 5)
    assert probe.resets == [5]
    out = step(np.zeros(2, dtype=np.int64), _attacker_inputs(2), np.array([1, 3]))
    assert out.tolist() == [0, 0] and probe.count.tolist() == [0, 1, 0, 1, 0]
    # A stateless policy is called with two arguments only.
    calls = []
    plain = begin_batch(lambda start, inputs: calls.append(len(start)) or np.zeros(len(start), np.int64), 4)
    plain(np.zeros(3, dtype=np.int64), {}, np.arange(3))
    assert calls == [3]


def _attacker_inputs(n: int) -> dict[str, np.ndarray]:
    far = np.tile([[1.0, 0.0]], (n, 1))
    return {"p_r": np.zeros((n, 2)), "v_r": np.zeros((n, 2)), "h_r": far, "p_b": far * 3,
            "v_b": np.zeros((n, 2)), "p_g": far}


@pytest.mark.parametrize(
    "task, inner, first, switch",
    [
        (AttackerTask(), AttackerRule(), 0, 40),  # Goto for 40 steps, then the rule
        (DeflectorTask(), DeflectorRule(), 2, 25),  # Kick for 25 steps, then the rule
    ],
)
def test_soccer_episodes_see_their_own_memory(task, inner, first, switch):  # noqa: ANN001
    n = 16
    problems = task.problems(n, 3)
    phys = get_physics(None)
    probe = StepCounter(inner, first, switch)
    batch = task.simulate(probe, problems, phys, record=True)
    assert probe.resets == [n]
    assert len(set(batch.end_s.tolist())) > 3  # episodes leave the batch at different times
    decisions = np.bincount(np.concatenate([r[0] for r in batch.rows]), minlength=n)
    assert probe.count.tolist() == decisions.tolist()
    # The same episodes one at a time (the only id is then 0) decide the same.
    stateless = task.simulate(inner, problems, phys, record=True)
    differs = 0
    for i in range(n):
        alone = StepCounter(inner, first, switch)
        one = task.simulate(alone, problems.take(slice(i, i + 1)), phys, record=True)
        assert alone.resets == [1] and alone.count[0] == decisions[i]
        assert one.outcome[0] == batch.outcome[i] and one.end_s[0] == batch.end_s[i]
        mine = [r[3][r[0] == i] for r in batch.rows if np.any(r[0] == i)]
        assert [int(x[0]) for x in mine] == [int(r[3][0]) for r in one.rows]
        theirs = [r[3][r[0] == i] for r in stateless.rows if np.any(r[0] == i)]
        differs += int([int(x[0]) for x in mine] != [int(x[0]) for x in theirs])
    assert differs > 0, "the memory must matter, or the test proves nothing"


def test_a_counter_with_wrong_ids_is_caught():
    """The check above fails for a simulator that passes row positions as ids."""
    task, n = AttackerTask(), 16
    problems = task.problems(n, 3)
    phys = get_physics(None)

    class RowPositions(StepCounter):
        def __call__(self, start, inputs, alive):  # noqa: ANN001, ANN201
            return super().__call__(start, inputs, np.arange(len(start), dtype=np.int64))

    wrong = RowPositions(AttackerRule(), 0, 40)
    batch = task.simulate(wrong, problems, phys, record=True)
    decisions = np.bincount(np.concatenate([r[0] for r in batch.rows]), minlength=n)
    assert wrong.count.tolist() != decisions.tolist()


def test_highway_episodes_see_their_own_memory():
    pytest.importorskip("highway_env")
    from ldips.envs.highway.task import PasserTask
    from ldips.envs.highway.policies import ReferencePolicy
    from ldips.envs.highway.skills import CRUISE

    task = PasserTask()
    n = 5
    probe = StepCounter(ReferencePolicy(), CRUISE, 12)
    batch = task.record(probe, n, 17)
    decisions = np.bincount(batch.episode, minlength=n)
    assert sum(probe.resets) == n
    counts = np.concatenate(probe.final_counts())
    assert counts.tolist() == decisions.tolist()
    # One episode per batch (the single-state path) decides the same.
    alone = StepCounter(ReferencePolicy(), CRUISE, 12)
    single = task.record(alone, n, 17, vectorised=False)
    assert alone.resets == [1] * n
    for name in ("episode", "t", "start", "next"):
        np.testing.assert_array_equal(getattr(batch, name), getattr(single, name))
    stateless = task.record(ReferencePolicy(), n, 17)
    assert len(stateless.next) != len(batch.next) or not np.array_equal(stateless.next, batch.next)
