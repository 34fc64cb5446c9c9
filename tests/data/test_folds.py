"""Episode folds as properties (issue 19): for random episode layouts (ids in any
order, with gaps, rows of episodes interleaved, one row or many per episode),
the folds are disjoint and cover every row, never split an episode, hold as
even a share of the episodes as round-robin allows, and the same seed gives
the same folds."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from ldips.data.demos import Demos
from ldips.data.folds import DEFAULT_FOLDS, MIN_EPISODES, fold_count, folds


def demos_with(episode: np.ndarray | None, n: int) -> Demos:
    zeros = np.zeros(n, dtype=np.int64)
    return Demos("<t>", ("A", "B"), {"x": np.arange(n, dtype=np.float64)}, zeros, zeros, episode, None)


@st.composite
def layouts(draw: st.DrawFn) -> np.ndarray:
    """An episode id per row: distinct ids (any values), each with 1-12 rows, shuffled or in blocks."""
    ids = draw(st.lists(st.integers(-1000, 10**6), min_size=1, max_size=30, unique=True))
    sizes = draw(st.lists(st.integers(1, 12), min_size=len(ids), max_size=len(ids)))
    ep = np.repeat(np.array(ids, dtype=np.int64), sizes)
    if draw(st.booleans()):
        ep = ep[np.random.default_rng(draw(st.integers(0, 2**32 - 1))).permutation(ep.shape[0])]
    return ep


@given(ep=layouts(), k=st.integers(2, 9), seed=st.integers(0, 2**32 - 1))
def test_folds_are_disjoint_cover_every_row_and_keep_episodes_whole(ep, k, seed):
    d = demos_with(ep, ep.shape[0])
    f = folds(d, k, seed)
    assert f is not None and f.shape == (d.n,) and f.dtype.kind == "i"
    assert f.min() >= 0 and f.max() < k  # every row is in exactly one fold of the k
    episodes = np.unique(ep)
    of_episode = {}
    for e in episodes:
        here = set(f[ep == e].tolist())
        assert len(here) == 1, (e, here)  # an episode is never split ...
        of_episode[int(e)] = here.pop()
    for a in range(k):  # ... so no episode is on both sides of any fold
        inside = set(ep[f == a].tolist())
        outside = set(ep[f != a].tolist())
        assert not inside & outside
        assert inside | outside == set(episodes.tolist())
    # dealt round-robin: fold sizes (in episodes) differ by at most one, and none is empty while episodes remain
    sizes = np.bincount(list(of_episode.values()), minlength=k)
    assert sizes.max() - sizes.min() <= 1
    assert np.count_nonzero(sizes) == min(k, len(episodes))
    assert np.array_equal(f, folds(d, k, seed))  # seeded


@given(n=st.integers(1, 60), k=st.integers(2, 9), seed=st.integers(0, 1000))
def test_without_an_episode_column_every_row_is_its_own_episode(n, k, seed):
    f = folds(demos_with(None, n), k, seed)
    assert f is not None
    sizes = np.bincount(f, minlength=k)
    assert sizes.sum() == n and sizes.max() - sizes.min() <= 1


@given(ep=layouts(), asked=st.one_of(st.none(), st.integers(0, 12)))
def test_fold_count_is_what_was_asked_capped_by_the_episodes(ep, asked):
    d = demos_with(ep, ep.shape[0])
    episodes = len(np.unique(ep))
    k = fold_count(d, asked)
    assert 0 <= k <= episodes and k != 1
    if asked is None:
        assert k == (min(DEFAULT_FOLDS, episodes) if episodes >= MIN_EPISODES else 0)
    elif asked >= 2 and episodes >= 2:
        assert k == min(asked, episodes)
    else:
        assert k == 0
    assert folds(d, k, 0) is None if k < 2 else folds(d, k, 0) is not None
