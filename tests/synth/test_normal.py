"""The algebraic normal form of features (ldips/synth/l2/normal.py) and its use by the enumerator.

* Known identities get one key (the issue's passer example among them);
  known non-identities keep two.
* Soundness (hypothesis): random expressions with equal keys have values
  equal up to a constant factor on random rows.
* The enumerator never keeps two features of one form, and prints the
  smallest: ``v_ego * v_rear / (gap_front * v_rear)`` is never built beside
  ``v_ego / gap_front``.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import ROOT
from ldips.lang import nodes as n
from ldips.lang import ops
from ldips.api import load_asp
from ldips.lang.diagnostics import Diagnostics
from ldips.synth.l2.bank import enumerate_features
from ldips.lang.interp import values
from ldips.synth.l2.normal import Atoms, Form, apply, leaf
from ldips.lang.parser import parse_text

SCALARS = ("a", "b", "c", "d")
VECTORS = ("u", "v", "w")


def form_of(e: n.Expr, atoms: Atoms) -> Form | None:
    match e:
        case n.Name(name=name):
            return leaf(atoms, name, "vec" if name in VECTORS else "num")
        case n.Binary(op=op, left=l, right=r):
            f, g = form_of(l, atoms), form_of(r, atoms)
            return None if f is None or g is None else apply(atoms, ops.INFIX[op], (f, g))
        case n.Call(func=fn, args=args):
            forms = [form_of(x, atoms) for x in args]
            return None if any(f is None for f in forms) else apply(atoms, ops.FUNCTIONS[fn], tuple(forms))
        case n.Field(base=b, field=fld):
            f = form_of(b, atoms)
            return None if f is None else apply(atoms, ops.FIELDS[fld], (f,))
    raise AssertionError(e)


def expr(text: str) -> n.Expr:
    f = parse_text("actions A, B\nif " + text + " > 0: A\nelse: B\n")
    assert f.policy is not None
    return f.policy.branches[0].cond.left


def same(x: str, y: str) -> bool:
    atoms = Atoms()
    fx, fy = form_of(expr(x), atoms), form_of(expr(y), atoms)
    assert fx is not None and fy is not None
    return fx.key == fy.key


def test_identities_share_a_key() -> None:
    assert same("v_ego * v_rear / (gap_front * v_rear)", "v_ego / gap_front")
    assert same("a * a", "sq(a)")
    assert same("(a - b) + b", "a")
    assert same("a - b", "b - a")  # f and -f decide the same atoms
    assert same("(a + b) + (a - b)", "a")  # 2 a
    assert same("a * (b * c)", "(c * a) * b")
    assert same("a / b / c", "a / (b * c)")
    assert same("abs(a - b)", "abs(b - a)")
    assert same("dist(u, v)", "norm(u - v)")
    assert same("dist(u, v)", "dist(v, u)")
    assert same("(u - v).x", "u.x - v.x")
    assert same("(a * u).y", "a * u.y")
    assert same("cross(u, v)", "cross(v, u)")
    assert same("dot(u - v, w)", "dot(u, w) - dot(v, w)")
    assert same("cos(a - b)", "cos(b - a)")


def test_non_identities_keep_their_keys() -> None:
    assert not same("a / b", "b / a")
    assert not same("a + b", "a - b")
    assert not same("sqrt(a - b)", "sqrt(b - a)")
    assert not same("(a + b) * c", "a * c + b * c")  # products of sums are not expanded
    assert not same("angle(u - v)", "angle(v - u)")
    assert not same("a * b", "a * b * b")


def test_constants_have_no_form() -> None:
    atoms = Atoms()
    assert form_of(expr("a / a"), atoms) is None
    assert form_of(expr("(a - b) + (b - a)"), atoms) is None
    assert form_of(expr("cross(u, u)"), atoms) is None


# -- soundness --------------------------------------------------------------------------------
def _trees(depth: int) -> st.SearchStrategy[n.Expr]:
    leaves = st.sampled_from([n.Name(s) for s in SCALARS])
    vec_leaves = st.sampled_from([n.Name(v) for v in VECTORS])

    def extend(inner: st.SearchStrategy[n.Expr]) -> st.SearchStrategy[n.Expr]:
        vec = st.one_of(vec_leaves, st.builds(lambda a, b, o: n.Binary(o, a, b), vec_leaves, vec_leaves,
                                              st.sampled_from(["+", "-"])),
                        st.builds(lambda s, v: n.Binary("*", s, v), inner, vec_leaves))
        return st.one_of(
            st.builds(lambda a, b, o: n.Binary(o, a, b), inner, inner, st.sampled_from(["+", "-", "*", "/"])),
            st.builds(lambda a, f: n.Call(f, (a,)), inner, st.sampled_from(["abs", "sq", "sqrt", "sin", "cos"])),
            st.builds(lambda v, f: n.Call(f, (v,)), vec, st.sampled_from(["norm", "angle"])),
            st.builds(lambda u, v, f: n.Call(f, (u, v)), vec, vec, st.sampled_from(["dist", "dot", "cross"])),
            st.builds(lambda v, f: n.Field(v, f), vec, st.sampled_from(["x", "y"])),
        )

    return st.recursive(leaves, extend, max_leaves=2 ** depth)


ENV = {**{s: np.random.default_rng(i).uniform(-3, 3, 64) for i, s in enumerate(SCALARS)},
       **{v: np.random.default_rng(10 + i).uniform(-3, 3, (64, 2)) for i, v in enumerate(VECTORS)}}


@settings(max_examples=300, deadline=None)
@given(st.lists(_trees(3), min_size=2, max_size=6))
def test_equal_keys_mean_values_equal_up_to_a_constant(trees: list[n.Expr]) -> None:
    atoms = Atoms()
    start = np.zeros(64, dtype=np.int64)
    by_key: dict[tuple, np.ndarray] = {}
    for t in trees:
        f = form_of(t, atoms)
        if f is None or f.kind != "num":
            continue
        v = values(t, ENV, start, ())
        prev = by_key.setdefault(f.key, v)
        ok = np.isfinite(v) & np.isfinite(prev) & (np.abs(prev) > 1e-6) & (np.abs(v) > 1e-6)
        if ok.sum() < 3:
            continue
        ratio = v[ok] / prev[ok]
        assert np.allclose(ratio, ratio[0], rtol=1e-6, atol=0), (t, ratio[:5])


# -- the enumerator ---------------------------------------------------------------------------------
def test_the_passer_header_never_builds_the_long_form() -> None:
    from dataclasses import replace

    sketch = load_asp(ROOT / "sketches" / "passer.asp", Diagnostics())
    header = replace(sketch.header, ops=ops.OPERATORS)  # every operator, as a header without an ops line
    header = replace(header, inputs=tuple(x for x in header.inputs if x[0] in ("v_ego", "gap_front", "v_rear",
                                                                                  "gap_rear")))
    rng = np.random.default_rng(0)
    inputs = {name: rng.uniform(1.0, 30.0, 50) for name, _ in header.inputs}
    inputs["v_rear"][::5] = 0.0  # where the long form is NaN, so values alone would keep both
    fs = enumerate_features(header, inputs, 3)
    texts = {f.text for f in fs.scalars}
    assert "v_ego / gap_front" in texts
    assert "v_ego * v_rear / (gap_front * v_rear)" not in texts
    # every feature has its own form: none is a rescaling or a rewriting of another
    atoms = Atoms()
    keys = [form_of(f.expr, atoms).key for f in fs.scalars]  # type: ignore[union-attr]
    assert len(keys) == len(set(keys))


def test_an_operator_the_algebra_does_not_know_is_an_opaque_atom(monkeypatch) -> None:  # noqa: ANN001
    """A new operator is one entry of the operator table: the normal form treats its
    applications as atoms (equal when their arguments are), and the enumerator builds
    features with it."""
    import numpy as np

    from ldips.lang import ops
    from ldips.lang.dims import LENGTH
    from ldips.lang.header import Header
    from ldips.lang.types import Num, Vec

    hypot = ops.Op("hypot", "call", (ops.Signature(("num", "num"), "num"),), ops.Same(),
                   lambda np_, a, b: np_.sqrt(a * a + b * b), commutative=True)
    turn = ops.Op("turn", "call", (ops.Signature(("vec",), "vec"),), ops.Same(),
                  lambda np_, v: np_.stack([-v[:, 1], v[:, 0]], axis=1))
    atoms = Atoms()
    a, b = leaf(atoms, "a", "num"), leaf(atoms, "b", "num")
    assert apply(atoms, hypot, (a, b)) == apply(atoms, hypot, (a, b))
    assert apply(atoms, hypot, (a, b)).key != apply(atoms, hypot, (a, a)).key
    assert apply(atoms, turn, (leaf(atoms, "p", "vec"),)).kind == "vec"
    monkeypatch.setattr(ops, "TABLE", ops.TABLE + (hypot, turn))
    header = Header(("A", "B"), (("x", Num(LENGTH)), ("y", Num(LENGTH)), ("p", Vec(LENGTH))), ("hypot", "turn", "norm"))
    rng = np.random.default_rng(0)
    fs = enumerate_features(header, {"x": rng.normal(size=50), "y": rng.normal(size=50),
                                     "p": rng.normal(size=(50, 2))}, depth=3)
    texts = {f.text for f in fs.scalars}
    # |turn(p)| = |p|: its own atom in the algebra, dropped by signature pruning for the smaller norm(p)
    assert {"hypot(x, y)", "norm(p)"} <= texts and "norm(turn(p))" not in texts
