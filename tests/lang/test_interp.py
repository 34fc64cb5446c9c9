"""The evaluator: a row evaluated alone (a table of one row) agrees exactly
with the same row in a batch, and both follow the semantics of
ASP_LANGUAGE.md section 4."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ldips.lang import nodes as n
from ldips.cli import main
from ldips.lang.interp import decide_all, values
from ldips.lang.parser import parse_text

ACTIONS = ("A", "B", "C")
# Inputs of the random programs: scalars a, b; vectors u, w; a boolean ok.
SCALARS, VECTORS = ("a", "b"), ("u", "w")

# -- random well-formed programs (types only; dimensions do not matter here) -----------------
special = st.sampled_from([0.0, -0.0, 1.0, -1.0, 0.5, 1e-300, 1e300, math.inf, -math.inf, math.nan])
floats = st.floats(allow_nan=True, allow_infinity=True, width=64) | special


def scalar_exprs(depth: int) -> st.SearchStrategy:
    leaf = st.one_of(st.builds(n.Number, st.floats(-10, 10) | special.filter(math.isfinite)),
                     st.sampled_from(SCALARS).map(n.Name))
    if depth == 0:
        return leaf
    s, v = scalar_exprs(depth - 1), vector_exprs(depth - 1)
    return st.one_of(
        leaf,
        st.builds(n.Binary, st.sampled_from(n.ARITH_OPS), s, s),
        st.builds(n.Neg, s),
        st.builds(n.Field, v, st.sampled_from("xy")),
        st.builds(lambda f, x: n.Call(f, (x,)), st.sampled_from(["abs", "sq", "sqrt", "sin", "cos"]), s),
        st.builds(lambda f, x: n.Call(f, (x,)), st.sampled_from(["norm", "angle"]), v),
        st.builds(lambda f, x, y: n.Call(f, (x, y)), st.sampled_from(["dist", "dot", "cross"]), v, v),
    )


def vector_exprs(depth: int) -> st.SearchStrategy:
    leaf = st.sampled_from(VECTORS).map(n.Name)
    if depth == 0:
        return leaf
    s, v = scalar_exprs(depth - 1), vector_exprs(depth - 1)
    return st.one_of(
        leaf,
        st.builds(n.Binary, st.sampled_from(["+", "-"]), v, v),
        st.builds(n.Binary, st.just("*"), s, v),
        st.builds(n.Binary, st.sampled_from(["*", "/"]), v, s),
        st.builds(n.Neg, v),
    )


def conditions(depth: int) -> st.SearchStrategy:
    s = scalar_exprs(2)
    leaf = st.one_of(
        st.builds(n.Compare, st.sampled_from(n.CMP_OPS), s, s),
        st.builds(n.Compare, st.sampled_from(n.EQ_OPS), st.builds(n.Start), st.sampled_from(ACTIONS).map(n.Name)),
        st.builds(n.BoolLit, st.booleans()),
        st.just(n.Name("ok")),
    )
    if depth == 0:
        return leaf
    c = conditions(depth - 1)
    return st.one_of(leaf, st.builds(n.Not, c), st.builds(n.Logic, st.sampled_from(n.LOGIC_OPS), c, c))


policies = st.builds(
    n.Policy,
    st.lists(st.builds(n.Branch, conditions(2), st.sampled_from(ACTIONS)), min_size=1, max_size=5).map(tuple),
    st.sampled_from(ACTIONS),
)


@st.composite
def tables(draw: st.DrawFn) -> tuple[dict[str, np.ndarray], np.ndarray]:
    rows = draw(st.integers(1, 8))
    env: dict[str, np.ndarray] = {}
    for name in SCALARS:
        env[name] = np.array(draw(st.lists(floats, min_size=rows, max_size=rows)), dtype=np.float64)
    for name in VECTORS:
        env[name] = np.array(draw(st.lists(st.tuples(floats, floats), min_size=rows, max_size=rows)),
                             dtype=np.float64).reshape(rows, 2)
    env["ok"] = np.array(draw(st.lists(st.booleans(), min_size=rows, max_size=rows)), dtype=bool)
    start = np.array(draw(st.lists(st.integers(0, 2), min_size=rows, max_size=rows)), dtype=np.int64)
    return env, start


def _one_row(state: dict[str, object]) -> dict[str, np.ndarray]:
    return {k: np.array([v], dtype=bool if isinstance(v, bool) else np.float64) for k, v in state.items()}


def decide(policy: n.Policy, state: dict[str, object], start: str) -> str:
    """The next action in one state, evaluated as a table of one row."""
    codes = decide_all(policy, ACTIONS, _one_row(state), np.array([ACTIONS.index(start)], dtype=np.int64))
    return ACTIONS[int(codes[0])]


def value1(e: n.Expr, state: dict[str, object], start: str) -> object:
    """The value of ``e`` in one state, evaluated as a table of one row."""
    return values(e, _one_row(state), np.array([ACTIONS.index(start)], dtype=np.int64), ACTIONS)[0]


def _state(env: dict[str, np.ndarray], i: int) -> dict[str, object]:
    out: dict[str, object] = {}
    for k, v in env.items():
        out[k] = tuple(float(c) for c in v[i]) if v.ndim == 2 else (bool(v[i]) if v.dtype == bool else float(v[i]))
    return out


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(policies, tables())
def test_vectorised_and_single_state_agree(policy: n.Policy, table) -> None:  # noqa: ANN001
    env, start = table
    codes = decide_all(policy, ACTIONS, env, start)
    for i in range(start.shape[0]):
        assert ACTIONS[codes[i]] == decide(policy, _state(env, i), ACTIONS[start[i]]), i


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scalar_exprs(3), tables())
def test_scalar_values_agree_bit_for_bit(e: n.Expr, table) -> None:  # noqa: ANN001
    env, start = table
    many = values(e, env, start, ACTIONS)
    for i in range(start.shape[0]):
        one = float(value1(e, _state(env, i), ACTIONS[start[i]]))
        assert (math.isnan(one) and math.isnan(many[i])) or one == many[i], (i, one, many[i])


@pytest.mark.parametrize("func", ["angle", "norm", "sin", "cos", "sqrt", "dist", "dot", "cross"])
def test_functions_agree_on_many_points(func: str) -> None:
    """Regression: angle() once used math.atan2 for one state and np.arctan2 for many,
    which differ in the last bit for about one point in twelve (e.g. (-1, -1.5))."""
    rng = np.random.default_rng(7)
    rows = 4000
    env = {"a": rng.uniform(-50, 50, rows), "b": rng.uniform(-5, 5, rows),
           "u": rng.uniform(-5, 5, (rows, 2)), "w": rng.uniform(-5, 5, (rows, 2)), "ok": np.zeros(rows, bool)}
    env["u"][0] = (-1.0, -1.5)
    arg = {"angle": "u", "norm": "u", "sin": "a", "cos": "a", "sqrt": "a", "dist": "u, w", "dot": "u, w",
           "cross": "u, w"}[func]
    e = parse_text(f"actions A, B\n\nif {func}({arg}) > 0: A\nelse: B\n").policy.branches[0].cond.left
    start = np.zeros(rows, dtype=np.int64)
    many = values(e, env, start, ACTIONS)
    one = np.array([value1(e, _state(env, i), "A") for i in range(rows)])
    same = (many == one) | (np.isnan(many) & np.isnan(one))
    assert same.all(), np.flatnonzero(~same)[:5]


# -- semantics spot checks -----------------------------------------------------------------
HEADER = "actions A, B, C\ninput a : num m\ninput b : num m\ninput u : vec m\ninput ok : bool\n\n"


def _run(policy_text: str, rows: list[dict], start: list[str] | None = None) -> list[str]:
    f = parse_text(HEADER + policy_text)
    env = {
        "a": np.array([r.get("a", 0.0) for r in rows], dtype=np.float64),
        "b": np.array([r.get("b", 0.0) for r in rows], dtype=np.float64),
        "u": np.array([r.get("u", (0.0, 0.0)) for r in rows], dtype=np.float64).reshape(len(rows), 2),
        "ok": np.array([r.get("ok", False) for r in rows], dtype=bool),
    }
    start = start or ["A"] * len(rows)
    codes = decide_all(f.policy, f.actions, env, np.array([f.actions.index(s) for s in start], dtype=np.int64))
    vector = [f.actions[c] for c in codes]
    single = [decide(f.policy, _state(env, i), start[i]) for i in range(len(rows))]
    assert vector == single
    return vector


def test_first_true_branch_wins() -> None:
    prog = "if a > 1: B\nelif a > 0: C\nelse: A\n"
    assert _run(prog, [{"a": 2}, {"a": 0.5}, {"a": -1}]) == ["B", "C", "A"]


def test_comparisons_with_nan_or_inf_are_false() -> None:
    for op in ("<", ">", "<=", ">="):
        prog = f"if a / b {op} 1: B\nelif !(a / b {op} 1): C\nelse: A\n"
        # 1/0 = inf, 0/0 = nan: the comparison is false, so its negation is true.
        assert _run(prog, [{"a": 1, "b": 0}, {"a": 0, "b": 0}, {"a": -1, "b": 0}]) == ["C", "C", "C"]
    assert _run("if sqrt(a) >= 0: B\nelse: A\n", [{"a": -1}, {"a": 4}]) == ["A", "B"]


def test_start_and_booleans() -> None:
    prog = "if start == B && !ok: B\nelif start != A || ok: C\nelse: A\n"
    rows = [{"ok": False}, {"ok": True}, {"ok": False}, {"ok": True}]
    assert _run(prog, rows, ["B", "B", "A", "A"]) == ["B", "C", "A", "C"]


def test_vector_operators() -> None:
    prog = "if norm(u) > 4.9 && norm(u) < 5.1 && dist(u, u * 2) > 4.9 && u.y / u.x > 1.3: B\nelse: A\n"
    assert _run(prog, [{"u": (3.0, 4.0)}, {"u": (4.0, 3.0)}]) == ["B", "A"]
    assert _run("if cross(u, -u) > -1e-9 && cross(u, -u) < 1e-9 && dot(u, u) > 24: A\nelse: B\n",
                [{"u": (3.0, 4.0)}]) == ["A"]
    assert _run("if angle(u) > 1.5 && angle(u) < 1.6: B\nelse: A\n", [{"u": (0.0, 1.0)}]) == ["B"]


def test_negative_literal_and_precedence() -> None:
    assert _run("if -a * 2 + 1 < -3: B\nelse: A\n", [{"a": 2.5}, {"a": 1}]) == ["B", "A"]
    assert _run("if a - b - 1 > 0: B\nelse: A\n", [{"a": 3, "b": 1}, {"a": 3, "b": 2}]) == ["B", "A"]


# -- ldips eval ------------------------------------------------------------------------------
PROGRAM = "actions Wait, Go\ninput gap : num m\n\nif gap > 2: Go\nelse: Wait\n"
DEMOS = "start,next,gap[m]\nWait,Go,5\nWait,Wait,1\nGo,Go,3\nGo,Wait,2.5\n"


@pytest.fixture
def files(tmp_path: Path) -> tuple[Path, Path]:
    (tmp_path / "p.asp").write_text(PROGRAM, encoding="utf-8")
    (tmp_path / "d.csv").write_text(DEMOS, encoding="utf-8")
    return tmp_path / "p.asp", tmp_path / "d.csv"


def test_eval_json(files: tuple[Path, Path]) -> None:
    prog, demos = files
    result = CliRunner().invoke(main, ["eval", str(prog), str(demos), "--format", "json"])
    assert result.exit_code == 0, result.output
    obj = json.loads(result.stdout)
    assert {"rows", "accuracy", "balanced_accuracy", "transitions"} <= set(obj)
    assert obj["rows"] == 4
    assert obj["accuracy"] == 0.75  # 2.5 > 2 says Go, the demonstration says Wait
    assert obj["balanced_accuracy"] == pytest.approx((1.0 + 0.5) / 2)
    assert {(t["start"], t["next"]): (t["n"], t["correct"]) for t in obj["transitions"]} == {
        ("Wait", "Go"): (1, 1), ("Wait", "Wait"): (1, 1), ("Go", "Go"): (1, 1), ("Go", "Wait"): (1, 0)}


def test_eval_text(files: tuple[Path, Path]) -> None:
    prog, demos = files
    result = CliRunner().invoke(main, ["eval", str(prog), str(demos)])
    assert result.exit_code == 0
    assert "accuracy 0.7500 (3/4 rows)" in result.stdout
    assert "Go -> Wait" in result.stdout


def test_eval_predictions(files: tuple[Path, Path], tmp_path: Path) -> None:
    prog, demos = files
    out = tmp_path / "pred.csv"
    result = CliRunner().invoke(main, ["eval", str(prog), str(demos), "--predictions", str(out)])
    assert result.exit_code == 0, result.output
    lines = out.read_text(encoding="utf-8").splitlines()
    # `predicted`, then the branch that decided and whether it was right.
    assert lines[0] == "start,next,gap[m],predicted,branch,correct"
    assert [ln.rsplit(",", 3)[1] for ln in lines[1:]] == ["Go", "Wait", "Go", "Go"]
    assert [ln.rsplit(",", 3)[0] for ln in lines] == DEMOS.splitlines()
    # The predictions file is itself a valid demonstration table for the program.
    again = CliRunner().invoke(main, ["eval", str(prog), str(out)])
    assert again.exit_code == 0


def test_eval_refuses_to_overwrite_an_input(files: tuple[Path, Path]) -> None:
    prog, demos = files
    for target in (demos, prog):
        before = target.read_text(encoding="utf-8")
        result = CliRunner().invoke(main, ["eval", str(prog), str(demos), "--predictions", str(target)])
        assert result.exit_code == 2
        assert "refusing to overwrite" in result.stderr
        assert target.read_text(encoding="utf-8") == before


def test_eval_rejects_sketches(files: tuple[Path, Path]) -> None:
    prog, demos = files
    prog.write_text(PROGRAM.replace("gap > 2", "gap > ?x"), encoding="utf-8")
    result = CliRunner().invoke(main, ["eval", str(prog), str(demos)])
    assert result.exit_code == 1
    assert "error[E304]" in result.stderr and ":4:10:" in result.stderr
    prog.write_text("actions Wait, Go\ninput gap : num m\n", encoding="utf-8")
    result = CliRunner().invoke(main, ["eval", str(prog), str(demos)])
    assert result.exit_code == 1 and "error[E304]" in result.stderr


# -- comparisons with a NaN or infinite side are false (ASP_LANGUAGE.md section 4) ---------------
# Checked against a plain-Python reading of the rule, not one evaluator against the other: a guard
# removed from both evaluators alike would keep them in agreement.
quotients = st.sampled_from([0.0, -0.0, 1.0, -1.0, 2.5, -3.0, 1e300, -1e300, 1e-300])


@settings(max_examples=200, deadline=None)
@given(a=st.lists(quotients, min_size=1, max_size=8), b=st.lists(quotients, min_size=1, max_size=8),
       op=st.sampled_from(["<", ">", "<=", ">="]), t=st.sampled_from([-1.0, 0.0, 0.5, 1e308]))
def test_comparison_of_a_quotient_follows_the_rule(a, b, op, t) -> None:
    rows = min(len(a), len(b))
    av, bv = np.array(a[:rows]), np.array(b[:rows])
    f = parse_text(HEADER + f"if a / b {op} {t!r}: B\nelif !(a / b {op} {t!r}): C\nelse: A\n")
    env = {"a": av, "b": bv, "u": np.zeros((rows, 2)), "ok": np.zeros(rows, dtype=bool)}
    got = [f.actions[c] for c in decide_all(f.policy, f.actions, env, np.zeros(rows, dtype=np.int64))]
    cmp = {"<": lambda x: x < t, ">": lambda x: x > t, "<=": lambda x: x <= t, ">=": lambda x: x >= t}[op]
    want = []
    for x, y in zip(av.tolist(), bv.tolist()):
        if y == 0.0:
            q = math.nan if (x == 0.0 or math.isnan(x)) else math.copysign(math.inf, x) * math.copysign(1.0, y)
        else:
            q = x / y  # may overflow to an infinity, which is false too
        want.append("B" if math.isfinite(q) and cmp(q) else "C")
    assert got == want, (av, bv)


def test_eval_of_rows_that_divide_by_zero(tmp_path: Path) -> None:
    """`ldips eval` end to end: gap / v with v = 0 is inf, with v = -0 -inf, and NaN
    for 0 / 0; a comparison with any of them is false, whichever way it points."""
    prog = tmp_path / "p.asp"
    prog.write_text("actions Wait, Go, Stop\ninput gap : num m\ninput v : num m/s\n\n"
                    "if gap / v > 2: Go\nelif gap / v < -2: Stop\nelse: Wait\n", encoding="utf-8")
    demos = tmp_path / "d.csv"
    demos.write_text("start,next,gap[m],v[m/s]\n"
                     "Wait,Wait,4,0\nWait,Wait,4,-0\nWait,Wait,0,0\n"  # inf, -inf, NaN: neither branch fires
                     "Wait,Go,6,1\nWait,Stop,6,-1\nWait,Wait,1,1\n", encoding="utf-8")
    pred = tmp_path / "pred.csv"
    result = CliRunner().invoke(main, ["eval", str(prog), str(demos), "--predictions", str(pred), "--format", "json"])
    assert result.exit_code == 0, result.output
    import csv

    predicted = [row["predicted"] for row in csv.DictReader(pred.read_text(encoding="utf-8").splitlines())]
    assert predicted == ["Wait", "Wait", "Wait", "Go", "Stop", "Wait"]
    assert json.loads(result.stdout)["accuracy"] == 1.0
