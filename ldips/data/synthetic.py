"""Synthetic demonstrations: random states labelled by a known program.

Takes: a checked program (the ground truth), a row count, a seed, and a
state sampler (generic: each input drawn from a range suited to its
dimension; or a named scenario such as ``kick``, which places the robot
near the ball often enough that every transition is demonstrated).
Returns: a :class:`ldips.data.demos.Demos` table labelled by the program, with
optional label noise — the data behind tests that must recover a known
rule, the bundled example and the benchmarks.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ldips.lang.checker import Checked
from ldips.lang.header import Header
from ldips.data.demos import Demos
from ldips.lang.dims import LENGTH, Dim
from ldips.lang.interp import decide_all
from ldips.lang.types import Bool, Num, Vec

Sampler = Callable[[Header, int, np.random.Generator], dict[str, np.ndarray]]

#: Typical magnitude of a quantity of each dimension (robotics scale).
_SCALE = {LENGTH: 4.0, Dim(1, -1, 0): 2.0, Dim(1, -2, 0): 3.0, Dim(0, 1, 0): 5.0, Dim(0, 0, 1): 2.0}


def generic_states(header: Header, n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Each input independent: scalars uniform in [0, scale], vectors uniform in a box."""
    out: dict[str, np.ndarray] = {}
    for name, typ in header.inputs:
        if isinstance(typ, Bool):
            out[name] = rng.random(n) < 0.5
            continue
        assert isinstance(typ, (Num, Vec)), typ  # the checker admits no other input type
        scale = 1.0 if typ.dim is None else _SCALE.get(typ.dim, 1.0)
        if isinstance(typ, Vec):
            out[name] = rng.uniform(-scale, scale, size=(n, 2))
        else:
            out[name] = rng.uniform(0.0, scale, size=n)
    return out


def kick_states(header: Header, n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """The soccer-attacker state of the paper's Figure 1: robot p_r, v_r; ball p_b, v_b.

    Half the rows put the robot within 0.5 m of the ball, and half give it
    nearly the ball's velocity, so that kicks are demonstrated.
    """
    p_b = np.column_stack([rng.uniform(-4.5, 4.5, n), rng.uniform(-3.0, 3.0, n)])
    angle = rng.uniform(-np.pi, np.pi, n)
    near = rng.random(n) < 1 / 2
    radius = np.where(near, rng.uniform(0.0, 0.5, n), rng.uniform(0.0, 5.0, n))
    p_r = p_b + radius[:, None] * np.column_stack([np.cos(angle), np.sin(angle)])
    ball_speed = rng.uniform(0.0, 2.5, n)
    heading = rng.uniform(-np.pi, np.pi, n)
    v_b = ball_speed[:, None] * np.column_stack([np.cos(heading), np.sin(heading)])
    match = rng.random(n) < 1 / 2
    v_r = np.where(match[:, None], v_b + rng.normal(0.0, 0.4, (n, 2)), rng.uniform(-2.0, 2.0, (n, 2)))
    states = {"p_r": p_r, "v_r": v_r, "p_b": p_b, "v_b": v_b}
    missing = set(dict(header.inputs)) - set(states)
    if missing:
        raise ValueError(f"the kick scenario provides p_r, v_r, p_b, v_b, not {sorted(missing)}")
    return {name: states[name] for name, _ in header.inputs}


SCENARIOS: dict[str, Sampler] = {"generic": generic_states, "kick": kick_states}


def demonstrate(
    truth: Checked,
    n: int,
    seed: int,
    *,
    sampler: Sampler = generic_states,
    noise: float = 0.0,
    header: Header | None = None,
) -> Demos:
    """``n`` rows: random states and start actions, next actions from ``truth``.

    ``noise`` is the fraction of rows whose label is replaced by a different
    action chosen at random. ``header`` (default: the truth's) decides which
    inputs are sampled, so a table can carry inputs the truth never reads.
    """
    header = header or truth.header
    rng = np.random.default_rng(seed)
    states = sampler(header, n, rng)
    k = len(header.actions)
    start = rng.integers(0, k, size=n).astype(np.int64)
    assert truth.file.policy is not None
    codes = [header.actions.index(a) for a in truth.header.actions]
    mapped_start = np.array([truth.header.actions.index(header.actions[c]) for c in range(k)])[start]
    nxt = np.array(codes, dtype=np.int64)[decide_all(truth.file.policy, truth.header.actions, states, mapped_start)]
    if noise > 0:
        flip = rng.random(n) < noise
        shift = rng.integers(1, k, size=n)
        nxt = np.where(flip, (nxt + shift) % k, nxt)
    return Demos("<synthetic>", header.actions, states, start, nxt, np.arange(n, dtype=np.int64), None)
