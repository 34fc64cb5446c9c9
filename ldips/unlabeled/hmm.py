"""Exact inference over each episode's hidden action sequence: forward-backward and Viterbi.

Takes: per-row log emissions (n, A), per-row log transitions (n, A, A) (row t's
``[i, j]`` is log P(action j at t | action i at t - 1, state at t); an episode's
first row reads ``i`` as the action running before it, weighted by a log prior
(E, A)), and the episodes as row index arrays.
Returns: :class:`Posterior` (per-row posteriors, per-episode log-likelihoods)
or the most likely sequences (Viterbi). All in log space; numpy over the
episodes at once (padded), one step of O(A^2) per time step, so O(T A^2).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

NEG_INF = -np.inf


@dataclass(frozen=True)
class Posterior:
    """``gamma[t, a]`` = P(action a at row t | the episode's commands); ``loglik[e]`` = log p(episode e's commands)."""

    gamma: np.ndarray  # float64 (n, A)
    loglik: np.ndarray  # float64 (E,)

    @property
    def total(self) -> float:
        return float(self.loglik.sum())


def _lse(x: np.ndarray, axis: int) -> np.ndarray:
    """logsumexp that keeps -inf where every term is -inf (no warnings)."""
    m = np.max(x, axis=axis, keepdims=True)
    safe = np.where(np.isfinite(m), m, 0.0)
    with np.errstate(divide="ignore"):
        out = np.log(np.sum(np.exp(x - safe), axis=axis, keepdims=True)) + safe
    return np.squeeze(out, axis=axis)


def _pad(episodes: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(E, L) row indices (0 past an episode's end) and (E, L) validity."""
    length = max((len(e) for e in episodes), default=0)
    idx = np.zeros((len(episodes), length), dtype=np.int64)
    valid = np.zeros((len(episodes), length), dtype=bool)
    for k, rows in enumerate(episodes):
        idx[k, : len(rows)] = rows
        valid[k, : len(rows)] = True
    return idx, valid


def _forward(log_emit: np.ndarray, log_trans: np.ndarray, log_prior: np.ndarray, idx: np.ndarray,
             valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(E, L, A) log forward messages and (E,) log-likelihoods."""
    a = log_emit.shape[1]
    e_count, length = idx.shape
    alpha = np.full((e_count, length, a), NEG_INF)
    prev = log_prior
    for t in range(length):
        rows = idx[:, t]
        step = _lse(prev[:, :, None] + log_trans[rows], axis=1) + log_emit[rows]
        alpha[:, t] = np.where(valid[:, t, None], step, NEG_INF)
        prev = np.where(valid[:, t, None], step, prev)
    lengths = valid.sum(axis=1)
    last = alpha[np.arange(e_count), np.maximum(lengths - 1, 0)]
    loglik = np.where(lengths > 0, _lse(last, axis=1), 0.0)
    return alpha, loglik


def log_likelihood(log_emit: np.ndarray, log_trans: np.ndarray, log_prior: np.ndarray,
                   episodes: Sequence[np.ndarray]) -> float:
    """log p(every episode's commands): the forward pass alone."""
    idx, valid = _pad(episodes)
    return float(_forward(log_emit, log_trans, log_prior, idx, valid)[1].sum())


def forward_backward(log_emit: np.ndarray, log_trans: np.ndarray, log_prior: np.ndarray,
                     episodes: Sequence[np.ndarray]) -> Posterior:
    """Posteriors of every row's action and each episode's log-likelihood."""
    n, a = log_emit.shape
    idx, valid = _pad(episodes)
    e_count, length = idx.shape
    alpha, loglik = _forward(log_emit, log_trans, log_prior, idx, valid)
    beta = np.zeros((e_count, length, a))
    for t in range(length - 2, -1, -1):
        nxt = idx[:, t + 1]
        step = _lse(log_trans[nxt] + (log_emit[nxt] + beta[:, t + 1])[:, None, :], axis=2)
        beta[:, t] = np.where(valid[:, t + 1, None], step, 0.0)
    with np.errstate(invalid="ignore"):
        post = np.exp(alpha + beta - loglik[:, None, None])
    gamma = np.zeros((n, a))
    gamma[idx[valid]] = post[valid]
    return Posterior(gamma, loglik)


def viterbi(log_emit: np.ndarray, log_trans: np.ndarray, log_prior: np.ndarray,
            episodes: Sequence[np.ndarray]) -> np.ndarray:
    """The most likely action of every row (int64 (n,)), each episode's sequence jointly;
    ties go to the lower action code."""
    n, a = log_emit.shape
    idx, valid = _pad(episodes)
    e_count, length = idx.shape
    back = np.zeros((e_count, length, a), dtype=np.int64)
    delta = log_prior
    scores = np.full((e_count, length, a), NEG_INF)
    for t in range(length):
        rows = idx[:, t]
        cand = delta[:, :, None] + log_trans[rows]
        back[:, t] = np.argmax(cand, axis=1)
        # The action before the first row is not part of the sequence: summed out, not maximised.
        step = (_lse(cand, axis=1) if t == 0 else np.max(cand, axis=1)) + log_emit[rows]
        scores[:, t] = step
        delta = np.where(valid[:, t, None], step, delta)
    out = np.zeros(n, dtype=np.int64)
    lengths = valid.sum(axis=1)
    for k in range(e_count):
        if lengths[k] == 0:
            continue
        z = int(np.argmax(scores[k, lengths[k] - 1]))
        for t in range(lengths[k] - 1, -1, -1):
            out[idx[k, t]] = z
            z = int(back[k, t, z])
    return out
