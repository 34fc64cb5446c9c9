"""The feature bank's contract (FeatureBank.best_atoms): best atoms for a goal.

* ``best_atoms`` ranks (feature, direction) pairs exactly as a brute-force
  search over every threshold does, with the stated tie rules; rows outside
  the goal, excluded ids and other dimensions never matter.
* Each answer's interval holds thresholds that achieve its score.
* Non-finite values are never on an atom's true side.
* Two banks of the same inputs answer identically.
"""

from __future__ import annotations

import numpy as np
import pytest

from ldips.lang.dims import Dim, LENGTH
from ldips.synth.l2.bank import AtomChoice, FeatureBank, Goal
from ldips.lang.header import Header
from ldips.lang.types import Num, Vec

VELOCITY = Dim(1, -1, 0)
TIME = Dim(0, 1, 0)


def _header(ops: tuple[str, ...] | None = None) -> Header:
    inputs = (("d", Num(LENGTH)), ("v", Num(VELOCITY)), ("t", Num(TIME)), ("p", Vec(LENGTH)))
    return Header(("A", "B"), inputs) if ops is None else Header(("A", "B"), inputs, ops)


def _inputs(rows: int, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    v = rng.uniform(-2.0, 2.0, rows)
    v[rng.random(rows) < 0.1] = 0.0  # divisions by zero: inf and NaN features
    return {"d": rng.uniform(0.0, 5.0, rows).round(1), "v": v, "t": rng.uniform(0.1, 3.0, rows),
            "p": rng.uniform(-3.0, 3.0, (rows, 2))}


def _truth(v: np.ndarray, upper: bool, x: float) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        r = v < x if upper else v > x
    return r & np.isfinite(v)


def _brute(v: np.ndarray, want: np.ndarray, weight: np.ndarray, upper: bool) -> float:
    finite = np.unique(v[np.isfinite(v)])
    extra = [finite.max() + 1.0] if upper and finite.size else [finite.min() - 1.0] if finite.size else [0.0]
    best = -np.inf
    for x in list(finite) + extra:
        best = max(best, float(weight[_truth(v, upper, x) == want].sum()))
    return best


def _expected(bank: FeatureBank, goal: Goal, exclude: set[int] = frozenset()) -> list[tuple[float, int, int, bool]]:
    out = []
    for fid in bank.ids(goal.dim):
        if fid in exclude:
            continue
        v = bank.values(fid, goal.rows)
        for upper in (True, False):
            sc = round(_brute(v, goal.want, goal.weight, upper), 9)
            out.append((-sc, bank.feature(fid).size, fid, not upper))
    out.sort()
    return out


@pytest.fixture(scope="module")
def bank() -> FeatureBank:
    return FeatureBank(_header(), _inputs(60, 1), depth=2)


def _goal(bank: FeatureBank, seed: int, dim: Dim | None = None) -> Goal:
    rng = np.random.default_rng(seed)
    rows = np.sort(rng.choice(bank.n_rows, size=40, replace=False))
    d = bank.values(bank.ids(LENGTH)[0], rows)
    want = d > np.median(d)
    want ^= rng.random(len(rows)) < 0.15  # not separable by one feature
    weight = rng.choice([0.5, 1.0, 2.0], size=len(rows))
    return Goal(rows.astype(np.int64), want, weight, dim)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_ranking_matches_brute_force(bank: FeatureBank, seed: int) -> None:
    goal = _goal(bank, seed)
    k = 25
    got = bank.best_atoms(goal, k)
    expected = _expected(bank, goal)[:k]
    assert [(a.feature_id, a.upper) for a in got] == [(fid, not lower) for _, _, fid, lower in expected]
    assert [round(a.score, 9) for a in got] == [-s for s, _, _, _ in expected]


@pytest.mark.parametrize("seed", [3, 4])
def test_each_interval_achieves_its_score(bank: FeatureBank, seed: int) -> None:
    goal = _goal(bank, seed)
    for a in bank.best_atoms(goal, 30):
        assert a.lo < a.hi
        if np.isfinite(a.lo) and np.isfinite(a.hi):
            x = (a.lo + a.hi) / 2
        else:
            x = a.hi if np.isfinite(a.hi) and a.upper else a.lo if np.isfinite(a.lo) and not a.upper else (
                a.lo + 1.0 if np.isfinite(a.lo) else a.hi - 1.0)
        v = bank.values(a.feature_id, goal.rows)
        got = float(goal.weight[_truth(v, a.upper, x) == goal.want].sum())
        assert got == pytest.approx(a.score), (a.feature.text, a.upper, a.lo, a.hi)


def test_rows_outside_the_goal_do_not_matter() -> None:
    inputs = _inputs(60, 1)
    bank = FeatureBank(_header(), inputs, depth=2)
    goal = _goal(bank, 5)
    # The same goal on a bank whose other rows are scrambled answers alike.
    rng = np.random.default_rng(9)
    other = np.setdiff1d(np.arange(60), goal.rows)
    scrambled = {k: v.copy() for k, v in inputs.items()}
    for v in scrambled.values():
        v[other] = rng.permutation(v[other])
    bank2 = FeatureBank(_header(), scrambled, depth=2)
    a = [(x.feature.text, x.upper, round(x.score, 9), x.lo, x.hi) for x in bank.best_atoms(goal, 10)]
    b = [(x.feature.text, x.upper, round(x.score, 9), x.lo, x.hi) for x in bank2.best_atoms(goal, 10)]
    assert [s for _, _, s, _, _ in a] == [s for _, _, s, _, _ in b]
    assert a[0] == b[0]


def test_exclude_and_dimension(bank: FeatureBank) -> None:
    goal = _goal(bank, 6)
    first = bank.best_atoms(goal, 5)
    skip = {first[0].feature_id, first[1].feature_id}
    got = bank.best_atoms(goal, 20, exclude=skip)
    assert not skip & {a.feature_id for a in got}
    assert [(a.feature_id, a.upper) for a in got] == [
        (fid, not lower) for _, _, fid, lower in _expected(bank, goal, skip)[:20]]
    speed = Goal(goal.rows, goal.want, goal.weight, VELOCITY)
    got = bank.best_atoms(speed, 50)
    assert got and all(a.feature.dim == VELOCITY for a in got)
    assert bank.best_atoms(Goal(goal.rows, goal.want, goal.weight, Dim(7, 7, 7)), 5) == []


def test_non_finite_values_are_never_true() -> None:
    # v / t is NaN... here 1 / 0 style: d / v with v = 0 gives +-inf or NaN.
    header = Header(("A", "B"), (("d", Num(LENGTH)), ("v", Num(VELOCITY))), ("/",))
    d = np.array([1.0, 2.0, 3.0, 4.0, 0.0, 5.0])
    v = np.array([1.0, 1.0, 1.0, 1.0, 0.0, 0.0])  # rows 4, 5: NaN, inf
    bank = FeatureBank(header, {"d": d, "v": v}, depth=2)
    (fid,) = [i for i in bank.ids() if bank.feature(i).text == "d / v"]
    want = np.array([False, False, False, True, True, True])
    goal = Goal(np.arange(6), want, np.ones(6))
    best = {a.upper: a for a in bank.best_atoms(goal, 100) if a.feature_id == fid}
    # d / v > 3.5 holds on row 3 only: rows 4 and 5 (non-finite) are false.
    assert best[False].score == 4.0 and best[False].lo == 3.0 and best[False].hi == 4.0


def test_goal_on_whole_table_arrays(bank: FeatureBank) -> None:
    mask = np.zeros(bank.n_rows, dtype=bool)
    mask[::3] = True
    want = np.arange(bank.n_rows) % 2 == 0
    goal = Goal.on(mask, want)
    assert list(goal.rows) == list(np.flatnonzero(mask))
    assert list(goal.want) == list(want[mask]) and goal.weight.sum() == mask.sum()


def test_deterministic_and_stats() -> None:
    a = FeatureBank(_header(), _inputs(80, 2), depth=3)
    b = FeatureBank(_header(), _inputs(80, 2), depth=3)
    goal = _goal(a, 7)
    assert len(a) == len(b) and [a.feature(i).text for i in a.ids()] == [b.feature(i).text for i in b.ids()]
    ra = [(x.feature.text, x.upper, x.score, x.lo, x.hi) for x in a.best_atoms(goal, 15)]
    rb = [(x.feature.text, x.upper, x.score, x.lo, x.hi) for x in b.best_atoms(goal, 15)]
    assert ra == rb
    assert a.stats.kept[1] == 4 and a.stats.total_enumerated >= len(a)
    assert a.stats.memory_bytes > 0
    sizes = [a.feature(i).size for i in a.ids()]
    assert sizes == sorted(sizes)


def test_an_atom_choice_names_its_feature(bank: FeatureBank) -> None:
    (a,) = bank.best_atoms(_goal(bank, 8), 1)
    assert isinstance(a, AtomChoice) and bank.feature(a.feature_id) is a.feature
    assert np.array_equal(bank.values(a.feature_id), bank.values(a.feature_id, np.arange(bank.n_rows)))


# -- guided growth against exhaustive enumeration ---------------------------------------------------
def _kick():  # noqa: ANN202
    from ldips import api
    from ldips.lang.diagnostics import Diagnostics

    from conftest import ROOT

    diags = Diagnostics()
    sketch = api.load_asp(ROOT / "sketches" / "kick_header.asp", diags)
    demos, header = api.load_demos_for(sketch.header, ROOT / "demos" / "kick.csv", diags)
    return sketch, demos, header


def test_guided_growth_answers_as_the_exhaustive_bank() -> None:
    _, demos, header = _kick()
    whole = FeatureBank(header, demos.inputs, 3)
    guided = FeatureBank(header, demos.inputs, 3, memory_bytes=16_000_000)
    assert whole.stats.exhaustive_depth == 3 and guided.stats.exhaustive_depth == 2
    for s in range(len(header.actions)):
        for t in range(len(header.actions)):
            goal = Goal.on(demos.start == s, demos.next == t)
            a = [(x.feature.text, x.upper, round(x.score, 9), x.lo, x.hi) for x in whole.best_atoms(goal, 12)]
            b = [(x.feature.text, x.upper, round(x.score, 9), x.lo, x.hi) for x in guided.best_atoms(goal, 12)]
            assert a == b, (header.actions[s], header.actions[t])
    st = guided.stats
    distinct = {(s, (demos.next[demos.start == s] == t).tobytes()) for s in range(3) for t in range(3)}
    assert st.growths == len(distinct) == 8  # from Kick every target wants nothing: one goal
    assert st.kept[3] > 0 and not st.truncated and st.memory_bytes <= 16_000_000
    assert not guided.warnings


def test_growth_per_goal_is_kept_and_shared_and_answers_do_not_depend_on_history() -> None:
    _, demos, header = _kick()
    bank = FeatureBank(header, demos.inputs, 3, memory_bytes=16_000_000)
    fresh = FeatureBank(header, demos.inputs, 3, memory_bytes=16_000_000)
    goal = Goal.on(demos.start == 0, demos.next == 2)
    first = [(a.feature.text, a.upper, a.score) for a in bank.best_atoms(goal, 20)]
    grown = len(bank)
    assert [(a.feature.text, a.upper, a.score) for a in bank.best_atoms(goal, 20)] == first
    assert len(bank) == grown and bank.stats.growths == 1  # the same goal again: nothing grown
    keep = Goal(goal.rows, goal.want, np.where(goal.want, 20.0, 1.0))
    bank.best_atoms(keep, 20)
    other = Goal(goal.rows, ~goal.want, goal.weight)
    bank.best_atoms(other, 20)
    assert bank.stats.growths == 3
    assert len(bank) - grown < 2 * (grown - bank.stats.kept[1] - bank.stats.kept[2])  # features shared
    # Each answer is the goal's alone: a bank asked other goals first answers alike.
    fresh.best_atoms(other, 20)
    fresh.best_atoms(keep, 20)
    assert [(a.feature.text, a.upper, a.score) for a in fresh.best_atoms(goal, 20)] == first


def test_a_budget_too_small_for_depth_two_truncates_with_a_warning() -> None:
    _, demos, header = _kick()
    bank = FeatureBank(header, demos.inputs, 3, memory_bytes=60_000)
    again = FeatureBank(header, demos.inputs, 3, memory_bytes=60_000)
    st = bank.stats
    assert st.truncated and st.truncated_at is not None and st.truncated_at[0] == 2
    assert st.memory_bytes <= 60_000 + 4 * 400 * 16  # the inputs count, and are always kept
    (code, fields), = bank.warnings
    assert code == "W502" and fields["depth"] == 2 and fields["size"] == st.truncated_at[1]
    assert [bank.feature(i).text for i in bank.ids()] == [again.feature(i).text for i in again.ids()]
    goal = Goal.on(demos.start == 0, demos.next == 2)
    assert bank.best_atoms(goal, 3)  # still answers, from what it holds


def test_synthesis_guided_and_exhaustive_write_the_same_program() -> None:
    from ldips.synth.run import Options, synthesize

    sketch, demos, _ = _kick()
    whole = synthesize(sketch, demos, Options(cv=0))
    guided = synthesize(sketch, demos, Options(memory_mb=16, cv=0))
    assert guided.features.exhaustive_depth == 2 and whole.features.exhaustive_depth == 3
    assert guided.text == whole.text
    tiny = synthesize(sketch, demos, Options(memory_mb=0.06, cv=0))
    assert [d.code for d in tiny.diagnostics] == ["W502"]


def test_time_up_stops_the_search_where_it_is() -> None:
    rng = np.random.default_rng(3)
    header = Header(("A", "B"), tuple((f"x{i}", Num(LENGTH)) for i in range(40)))
    inputs = {f"x{i}": rng.uniform(0, 1, 50) for i in range(40)}
    bank = FeatureBank(header, inputs, 3, expired=lambda: True)
    (code, fields), = bank.warnings
    assert code == "W504" and fields["depth"] == 2 and bank.stats.truncated
    assert 40 < len(bank) < 1100
    assert bank.best_atoms(Goal(np.arange(50), inputs["x0"] > 0.5, np.ones(50)), 1)[0].feature.text == "x0"


def test_without_normal_forms_every_expression_is_built_and_the_equal_valued_are_kept() -> None:
    """Table 2's "none" keeps every type-correct expression: normal-form deduplication is a
    switch of its own (on by default), apart from dimension and signature pruning."""
    from ldips.synth.l2.bank import enumerate_features

    header, inputs = _header(), _inputs(60, 1)
    nf = enumerate_features(header, inputs, 2, dim_pruning=False, sig_pruning=False)
    none = enumerate_features(header, inputs, 2, dim_pruning=False, sig_pruning=False, nf_pruning=False)
    texts = [f.text for f in none.scalars]
    assert sum(none.kept.values()) > sum(nf.kept.values())
    assert "d - v" in texts and "v - d" in texts  # equal up to sign: one normal form
    assert not ({"d - v", "v - d"} <= {f.text for f in nf.scalars})
    assert none.built == nf.built  # the same candidates are built; only what is kept differs
    both = enumerate_features(header, inputs, 2, nf_pruning=False)
    assert sum(both.kept.values()) <= sum(none.kept.values())


def test_whole_depths_enumerates_a_depth_the_budget_would_grow_per_goal() -> None:
    _, demos, header = _kick()
    grown = FeatureBank(header, demos.inputs, 3, memory_bytes=6_000_000)
    whole = FeatureBank(header, demos.inputs, 3, memory_bytes=6_000_000, whole_depths=True)
    assert grown.stats.exhaustive_depth == 2 and grown.growing
    assert whole.stats.exhaustive_depth == 3 and not whole.growing
    assert whole.stats.truncated and whole.warnings[0][0] == "W502"  # depth 3 does not fit: truncated, said so
    roomy = FeatureBank(header, demos.inputs, 3, whole_depths=True)
    assert not roomy.stats.truncated and roomy.stats.kept[3] > whole.stats.kept.get(3, 0)


# -- guided growth in its three parts: candidates, their scores on a sample, admission -------------------
def _growing_bank() -> FeatureBank:
    """Depth 2 enumerated, depth 3 grown per goal (the budget holds depth 2 only)."""
    bank = FeatureBank(_header(), _inputs(80, 2), depth=3, memory_bytes=60_000)
    assert bank.exhaustive_depth == 2 and bank.growing
    return bank


def _as_set(pairs) -> set[tuple[str, tuple[str, ...]]]:  # noqa: ANN001
    out = set()
    for op, args in pairs:
        texts = tuple(a.feature.text for a in args)
        out.add((op.name, tuple(sorted(texts)) if op.commutative else texts))
    return out


def test_growth_candidates_with_every_operand_are_the_enumerations_scalars() -> None:
    """With every enumerated feature as a left and a partner, the candidates a growth
    builds are exactly the depth-3 scalar candidates the exhaustive enumeration streams,
    each once."""
    from ldips.synth.l2.bank import grow_candidates

    bank = _growing_bank()
    space, nodes = bank._space, bank._nodes
    everyone = list(range(bank._enumerated))
    groups = list(grow_candidates(space, nodes, 3, everyone, everyone, None, first=True))
    # (a function of a left of depth 1 is of depth 2: built too, and dropped once its depth is known)
    grown = [(op, args) for g in groups for i in range(g.count) for op, args in [g.candidate(i)]
             if 1 + max(a.feature.depth for a in args) == 3]
    streamed = [(op, args) for op, args in space.stream(3)
                if (sig := op.signature(tuple(a.feature.kind for a in args))) is not None and sig.result == "num"
                and op.rule.apply([a.feature.dim for a in args]) is not None
                and all(a.feature.kind == "vec" or a in nodes for a in args)]
    assert len(grown) == len(_as_set(grown))  # each once
    assert _as_set(grown) == _as_set(streamed) and len(grown) > 100


def test_growth_candidates_keep_the_answers_dimension() -> None:
    from ldips.synth.l2.bank import grow_candidates

    bank = _growing_bank()
    everyone = list(range(bank._enumerated))
    pairs = [g for g in grow_candidates(bank._space, bank._nodes, 3, everyone, everyone, VELOCITY, first=False)
             if g.count > 1 or len(g.candidate(0)[1]) == 2]
    assert pairs
    for g in pairs:
        for i in range(g.count):
            op, args = g.candidate(i)
            assert op.rule.apply([a.feature.dim for a in args]) == VELOCITY


def test_scores_on_the_sample_are_each_candidates_own() -> None:
    """Scored a group at a time in blocks, each candidate's score is what scoring its own
    values alone gives (so the blocks' sizes cannot change a growth)."""
    from ldips.synth.l1.cuts import score_block
    from ldips.synth.l2.bank import grow_candidates, score_on_sample
    from ldips.lang.interp import apply

    bank = _growing_bank()
    everyone = list(range(bank._enumerated))
    groups = list(grow_candidates(bank._space, bank._nodes, 3, everyone[:5], everyone, None, first=True))
    rng = np.random.default_rng(3)
    sample = np.sort(rng.choice(80, 30, replace=False))
    gain = rng.normal(size=30)
    got = score_on_sample(groups, sample, gain)
    for c, (op, args) in enumerate(g.candidate(i) for g in groups for i in range(g.count)):
        up, lo = score_block(apply(op, [a.values[sample] for a in args])[None, :], gain, 0.0)
        assert got[c] == max(up[0], lo[0]), c


def test_admission_keeps_new_features_and_refuses_repeats_and_overspending() -> None:
    from ldips.lang.interp import apply
    from ldips.synth.l2.bank import _is_useless, grow_candidates

    bank = _growing_bank()
    space, nodes = bank._space, bank._nodes
    everyone = list(range(bank._enumerated))
    made = []
    for g in grow_candidates(space, nodes, 3, everyone, everyone, None, first=False):
        for i in range(g.count):
            op, args = g.candidate(i)
            m = space.make(op, args)
            if m is not None and m.new and m.feature.kind == "num" and m.feature.depth == 3:
                v = apply(op, [a.values for a in args])
                if not _is_useless(v) and space.signature(m.feature, v) not in space.sigs:
                    made.append((m, v))
        if len(made) > 40:
            break
    new: list = []
    first, values = made[0]
    fid = bank._admit_grown(first, values, new, 3)
    assert fid == len(nodes) and len(new) == 1
    assert bank._admit_grown(first, values, new, 3) == fid and len(new) == 1  # the same form: the same feature
    # a candidate with the values of an enumerated feature is never kept (the enumeration's is)
    from dataclasses import replace

    enumerated = nodes[0]
    twin = replace(first, feature=replace(first.feature, dim=enumerated.feature.dim),
                   form=replace(first.form, terms=(("twin",),)))
    assert bank._admit_grown(twin, enumerated.values, new, 3) is None and len(new) == 1
    # past the budget: nothing more, W502, and no growth for later goals
    bank.budget = bank._bytes
    assert bank._admit_grown(made[1][0], made[1][1], new, 3) is None
    assert bank._growth_stopped and bank.warnings[-1][0] == "W502" and len(new) == 1
