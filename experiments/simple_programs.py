"""The best one- and two-atom programs of a task: the bar its reference must clear (docs/soccer.md).

    nice -n 10 .venv/bin/python experiments/simple_programs.py soccer-attacker --workers 2 [--out FILE.json]

Atoms are ``f < t`` over the scalar features of the task's L3 bank (the header of
``sketches/<task>.asp``, depth 2 by default: dimension, signature and normal-form pruning as
L3 enumerates them, on the reference's exact demonstrations), thresholds at the deciles of the
feature's values on those rows (both directions, as ``f < t`` and ``f > t``), and
``start == A``. Programs:

* every one-atom program ``if a: X else: Y`` (X != Y);
* two-atom programs grown from the best one-atom ones: ``if a: X elif b: Y else: Z``,
  ``if b: Y elif a: X else: Z``, ``if a && b: X else: Y`` and ``if a || b: X else: Y`` for every
  atom b and every action; then each survivor's thresholds refined one at a time over a finer
  grid (the percentiles 1..99).

Every candidate is played on the task's standard test problems by successive halving: all on
the first ``--first`` problems, the best ``--keep`` fraction on four times as many, and so on,
the last few on ``--episodes`` (default: the standard set). Many programs share one batch: a row
per (program, problem), the features computed once per step for every row. Problem ``i`` is the
same problem for every program, so programs are compared on the same problems.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ldips import api  # noqa: E402
from ldips.envs import get_task  # noqa: E402
from ldips.envs.base import wilson_interval  # noqa: E402
from ldips.lang import nodes as n  # noqa: E402
from ldips.lang.diagnostics import Diagnostics  # noqa: E402
from ldips.lang.interp import values  # noqa: E402
from ldips.lang.pretty import expr as pretty_expr  # noqa: E402
from ldips.lang.source import SourceFile  # noqa: E402
from ldips.reproduce.cells import header_of  # noqa: E402

#: kinds of program
ONE, ELIF, AND, OR = range(4)


@dataclass(frozen=True)
class Atom:
    """``feature < threshold`` (``less``) or ``>``; ``feature`` -1-k: ``start == action k``."""

    feature: int
    threshold: float = 0.0
    less: bool = True


@dataclass(frozen=True)
class Program:
    kind: int
    a: Atom
    b: Atom | None
    x: int
    y: int
    z: int = 0  # the else of ELIF

    def text(self, features: Sequence[str], actions: Sequence[str]) -> str:
        def atom(at: Atom) -> str:
            if at.feature < 0:
                return f"start == {actions[-1 - at.feature]}"
            return f"{features[at.feature]} {'<' if at.less else '>'} {at.threshold:.4g}"

        X, Y, Z = (actions[i] for i in (self.x, self.y, self.z))
        if self.kind == ONE:
            return f"if {atom(self.a)}: {X}\nelse: {Y}"
        assert self.b is not None
        if self.kind == ELIF:
            return f"if {atom(self.a)}: {X}\nelif {atom(self.b)}: {Y}\nelse: {Z}"
        op = "&&" if self.kind == AND else "||"
        return f"if {atom(self.a)} {op} {atom(self.b)}: {X}\nelse: {Y}"


class Programs:
    """Many programs as one :class:`~ldips.envs.base.StatefulPolicy`: batch-local episode ``i``
    plays program ``i // problems``."""

    def __init__(self, programs: Sequence[Program], problems: int, exprs: Sequence[n.Expr],
                 actions: tuple[str, ...]) -> None:
        self.problems, self.exprs, self.actions = problems, list(exprs), actions

        def col(get) -> np.ndarray:  # noqa: ANN001
            return np.array([get(p) for p in programs])

        self.kind = col(lambda p: p.kind)
        self.fa, self.ta, self.la = col(lambda p: p.a.feature), col(lambda p: p.a.threshold), col(lambda p: p.a.less)
        b = [p.b or Atom(-1) for p in programs]
        self.fb = np.array([x.feature for x in b])
        self.tb = np.array([x.threshold for x in b])
        self.lb = np.array([x.less for x in b])
        self.x, self.y, self.z = col(lambda p: p.x), col(lambda p: p.y), col(lambda p: p.z)
        used = sorted({int(f) for f in np.concatenate([self.fa, self.fb]) if f >= 0})
        self.used = used

    def reset(self, episodes: int) -> None:
        pass

    def __call__(self, start: np.ndarray, inputs: Mapping[str, np.ndarray], alive: np.ndarray) -> np.ndarray:
        prog = np.asarray(alive) // self.problems
        start = np.asarray(start, dtype=np.int64)
        feats = np.full((len(start), len(self.exprs)), np.nan)
        for j in self.used:
            feats[:, j] = np.asarray(values(self.exprs[j], inputs, start, self.actions), dtype=np.float64)

        def atom(f: np.ndarray, t: np.ndarray, less: np.ndarray) -> np.ndarray:
            is_start = f < 0
            v = feats[np.arange(len(start)), np.where(is_start, 0, f)]
            with np.errstate(invalid="ignore"):
                cmp = np.where(less, v < t, v > t)
            return np.where(is_start, start == (-1 - f), cmp)

        A = atom(self.fa[prog], self.ta[prog], self.la[prog])
        B = atom(self.fb[prog], self.tb[prog], self.lb[prog])
        kind, x, y, z = self.kind[prog], self.x[prog], self.y[prog], self.z[prog]
        out = np.where(A, x, np.where(B, y, z))  # ELIF
        out = np.where(kind == ONE, np.where(A, x, y), out)
        out = np.where(kind == AND, np.where(A & B, x, y), out)
        out = np.where(kind == OR, np.where(A | B, x, y), out)
        return out.astype(np.int64)


def _play(job: tuple[str, list[Program], int, list[n.Expr], int]) -> list[int]:
    """Successes of each program on problems 0..k-1 of the standard set (one process)."""
    env, programs, k, exprs, batch = job
    from ldips.envs.soccer.task import _problem_set

    task = get_task(env)
    problems = _problem_set(task, k, task.standard_seed)
    wins: list[int] = []
    per = max(1, batch // k)
    for s in range(0, len(programs), per):
        part = programs[s:s + per]
        rows = np.tile(np.arange(k), len(part))
        policy = Programs(part, k, exprs, task.actions)
        from ldips.envs.soccer.physics import get_physics

        ep = task.simulate(policy, problems.take(rows), get_physics(None))
        won = (ep.outcome == 0).reshape(len(part), k).sum(axis=1)
        wins += [int(w) for w in won]
    return wins


def play(env: str, programs: list[Program], k: int, exprs: list[n.Expr], workers: int, batch: int) -> list[int]:
    if workers <= 1 or len(programs) < 2:
        return _play((env, programs, k, exprs, batch))
    from multiprocessing import get_context

    shares = [programs[i::workers] for i in range(workers)]
    with get_context("fork").Pool(workers) as pool:
        parts = pool.map(_play, [(env, s, k, exprs, batch) for s in shares])
    out = [0] * len(programs)
    for i, part in enumerate(parts):
        out[i::workers] = part
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("env", choices=["soccer-attacker", "soccer-deflector"])
    ap.add_argument("--depth", type=int, default=3, help="feature depth of the bank (the L3 default: 3)")
    ap.add_argument("--grid", type=int, default=5, help="thresholds per feature of the second atom (quantiles)")
    ap.add_argument("--first", type=int, default=60, help="problems every candidate is played on")
    ap.add_argument("--keep", type=float, default=0.2, help="fraction kept for the next round")
    ap.add_argument("--bases", type=int, default=12, help="one-atom programs two-atom ones are grown from")
    ap.add_argument("--episodes", type=int, default=None, help="the final round's problems (default: standard set)")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--batch", type=int, default=6000, help="rows per simulated batch")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()

    task = get_task(args.env)
    key = args.env.split("-")[1]
    diags = Diagnostics()
    head = api.check_source(SourceFile(f"sketches/{key}.asp",
                                       header_of((ROOT / "sketches" / f"{key}.asp").read_text())), diags)
    assert head is not None, diags.items
    demos, _ = api.load_demos_for(head.header, ROOT / "demos" / f"{key}_exact.csv", diags)
    assert demos is not None, diags.items
    from ldips.synth.l2.bank import enumerate_features

    fs = enumerate_features(head.header, demos.inputs, args.depth)
    exprs = [f.expr for f in fs.scalars]
    texts = [pretty_expr(e) for e in exprs]
    actions = tuple(task.actions)
    deciles = [np.nanquantile(np.asarray(f.values, dtype=float), np.arange(0.1, 1.0, 0.1)) for f in fs.scalars]
    atoms = [Atom(j, float(t), less) for j, qs in enumerate(deciles) for t in np.unique(qs) for less in (True,)]
    coarse = [np.unique(np.nanquantile(np.asarray(f.values, dtype=float), (np.arange(args.grid) + 0.5) / args.grid))
              for f in fs.scalars]
    atoms_b = [Atom(j, float(t), less) for j, qs in enumerate(coarse) for t in qs for less in (True, False)]
    starts = [Atom(-1 - k) for k in range(len(actions))]
    total = args.episodes or task.standard_episodes
    t0 = time.time()
    log = []

    def rounds(cands: list[Program], label: str) -> list[tuple[Program, int, int]]:
        """Successive halving; every candidate with (successes, problems) of the last round it
        reached, those that went furthest first, best first."""
        k = args.first
        alive = cands
        reached: dict[Program, tuple[int, int]] = {}
        while True:
            k = min(k, total)
            wins = play(args.env, alive, k, exprs, args.workers, args.batch)
            reached.update((p, (w, k)) for p, w in zip(alive, wins))
            ranked = sorted(zip(alive, wins), key=lambda pw: -pw[1])
            print(f"[{time.time() - t0:7.0f} s] {label}: {len(alive)} programs on {k} problems; best "
                  f"{ranked[0][1] / k:.3f}: {ranked[0][0].text(texts, actions)!r}", flush=True)
            if k >= total or len(ranked) <= 3:
                break
            keep = max(3, int(math.ceil(len(ranked) * args.keep)))
            alive = [p for p, _ in ranked[:keep]]
            k *= 4
        return sorted(((p, w, kk) for p, (w, kk) in reached.items()), key=lambda r: (-r[2], -r[1]))

    pairs = [(x, y) for x in range(len(actions)) for y in range(len(actions)) if x != y]
    ones = [Program(ONE, a, None, x, y) for a in atoms + starts for x, y in pairs]
    best_one = rounds(ones, "one atom")
    # two atoms, grown from the best one-atom programs (those that reached the last rounds rank first)
    bases = [p for p, _, _ in best_one[:args.bases]]
    twos: list[Program] = []
    for base in bases:
        for b in atoms_b + starts:
            for y in range(len(actions)):
                if y != base.y:
                    twos.append(Program(ELIF, base.a, b, base.x, y, base.y))
                twos.append(Program(ELIF, b, base.a, y, base.x, base.y))
            twos.append(Program(AND, base.a, b, base.x, base.y))
            twos.append(Program(OR, base.a, b, base.x, base.y))
    twos = list(dict.fromkeys(twos))
    best_two = rounds(twos, "two atoms")
    # refine the thresholds of the best few, one at a time, on a finer grid
    fine = {j: np.unique(np.nanquantile(np.asarray(f.values, dtype=float), np.arange(0.01, 1.0, 0.01)))
            for j, f in enumerate(fs.scalars)}
    refined: list[Program] = []
    for p, _, _ in best_two[:5] + [(q, 0, 0) for q, _, _ in best_one[:3]]:
        refined.append(p)
        for which in ("a", "b"):
            at = getattr(p, which)
            if at is None or at.feature < 0:
                continue
            for t in fine[at.feature]:
                refined.append(Program(p.kind, Atom(at.feature, float(t), at.less) if which == "a" else p.a,
                                       Atom(at.feature, float(t), at.less) if which == "b" else p.b,
                                       p.x, p.y, p.z))
    best_refined = rounds(list(dict.fromkeys(refined)), "refined")
    result = {"env": args.env, "depth": args.depth, "features": len(texts), "episodes": total,
              "one_atom_candidates": len(ones), "two_atom_candidates": len(twos),
              "refined_candidates": len(set(refined)), "seconds": time.time() - t0}
    for name, ranked in (("one_atom", best_one), ("two_atoms", best_two), ("refined", best_refined)):
        top = []
        for p, w, k in ranked[:5]:
            lo, hi = wilson_interval(w, k)
            top.append({"program": p.text(texts, actions), "success": w / k, "ci95": [lo, hi], "episodes": k})
        result[name] = top
    print(json.dumps(result, indent=1))
    if args.out is not None:
        args.out.write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
