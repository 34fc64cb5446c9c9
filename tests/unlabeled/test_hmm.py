"""Forward-backward and Viterbi against brute-force enumeration of every action sequence."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from ldips.unlabeled.hmm import forward_backward, log_likelihood, viterbi


def _case(seed: int, lengths: tuple[int, ...], a: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[np.ndarray]]:
    """Random emissions, row-dependent transitions (some impossible), priors; episodes interleaved in the rows."""
    rng = np.random.default_rng(seed)
    n = sum(lengths)
    emit = rng.normal(0.0, 2.0, (n, a))
    trans = rng.dirichlet(np.ones(a), (n, a))
    trans[rng.random((n, a, a)) < 0.15] = 0.0  # forbidden moves, as `start == A` makes them
    trans[:, :, 0] += 1e-3  # every row keeps one way forward
    trans /= trans.sum(axis=2, keepdims=True)
    prior = np.log(rng.dirichlet(np.ones(a), len(lengths)))
    order = rng.permutation(n)
    episodes, at = [], 0
    for length in lengths:
        episodes.append(np.sort(order[at: at + length]))
        at += length
    with np.errstate(divide="ignore"):
        return emit, np.log(trans), prior, episodes


def _brute(emit, trans, prior, rows) -> tuple[np.ndarray, float, tuple[int, ...]]:  # noqa: ANN001
    a = emit.shape[1]
    joint = {}
    for seq in itertools.product(range(a), repeat=len(rows)):
        lp = 0.0
        prev = None
        for t, (r, z) in enumerate(zip(rows, seq)):
            if t == 0:
                step = np.logaddexp.reduce(prior + trans[r][:, z])
            else:
                step = trans[r][prev, z]
            lp += step + emit[r, z]
            prev = z
        joint[seq] = lp
    total = np.logaddexp.reduce(np.array(list(joint.values())))
    post = np.zeros((len(rows), a))
    for seq, lp in joint.items():
        for t, z in enumerate(seq):
            post[t, z] += np.exp(lp - total)
    best = max(joint, key=lambda s: (joint[s], tuple(-x for x in s)))
    return post, float(total), best


@pytest.mark.parametrize("seed", range(8))
def test_posteriors_and_likelihood_match_enumeration(seed: int) -> None:
    lengths = ((1, 4, 5), (3, 2), (5,), (2, 2, 2, 1))[seed % 4]
    a = 2 + seed % 3
    emit, trans, prior, episodes = _case(seed, lengths, a)
    got = forward_backward(emit, trans, prior, episodes)
    path = viterbi(emit, trans, prior, episodes)
    for k, rows in enumerate(episodes):
        post, total, best = _brute(emit, trans, prior[k], rows)
        np.testing.assert_allclose(got.gamma[rows], post, atol=1e-10)
        assert got.loglik[k] == pytest.approx(total, abs=1e-9)
        assert tuple(path[rows]) == best
    assert log_likelihood(emit, trans, prior, episodes) == pytest.approx(got.total, abs=1e-9)
    np.testing.assert_allclose(got.gamma.sum(axis=1), 1.0)
