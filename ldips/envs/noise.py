"""Per-episode noise streams (the soccer simulator, the demonstrators): counter-based, so batches cannot mix them.

Stage: noise source. Takes an episode's 64-bit noise seed (one per row, see
the soccer ``Problems.noise_seed``), a counter (the control step, or step and substep)
and a stream number (which quantity the noise is for); returns standard
normal or uniform draws. A draw is a pure function of (seed, counter,
stream, component): it does not depend on which other episodes share the
batch, on how many draws were made before, or on which process runs the
episode, so results are the same in one batch, in chunks or on any worker,
and a look-ahead that copies an episode's state sees the same future noise
(``ldips.envs.soccer.oracle``).

The hash is SplitMix64's finaliser (Steele, Lea and Flood 2014), applied to
the seed combined with the counter, stream and component; two independent
32-bit halves of a hash give two normals by the Box-Muller transform.
"""

from __future__ import annotations

import numpy as np

_MASK = 0xFFFFFFFFFFFFFFFF
_GOLDEN = 0x9E3779B97F4A7C15
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31, _S32 = (np.uint64(k) for k in (30, 27, 31, 32))
_LOW32 = np.uint64(0xFFFFFFFF)

#: Stream numbers: one per noisy quantity, so no two quantities share a draw
#: (soccer physics and perception; then the human-like demonstrator's
#: perception, reaction delay, hesitation, slips and the slip's action,
#: :mod:`ldips.envs.demonstrators`).
SEEN, KICK, SLIP, DRIVE_GAIN = range(1, 5)
DEMO_SEEN, DEMO_DELAY, DEMO_COMMIT, DEMO_SLIP, DEMO_SLIP_ACTION = range(16, 21)


def mix(x: np.ndarray) -> np.ndarray:
    """SplitMix64's finaliser of uint64 values (numpy arrays wrap silently)."""
    x = np.asarray(x, dtype=np.uint64)
    x = (x ^ (x >> _S30)) * _M1
    x = (x ^ (x >> _S27)) * _M2
    return x ^ (x >> _S31)


def _mix_int(x: int) -> int:
    """One SplitMix64 output for a Python int (add the golden gamma, then the finaliser)."""
    x = (x + _GOLDEN) & _MASK
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & _MASK
    return x ^ (x >> 31)


def episode_seeds(seed: int, episodes: int, first: int = 0) -> np.ndarray:
    """Noise seeds uint64 (episodes,) of episodes ``first ..`` of the problem set of ``seed``.

    Episode ``i``'s seed depends on ``seed`` and ``i`` alone, so the first N
    problems of a set keep their noise however many are drawn.
    """
    base = np.uint64(_mix_int(seed & _MASK))
    index = np.arange(first, first + episodes, dtype=np.uint64)
    return mix(mix(index + np.uint64(_GOLDEN)) ^ base)


def _hash(seeds: np.ndarray, counter: int, stream: int, k: int) -> np.ndarray:
    """uint64 (n, k): one hash per seed and component of (counter, stream)."""
    # counter < 2**40, stream < 2**16, component < 2**8: disjoint bit fields.
    keys = np.array([_mix_int((counter << 24) | (stream << 8) | j) for j in range(k)], dtype=np.uint64)
    return mix(np.asarray(seeds, dtype=np.uint64)[:, None] ^ keys[None, :])


def uniform(seeds: np.ndarray, counter: int, stream: int, k: int = 1) -> np.ndarray:
    """Uniform draws in (0, 1), float (n, k): one row per seed."""
    return ((_hash(seeds, counter, stream, k) >> _S32).astype(np.float64) + 0.5) * 2.0**-32


def normal(seeds: np.ndarray, counter: int, stream: int, k: int = 1) -> np.ndarray:
    """Standard normal draws, float (n, k): one row per seed.

    Box-Muller on the two 32-bit halves of one hash gives two normals per
    pair: the components are the pairs' cosine terms, then their sine terms,
    cut to ``k`` (32-bit uniforms cut the tails at 6.7 standard deviations).
    """
    h = _hash(seeds, counter, stream, (k + 1) // 2)
    u1 = ((h >> _S32).astype(np.float64) + 0.5) * 2.0**-32
    u2 = (h & _LOW32).astype(np.float64) * 2.0**-32
    r = np.sqrt(-2.0 * np.log(u1))
    a = 2.0 * np.pi * u2
    return np.concatenate([r * np.cos(a), r * np.sin(a)], axis=1)[:, :k]


def branch_seeds(seeds: np.ndarray, step: int, branch: int) -> np.ndarray:
    """Seeds of an alternative future of each episode from ``step`` on (branch 0, 1, ...).

    A look-ahead that must not know the episode's own future noise replaces
    its seeds by these: same past, a fresh but reproducible future.
    """
    key = np.uint64(_mix_int((1 << 63) | (step << 24) | (branch & 0xFFFFFF)))
    return mix(np.asarray(seeds, dtype=np.uint64) ^ key)


def per_row(seeds: np.ndarray, counters: np.ndarray, salt: int = 0) -> np.ndarray:
    """Seeds uint64 (n,) of each row's own counter (``counters`` (n,), e.g. its decision step).

    For streams whose rows are not in lock-step: ``uniform(per_row(s, c), 0, stream)``
    is a pure function of (seed, counter, salt, stream) like the draws above.
    """
    c = np.asarray(counters, dtype=np.uint64)
    key = mix(c * np.uint64(_GOLDEN) + np.uint64(_mix_int(salt & _MASK)))
    return mix(np.asarray(seeds, dtype=np.uint64) ^ key)
