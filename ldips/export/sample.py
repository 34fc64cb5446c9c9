"""States for checking an exported program against the evaluator: many, and near its thresholds.

Takes: a checked program, a number of states, a seed and optionally
demonstrations (their rows and ranges seed the draws).
Returns: :class:`States` (input columns as the evaluator takes them, ``start``
codes), deterministic for a seed.

A quarter of the states are drawn uniformly in a box around the values that
matter (the demonstrations' ranges widened, or the thresholds' magnitudes);
a third lie on a threshold's boundary (between two drawn states, bisected
until the compared feature equals the threshold to the last bits, so the
comparison is decided by rounding); a quarter are demonstrated rows nudged
by 0, 1e-12 or 1e-3 of their size; the rest carry special values in one
component (0, -0, NaN, +-inf, the largest and smallest doubles).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ldips.lang.checker import Checked
from ldips.lang.interp import values
from ldips.lang.thresholds import comparisons
from ldips.lang.types import Num, Vec

if TYPE_CHECKING:
    from ldips.data.demos import Demos

_SPECIAL = np.array([0.0, -0.0, math.nan, math.inf, -math.inf, 1.7976931348623157e308, 5e-324, -1e-300])


@dataclass(frozen=True)
class States:
    inputs: dict[str, np.ndarray]
    start: np.ndarray  # int64 (n,)

    @property
    def n(self) -> int:
        return int(self.start.shape[0])


def _box(checked: Checked, demos: Demos | None) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per input, (low, high) per component."""
    policy = checked.file.policy
    assert policy is not None
    scale = max([abs(c.value) for c in comparisons(policy)] + [1.0]) * 3
    out = {}
    for name, typ in checked.header.inputs:
        width = 2 if isinstance(typ, Vec) else 1
        lo, hi = np.full(width, -scale), np.full(width, scale)
        if demos is not None and name in demos.inputs and isinstance(typ, (Num, Vec)):
            col = np.asarray(demos.inputs[name], dtype=np.float64).reshape(demos.n, width)
            ok = np.isfinite(col).all(axis=1)
            if ok.any():
                a, b = col[ok].min(axis=0), col[ok].max(axis=0)
                pad = 0.5 * (b - a) + 0.1
                lo, hi = a - pad, b + pad
        out[name] = (lo, hi)
    return out


def _uniform(checked: Checked, box: dict[str, tuple[np.ndarray, np.ndarray]], n: int,
             rng: np.random.Generator) -> dict[str, np.ndarray]:
    env: dict[str, np.ndarray] = {}
    for name, typ in checked.header.inputs:
        if isinstance(typ, (Num, Vec)):
            lo, hi = box[name]
            v = rng.uniform(lo, hi, size=(n, len(lo)))
            env[name] = v if isinstance(typ, Vec) else v[:, 0]
        else:
            env[name] = rng.random(n) < 0.5
    return env


def _boundary(checked: Checked, box: dict[str, tuple[np.ndarray, np.ndarray]], n: int,
              rng: np.random.Generator) -> dict[str, np.ndarray]:
    """States where some threshold's feature equals the threshold (as far as bisection in doubles goes)."""
    policy = checked.file.policy
    assert policy is not None
    actions = checked.header.actions
    found = list(comparisons(policy))
    if not found:
        return _uniform(checked, box, n, rng)
    parts = []
    per = -(-n // len(found))
    start = np.zeros(per, dtype=np.int64)
    pool = 8 * per
    cands = _uniform(checked, box, pool, rng)
    for c in found:
        other, value = c.feature, c.value
        # Pair a state below the threshold with one above it, so the segment between crosses it.
        g0 = np.asarray(values(other, cands, np.zeros(pool, dtype=np.int64), actions), dtype=np.float64) - value
        below, above = np.flatnonzero(g0 < 0), np.flatnonzero(g0 > 0)
        if below.size and above.size:
            ia, ib = rng.choice(below, per), rng.choice(above, per)
        else:
            ia, ib = rng.integers(0, pool, per), rng.integers(0, pool, per)
        a = {k: v[ia] for k, v in cands.items()}
        b = {k: v[ib] for k, v in cands.items()}

        def at(lam: np.ndarray, a: dict[str, np.ndarray] = a, b: dict[str, np.ndarray] = b) -> dict[str, np.ndarray]:
            out = {}
            for name, typ in checked.header.inputs:
                if isinstance(typ, (Num, Vec)):
                    w = lam[:, None] if isinstance(typ, Vec) else lam
                    out[name] = a[name] + w * (b[name] - a[name])
                else:
                    out[name] = a[name]
            return out

        def g(lam: np.ndarray, other=other, at=at, t: float = value) -> np.ndarray:  # noqa: ANN001
            return np.asarray(values(other, at(lam), start, actions), dtype=np.float64) - t

        lo, hi = np.zeros(per), np.ones(per)
        glo = g(lo)
        for _ in range(64):
            mid = (lo + hi) / 2
            gm = g(mid)
            same = np.sign(gm) == np.sign(glo)
            lo, hi = np.where(same, mid, lo), np.where(same, hi, mid)
            glo = np.where(same, gm, glo)
        parts.append(at(np.where(rng.random(per) < 0.5, lo, hi)))
    return {k: np.concatenate([p[k] for p in parts])[:n] for k in parts[0]}


def _nudged(checked: Checked, demos: Demos, n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    rows = rng.integers(0, demos.n, size=n)
    env = {}
    for name, typ in checked.header.inputs:
        v = np.asarray(demos.inputs[name])[rows]
        if isinstance(typ, (Num, Vec)):
            size = rng.choice([0.0, 1e-12, 1e-3], size=n)
            size = size[:, None] if v.ndim == 2 else size
            v = v.astype(np.float64) * (1 + size * rng.standard_normal(v.shape))
        env[name] = v
    return env


def _special(checked: Checked, box: dict[str, tuple[np.ndarray, np.ndarray]], n: int,
             rng: np.random.Generator) -> dict[str, np.ndarray]:
    env = _uniform(checked, box, n, rng)
    numeric = [name for name, typ in checked.header.inputs if isinstance(typ, (Num, Vec))]
    if not numeric:
        return env
    which = rng.integers(0, len(numeric), size=n)
    special = _SPECIAL[rng.integers(0, len(_SPECIAL), size=n)]
    for k, name in enumerate(numeric):
        rows = which == k
        col = env[name]
        if col.ndim == 2:
            comp = rng.integers(0, 2, size=n)
            col[rows & (comp == 0), 0] = special[rows & (comp == 0)]
            col[rows & (comp == 1), 1] = special[rows & (comp == 1)]
        else:
            col[rows] = special[rows]
    return env


def sample_states(checked: Checked, n: int, seed: int = 0, demos: Demos | None = None) -> States:
    """``n`` states (see the module docstring), ``start`` uniform over the actions."""
    rng = np.random.default_rng(seed)
    box = _box(checked, demos)
    sizes = [n // 4, n // 3, n // 4 if demos is not None and demos.n else 0]
    sizes.append(n - sum(sizes))
    with np.errstate(all="ignore"):
        parts = [_uniform(checked, box, sizes[0], rng), _boundary(checked, box, sizes[1], rng)]
        if sizes[2]:
            assert demos is not None
            parts.append(_nudged(checked, demos, sizes[2], rng))
        parts.append(_special(checked, box, sizes[3], rng))
    inputs = {name: np.concatenate([p[name] for p in parts]) for name, _ in checked.header.inputs}
    start = rng.integers(0, len(checked.header.actions), size=n).astype(np.int64)
    return States(inputs, start)
