"""The smallest program that says it: a written policy rewritten to fewer branches and atoms.

Takes: a policy L3 wrote (guards ``start == A``, predicates, stay branches, a
default), its actions, and the training rows (inputs and start actions).
Returns: an equivalent, smaller policy. Two kinds of rewrite:

* *Exact* ones, which change no decision in any state: constant conditions
  folded (``P && true``, ``P && false``), branches that can never fire
  dropped, a start test over every action but one written ``start != X``,
  and a branch moved up past branches that cannot fire where it does
  (disjoint start tests) to merge with an earlier one of the same action and
  predicate: ``start == A && P: B`` and ``start == C && P: B`` become
  ``(start == A || start == C) && P: B``; and two adjacent branches of one
  action and start test whose rests are ``F`` and ``!F`` (a start action's
  two modes staying) become one.
* *Occam* ones, kept only where they change no decision on any training row
  *and* some training rows are decided by the rewritten part: a start test
  dropped from a branch (the condition learned for the starts that
  demonstrated it then applies to all, as the simplest program consistent
  with the demonstrations does), and a stay branch ``start == X: X`` merged
  into an earlier branch of action ``X``. Without such rows the rewrite
  would generalize on no evidence: ``start == C && d < 3: A`` must not lose
  its start test because no start-B row lies between 2 m and 3 m.
* A branch that switches and decides no training row is dropped (its
  thresholds were placed past every row it could take, or earlier branches
  take them all): nothing in the demonstrations speaks for the switch, and
  the smallest program consistent with them does without it. A branch that
  stays (it admits only the start that is its action) is kept: where no row
  says otherwise, a start action continues.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np

from ldips.lang import nodes as n
from ldips.lang.interp import decide_all, values


def simplify(policy: n.Policy, actions: tuple[str, ...], inputs: Mapping[str, np.ndarray],
             start: np.ndarray) -> n.Policy:
    """``policy`` rewritten as described in the module docstring; its decisions on
    the training rows (``inputs``, ``start``) are unchanged."""
    want = decide_all(policy, actions, inputs, start)

    def same(p: n.Policy) -> bool:
        return bool(np.array_equal(decide_all(p, actions, inputs, start), want))

    def truth(e: n.Expr) -> np.ndarray:
        return np.asarray(values(e, inputs, start, actions), dtype=bool)

    p = _fold_constants(policy)
    p = _drop_idle(p, actions, truth)
    p = _merge_alike(p, actions)
    for _ in range(len(p.branches) + 1):
        q = _drop_one_guard(p, actions, same, truth)
        if q is None:
            break
        p = _merge_alike(q, actions)
    p = _merge_stays(p, actions, same, truth)
    p = _normal_guards(p, actions)
    assert same(p)
    return p


# -- start tests -----------------------------------------------------------------------------------
def _starts_of(e: n.Expr, actions: Sequence[str]) -> frozenset[str] | None:
    """The start actions a pure start test admits (``start == A``, ``!=``, their
    ``||``/``&&``/``!``); None when ``e`` tests anything else."""
    everything = frozenset(actions)
    match e:
        case n.Compare(op="==" | "!=", left=n.Start(), right=n.Name(name=name)):
            return frozenset({name}) if e.op == "==" else everything - {name}
        case n.Logic(op=op, left=l, right=r):
            left, right = _starts_of(l, actions), _starts_of(r, actions)
            if left is None or right is None:
                return None
            return left | right if op == "||" else left & right
        case n.Not(operand=o):
            inner = _starts_of(o, actions)
            return None if inner is None else everything - inner
        case n.BoolLit(value=v):
            return everything if v else frozenset()
    return None


def split(cond: n.Expr, actions: Sequence[str]) -> tuple[frozenset[str], n.Expr]:
    """A condition as (the starts it admits, the rest): ``G && P`` with ``G`` a
    start test; a condition without one admits every start. Start tests among
    the rest's conjuncts (``G && (P && G2)``, a pooled condition's, or a mode's
    ``(G && ok) && P``) are taken out too (exact: a conjunction's order does
    not matter), the other conjuncts kept in their order."""
    starts, rest = _leading(cond, actions)
    parts = _conjuncts(rest)
    if all(_starts_of(p, actions) is None for p in parts):
        return starts, rest
    kept = []
    for part in parts:
        g = _starts_of(part, actions)
        if g is None:
            kept.append(part)
        else:
            starts &= g
    out = kept[0] if kept else n.BoolLit(True)
    for part in kept[1:]:
        out = n.Logic("&&", out, part)
    return starts, out


def _leading(cond: n.Expr, actions: Sequence[str]) -> tuple[frozenset[str], n.Expr]:
    """The start tests leading a condition (``G && G2 && P``) and the rest as it stands."""
    whole = _starts_of(cond, actions)
    if whole is not None:
        return whole, n.BoolLit(True)
    if isinstance(cond, n.Logic) and cond.op == "&&":
        g = _starts_of(cond.left, actions)
        if g is not None:
            inner, rest = _leading(cond.right, actions)
            return g & inner, rest
    return frozenset(actions), cond


def _conjuncts(e: n.Expr) -> list[n.Expr]:
    if isinstance(e, n.Logic) and e.op == "&&":
        return _conjuncts(e.left) + _conjuncts(e.right)
    return [e]


def _guard(starts: frozenset[str], actions: Sequence[str]) -> n.Expr | None:
    """The shortest start test admitting exactly ``starts`` (None: every start)."""
    if starts == frozenset(actions):
        return None
    if not starts:
        return n.BoolLit(False)
    missing = [a for a in actions if a not in starts]
    if len(missing) == 1:
        return n.Compare("!=", n.Start(), n.Name(missing[0]))
    tests: list[n.Expr] = [n.Compare("==", n.Start(), n.Name(a)) for a in actions if a in starts]
    out = tests[0]
    for t in tests[1:]:
        out = n.Logic("||", out, t)
    return out


def _join(starts: frozenset[str], rest: n.Expr, actions: Sequence[str]) -> n.Expr:
    guard = _guard(starts, actions)
    if guard is None:
        return rest
    if rest == n.BoolLit(True):
        return guard
    return n.Logic("&&", guard, rest)


# -- exact rewrites --------------------------------------------------------------------------------
def _fold(e: n.Expr) -> n.Expr:
    """Constant conditions folded away: ``P && true`` is ``P``, ``P && false`` is ``false``, ..."""
    e = n.map_children(e, _fold)
    match e:
        case n.Logic(op=op, left=l, right=r):
            for a, b in ((l, r), (r, l)):
                if isinstance(a, n.BoolLit):
                    if a.value == (op == "||"):
                        return n.BoolLit(a.value)  # true || P, false && P
                    return b  # true && P, false || P
        case n.Not(operand=n.BoolLit(value=v)):
            return n.BoolLit(not v)
    return e


def _fold_constants(p: n.Policy) -> n.Policy:
    branches = []
    for b in p.branches:
        cond = _fold(b.cond)
        if cond == n.BoolLit(False):
            continue  # never fires
        branches.append(replace(b, cond=cond))
        if cond == n.BoolLit(True):
            break  # the rest can never fire
    if branches and branches[-1].cond == n.BoolLit(True) and len(branches) > 1:
        # `elif true: X` is the default
        last = branches.pop()
        return replace(p, branches=tuple(branches), default=last.action)
    if not branches:
        branches = [n.Branch(n.BoolLit(True), p.default)]
    return replace(p, branches=tuple(branches))


def _merge_alike(p: n.Policy, actions: Sequence[str]) -> n.Policy:
    """Branches with the same action and predicate merged into the earliest, where every
    branch between them admits none of the later one's starts (so it moves up without
    changing any decision)."""
    parts = [(split(b.cond, actions), b) for b in p.branches]
    i = 0
    while i < len(parts):
        (starts_i, rest_i), bi = parts[i]
        j = i + 1
        while j < len(parts):
            (starts_j, rest_j), bj = parts[j]
            between = [s for (s, _), _b in parts[i + 1 : j]]
            if bj.action == bi.action and rest_j == rest_i and all(not (s & starts_j) for s in between):
                merged = starts_i | starts_j
                parts[i] = ((merged, rest_i), replace(bi, cond=_join(merged, rest_i, actions)))
                starts_i = merged
                del parts[j]
                continue
            if j == i + 1 and bj.action == bi.action and starts_j == starts_i and _complementary(rest_i, rest_j):
                # `G && ok: X` then `G && !ok: X` (a start action's two modes staying) is `G: X`
                rest_i = n.BoolLit(True)
                parts[i] = ((starts_i, rest_i), replace(bi, cond=_join(starts_i, rest_i, actions)))
                del parts[j]
                continue
            j += 1
        i += 1
    return replace(p, branches=tuple(b for _, b in parts))


def _complementary(a: n.Expr, b: n.Expr) -> bool:
    """``F`` and ``!F``, either way round."""
    return (isinstance(b, n.Not) and b.operand == a) or (isinstance(a, n.Not) and a.operand == b)


def _normal_guards(p: n.Policy, actions: Sequence[str]) -> n.Policy:
    """Every start test in its shortest form (a condition whose one start test is
    that form already is kept as written: ``start == A && ok && P``)."""
    out = []
    for b in p.branches:
        starts, rest = split(b.cond, actions)
        tests = [c for c in _conjuncts(b.cond) if _starts_of(c, actions) is not None]
        if len(tests) == 1 and tests[0] == _guard(starts, actions):
            out.append(b)
        else:
            out.append(replace(b, cond=_join(starts, rest, actions)))
    return replace(p, branches=tuple(out))


# -- Occam rewrites, checked on the training rows --------------------------------------------------
def _reaching(p: n.Policy, i: int, truth) -> np.ndarray:  # noqa: ANN001
    """The training rows no branch before ``i`` takes."""
    reach = np.ones(truth(n.BoolLit(True)).shape[0], dtype=bool)
    for b in p.branches[:i]:
        reach &= ~truth(b.cond)
    return reach


def _drop_idle(p: n.Policy, actions: Sequence[str], truth) -> n.Policy:  # noqa: ANN001
    """Branches that switch and decide no training row dropped (their thresholds were
    placed past every row they could take, or earlier branches take all of them):
    nothing in the demonstrations speaks for the switch. A branch that stays (it admits
    only the start that is its action) is kept: staying is what a state no row showed gets."""
    kept: list[n.Branch] = []
    reach = truth(n.BoolLit(True))  # the rows no kept branch takes
    for i, b in enumerate(p.branches):
        fires = truth(b.cond)
        last = not kept and i == len(p.branches) - 1  # a policy keeps one branch
        if last or split(b.cond, actions)[0] == {b.action} or (fires & reach).any():
            kept.append(b)
            reach &= ~fires
    return replace(p, branches=tuple(kept))


def _drop_one_guard(p: n.Policy, actions: Sequence[str], same, truth) -> n.Policy | None:  # noqa: ANN001
    """The policy with one branch's start test dropped where that changes no training
    decision and some training row of a newly admitted start reaches the branch with its
    predicate true (the first such branch, top to bottom); None when there is none."""
    for i, b in enumerate(p.branches):
        starts, rest = split(b.cond, actions)
        if starts == frozenset(actions) or rest == n.BoolLit(True):
            continue
        q = replace(p, branches=p.branches[:i] + (replace(b, cond=rest),) + p.branches[i + 1 :])
        if not same(q):
            continue
        admitted = ~truth(_join(starts, n.BoolLit(True), actions))
        if (admitted & _reaching(p, i, truth) & truth(rest)).any():
            return q
    return None


def _merge_stays(p: n.Policy, actions: Sequence[str], same, truth) -> n.Policy:  # noqa: ANN001
    """A stay branch ``start == X: X`` folded into the earliest branch of action ``X``
    (``start == X || P: X``) where that changes no training decision: exactly, when no
    branch between them admits start ``X``; else only when some start-``X`` training rows
    reach a branch between them and stay ``X`` there too (evidence for the move)."""
    branches = list(p.branches)
    i = 0
    while i < len(branches):
        b = branches[i]
        starts, rest = split(b.cond, actions)
        if rest == n.BoolLit(True) and starts == frozenset({b.action}):
            for k in range(i):
                if branches[k].action != b.action:
                    continue
                stay: n.Expr = n.Compare("==", n.Start(), n.Name(b.action))
                cond = branches[k].cond
                merged = replace(branches[k], cond=stay if cond == n.BoolLit(True) else n.Logic("||", stay, cond))
                trial = branches[:k] + [merged] + branches[k + 1 : i] + branches[i + 1 :]
                q = replace(p, branches=tuple(trial))
                between = branches[k + 1 : i]
                allowed = all(b.action not in split(m.cond, actions)[0] for m in between)  # exact
                if not allowed:
                    cur = replace(p, branches=tuple(branches))
                    x_rows = truth(stay) & _reaching(cur, k + 1, truth)
                    fired = np.zeros_like(x_rows)
                    for m in between:
                        fired |= truth(m.cond)
                    allowed = bool((x_rows & fired).any())  # some start-X row decided there: evidence
                if allowed and same(q):
                    branches = trial
                    i -= 1
                    break
        i += 1
    return replace(p, branches=tuple(branches))
