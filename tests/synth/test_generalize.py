"""L3 that generalizes: the smallest program that says it, Occam's choice among held-out
scores, logistic boundaries for stochastic switches, positions from an arbitrary origin, and
one condition learned from every switch to an action (issue 20)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import checked

from ldips import api
from ldips.data.demos import Demos
from ldips.data.folds import Tally
from ldips.lang import nodes as n
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.interp import decide_all
from ldips.lang.parser import parse_text
from ldips.synth.l1.logistic import boundary
from ldips.synth.l2 import frames
from ldips.synth.l3.predicates import Config, _Choice, occam
from ldips.synth.l3.simplify import simplify
from ldips.synth.run import Options, synthesize

ABC = "actions A, B, C\ninput d : num m\ninput e : num m\n"


def _policy(body: str) -> n.Policy:
    policy = parse_text(ABC + "\n" + body).policy
    assert policy is not None
    return policy


def _rows(seed: int, k: int = 400) -> tuple[dict[str, np.ndarray], np.ndarray]:
    rng = np.random.default_rng(seed)
    return {"d": rng.uniform(0, 5, k), "e": rng.uniform(0, 5, k)}, rng.integers(0, 3, k)


# -- simplify: exact rewrites ----------------------------------------------------------------------
@pytest.mark.parametrize("body, want", [
    # a branch that can never fire goes; `&& true` folds away
    ("if start == A && false: B\nelif d < 2 && true: C\nelse: A\n", "if d < 2: C\nelse: A\n"),
    # one predicate under disjoint start tests: one branch, its start test the shortest
    ("if start == A && d < 2: C\nelif start == C && e > 1: A\nelif start == B && d < 2: C\nelse: B\n",
     "if start != C && d < 2: C\nelif start == C && e > 1: A\nelse: B\n"),
    # ...but not past a branch that takes some of its rows first
    ("if start == A && d < 2: C\nelif start == B && e > 1: A\nelif start == B && d < 2: C\nelse: B\n",
     "if start == A && d < 2: C\nelif start == B && e > 1: A\nelif start == B && d < 2: C\nelse: B\n"),
    # `elif true` is the default, and what follows it never fires
    ("if d < 1: A\nelif true: B\nelif e < 2: C\nelse: C\n", "if d < 1: A\nelse: B\n"),
    # a start test inside the predicate (a pooled condition's) is part of the branch's start test
    ("if start == A && (d < 2 && start != C): C\nelif start == B && (start != C && e > 1): A\nelse: B\n",
     "if start == A && d < 2: C\nelif start == B && e > 1: A\nelse: B\n"),
])
def test_exact_rewrites_change_no_decision_anywhere(body: str, want: str) -> None:
    policy = _policy(body)
    inputs, start = _rows(0)
    got = simplify(policy, ("A", "B", "C"), inputs, start)
    assert got == _policy(want)
    fresh, fresh_start = _rows(1, 2000)  # exact: fresh rows too
    assert np.array_equal(decide_all(got, ("A", "B", "C"), fresh, fresh_start),
                          decide_all(policy, ("A", "B", "C"), fresh, fresh_start))


def test_a_branch_that_decides_no_training_row_goes() -> None:
    """d never exceeds 5 m on the training rows: `d > 7` (a threshold placed past every row)
    decides none of them, and `e < 1` after `e < 2` is reached by none it holds on."""
    policy = _policy("if start == A && d > 7: C\nelif e < 2: B\nelif e < 1: C\nelif start == C && e < 1: C\n"
                     "else: A\n")
    inputs, start = _rows(0)
    got = simplify(policy, ("A", "B", "C"), inputs, start)
    # a stay decides no row either (`e < 2` takes them first) but is kept: a start continues where no row says
    assert got == _policy("if e < 2: B\nelif start == C && e < 1: C\nelse: A\n")


def test_a_start_test_goes_only_where_training_rows_of_the_other_starts_bear_it_out() -> None:
    policy = _policy("if start == C && d < 3: A\nelif start == C: C\nelse: B\n")
    actions = ("A", "B", "C")
    rng = np.random.default_rng(2)
    starts = np.r_[np.full(60, 1), np.full(60, 2)]
    # start-B rows below 1 m stay B: without the start test they would go to A
    near = {"d": np.r_[rng.uniform(0, 1, 30), rng.uniform(4, 5, 30), rng.uniform(0, 5, 60)], "e": np.zeros(120)}
    assert "start == C && d < 3" in _text(simplify(policy, actions, near, starts))
    # start-B rows only above 4 m: dropping the test changes no training decision, but no
    # B row says what B does below 3 m either, so it stays
    far = {"d": np.r_[rng.uniform(4, 5, 60), rng.uniform(0, 5, 60)], "e": np.zeros(120)}
    assert "start == C && d < 3" in _text(simplify(policy, actions, far, starts))


def test_a_start_test_the_training_rows_show_unneeded_is_dropped() -> None:
    # B's rows below 2 m go to C by the next branch anyway, and there are such rows
    policy = _policy("if start == A && d < 2: C\nelif d < 2: C\nelse: A\n")
    rng = np.random.default_rng(3)
    inputs = {"d": rng.uniform(0, 5, 300), "e": np.zeros(300)}
    start = rng.integers(0, 2, 300)
    assert simplify(policy, ("A", "B", "C"), inputs, start) == _policy("if d < 2: C\nelse: A\n")


def _text(p: n.Policy) -> str:
    from ldips.lang.pretty import expr

    return "\n".join(f"{expr(b.cond)}: {b.action}" for b in p.branches)


# -- Occam's choice --------------------------------------------------------------------------------
def _choice(atoms: int, depth: int, f1s: tuple[float, ...]) -> _Choice:
    f1 = float(np.mean(f1s))
    # a tally with that F1: tp / (tp + (fp + fn) / 2)
    tally = Tally(f1 * 100, (1 - f1) * 100, (1 - f1) * 100)
    return _Choice(Config(0.0, depth), atoms, tally, f1s, np.zeros(0, dtype=bool))


def test_occam_takes_the_simplest_within_one_standard_error_of_the_best() -> None:
    best = _choice(4, 3, (0.95, 0.90, 0.97, 0.93, 0.95))
    near = _choice(2, 3, (0.95, 0.89, 0.96, 0.92, 0.94))  # within one SE of the best
    far = _choice(1, 1, (0.60, 0.55, 0.70, 0.65, 0.60))
    assert occam([best, near, far]) is near
    shallower = _choice(2, 2, (0.94, 0.89, 0.96, 0.92, 0.94))
    assert occam([best, near, far, shallower]) is shallower  # as few atoms, shallower features
    # with no spread over the folds, only equal scores tie: the best stays
    sure = _choice(4, 3, (0.95,) * 5)
    assert occam([sure, _choice(2, 3, (0.94,) * 5)]) is sure


# -- logistic boundaries ---------------------------------------------------------------------------
def test_the_logistic_boundary_of_a_stochastic_switch_is_its_midpoint() -> None:
    rng = np.random.default_rng(4)
    f = rng.uniform(0, 10, 4000)
    switched = rng.uniform(size=f.size) < 1 / (1 + np.exp(-(4.0 - f) / 0.3))  # switches below 4, softly
    x, slope = boundary(f, switched, upper=True)
    assert abs(x - 4.0) < 0.05 and 2.0 < slope < 5.0
    assert boundary(f, f < 4.0, upper=True) is None  # separated rows: no finite maximum
    assert boundary(f, switched, upper=False) is None  # the wrong side


# -- positions from an arbitrary origin ------------------------------------------------------------
def test_positions_far_from_their_origin_form_a_frame_and_only_gaps_survive_it() -> None:
    header = checked("actions Go, Stop\ninput x : num m\ninput rf_x : num m\ninput gap : num m\n"
                     "input vx : num m/s\n").header
    rng = np.random.default_rng(5)
    x = 1000 + rng.uniform(0, 50, 200)
    inputs = {"x": x, "rf_x": x + rng.uniform(5, 40, 200), "gap": rng.uniform(0, 30, 200),
              "vx": rng.uniform(20, 30, 200)}
    names = frames.frame(header, inputs)
    assert names == ("x", "rf_x")  # gap varies about as much as it is large: its zero means something
    base, moved = frames.probe(inputs, names, np.arange(200))

    def expr(text: str) -> n.Expr:
        policy = parse_text("actions Go, Stop\ninput x : num m\ninput rf_x : num m\ninput gap : num m\n"
                            f"input vx : num m/s\nif {text} < 1: Stop\nelse: Go\n").policy
        assert policy is not None and isinstance(policy.branches[0].cond, n.Compare)
        return policy.branches[0].cond.left

    for keeps in ("rf_x - x", "(rf_x - x) / vx", "gap / vx"):
        assert frames.invariant(expr(keeps), base, moved), keeps
    for loses in ("x / vx", "sq(rf_x) / (x * vx)", "rf_x + gap"):
        assert not frames.invariant(expr(loses), base, moved), loses
    assert frames.frame(header, {**inputs, "x": rng.uniform(-20, 20, 200)}) == ()  # one far input: no frame


# -- one condition from every switch to an action --------------------------------------------------
def test_a_transition_with_few_examples_decides_fresh_rows_as_the_others_do() -> None:
    """A, B and C switch to Stop below 2 m; C shows it four times. Alone, C's four rows leave the
    threshold anywhere between its nearest rows; learned with A's and B's (borrowed or pooled), it is 2 m."""
    header = "actions A, B, C, Stop\ninput d : num m\ninput junk : num m\n"
    rng = np.random.default_rng(6)
    parts = []
    for code, switches in ((0, 40), (1, 40), (2, 4)):
        for episode in range(4):
            k = 30
            d = np.linspace(4.5, 0.5, k) + rng.normal(0, 0.05, k)
            stop = d < 2.0
            if code == 2 and episode >= switches:  # C: four switching episodes, the others stay far
                d, stop = rng.uniform(3, 5, k), np.zeros(k, dtype=bool)
            parts.append((np.full(k, code), np.where(stop, 3, code), d, np.full(k, len(parts))))
    start = np.concatenate([p[0] for p in parts])
    nxt = np.concatenate([p[1] for p in parts])
    stay = start != 3
    d = np.concatenate([p[2] for p in parts])
    table = Demos("<t>", ("A", "B", "C", "Stop"), {"d": d, "junk": rng.uniform(0, 5, d.size)}, start, nxt,
                  np.concatenate([p[3] for p in parts]), None).subset(stay)
    result = synthesize(checked(header), table, Options(depth=1))
    program = checked(result.text)
    probe = np.linspace(1.7, 2.3, 61)
    for code in range(3):
        got = api.predict(program, Demos("<t>", table.actions, {"d": probe, "junk": np.full(61, 2.5)},
                                         np.full(61, code), np.zeros(61, dtype=np.int64), None, None))
        below = got[probe < 1.95] == 3
        above = got[probe > 2.05] == code
        assert below.all() and above.all(), (table.actions[code], result.text)


def test_the_report_gives_each_own_predicates_chosen_size(tmp_path) -> None:
    from conftest import ROOT, run_cli

    res = run_cli("synth", str(ROOT / "sketches" / "kick_header.asp"), str(ROOT / "demos" / "kick.csv"),
                  "--report", str(tmp_path / "r.json"), "-o", str(tmp_path / "p.asp"))
    assert res.exit_code == 0, res.output
    import json

    branches = json.loads((tmp_path / "r.json").read_text())["branches"]
    own = [b for b in branches if b["borrowed_from"] is None]
    assert own and all(b["cross_validation"]["atoms"] == b["condition"].count(" < ") + b["condition"].count(" > ")
                       for b in own)
    assert all(b["cross_validation"]["atoms"] is None for b in branches if b["borrowed_from"] is not None)
    assert "atom(s) chosen" in res.output or all(b["cross_validation"]["larger_f1"] is None for b in own)


def test_a_rule_that_ignores_the_start_is_written_once() -> None:
    """A demonstrator whose rule does not look at the current action (go to C below 1 m,
    else to B above 3 m, else A): the program needs no start test and decides fresh rows of
    every start as the rule does, by default (conditions merged, start tests the rows show unneeded dropped) and with
    --decision-list (the start-independent list)."""
    from ldips.data.synthetic import demonstrate

    rule = checked(ABC + "\nif d < 1: C\nelif d > 3: B\nelse: A\n")
    table = demonstrate(rule, 900, 8)  # d and e uniform in [0, 4] m, random start actions
    table = Demos(table.name, table.actions, table.inputs, table.start, table.next,
                  np.arange(table.n, dtype=np.int64) // 60, None)
    listed = synthesize(checked(ABC), table, Options(depth=1, decision_list=True))
    assert "start" not in listed.text.split("\n\n", 1)[-1], listed.text
    fresh = demonstrate(rule, 3000, 9)
    assert api.evaluate(checked(listed.text), fresh)[1].accuracy >= 0.99
    pooled = synthesize(checked(ABC), table, Options(depth=1))
    assert "start" not in pooled.text.split("\n\n", 1)[-1], pooled.text
    assert api.evaluate(checked(pooled.text), fresh)[1].accuracy >= 0.99


def _dead_and_merged() -> tuple[Demos, str]:
    """A switches to B below 3 m (and, twice, to C where nothing tells C's rows from A's);
    B switches to D below 1 m. The written program drops A -> C's branch, so its branches
    are not the transitions' (the learned order A -> C, A -> B, B -> D)."""
    rng = np.random.default_rng(1)
    start, nxt, d, episode = [], [], [], []
    for ep in range(6):
        s = 0
        for i in range(40):
            x = 10 - 0.25 * i + rng.uniform(-0.05, 0.05)
            if s == 0:
                to = 2 if (ep < 2 and i == 10) else (1 if x < 3 else 0)
            elif s == 1:
                to = 3 if x < 1 else 1
            else:
                to = 0 if s == 2 else 3
            start.append(s), nxt.append(to), d.append(x), episode.append(ep)
            s = to
    k = len(d)
    table = Demos("<t>", ("A", "B", "C", "D"), {"d": np.array(d), "v": rng.uniform(0, 2, k)},
                  np.array(start), np.array(nxt), np.array(episode), None)
    return table, "actions A, B, C, D\ninput d : num m\ninput v : num m/s\n"


def test_the_summary_shows_each_transition_the_thresholds_it_learned_where_they_stand() -> None:
    """The summary's branch lines find a transition's thresholds by the numbers it learned,
    not by its place among the reports: with a branch simplified away, the branch numbers
    of the program and of the transitions differ."""
    table, header = _dead_and_merged()
    done = api.synthesize(checked(header), table, Diagnostics(), sketch_name="<t>")
    assert done is not None
    rows, rest = done.branch_rows()
    shown = {r.report.heading: [t.comparison for t in r.thresholds] for r in rows}
    assert shown["A -> B"] == ["d < 3"], (shown, done.text)
    assert shown["B -> D"] == ["d < 1"], (shown, done.text)
    assert shown.get("A -> C", []) == [], (shown, done.text)
    for r in rows:
        for t in r.thresholds:
            assert t.branch == r.report.program_branch, (r.report.heading, t.comparison, done.text)
    program = checked(done.text).file.policy
    assert program is not None
    for r in rows:
        at = r.report.program_branch
        if at is not None:
            assert program.branches[at].action == r.report.action, (r.report.heading, done.text)


def test_each_transition_is_placed_in_the_branch_that_holds_its_condition() -> None:
    """``placed`` pairs the reports with the simplified policy's branches: a merged condition
    (one object borrowed by two starts) with its one branch, a predicate ``true`` by its form,
    a folded-away one with none."""
    from ldips.synth.l3.policies import placed
    from ldips.synth.report import TransitionBranch

    actions = ("A", "B", "C")
    shared = _policy("if d < 2: C\nelse: A\n").branches[0].cond

    def guard(s: str, pred: n.Expr | None) -> n.Expr:
        test: n.Expr = n.Compare("==", n.Start(), n.Name(s))
        return test if pred is None else n.Logic("&&", test, pred)

    learned = n.Policy((
        n.Branch(guard("A", n.BoolLit(False)), "B"),  # learned false: folded away
        n.Branch(guard("A", shared), "C"),
        n.Branch(guard("B", None), "A"),  # B always switches to A
        n.Branch(guard("B", shared), "C"),  # (never reached after it: kept in the learned order)
    ), "A")
    reports = [TransitionBranch(index=i, start=s, action=a, condition="", positives=1, negatives=1, correct=1.0,
                                total=2.0) for i, (s, a) in enumerate((("A", "B"), ("A", "C"), ("B", "A"), ("B", "C")))]
    written = n.Policy((
        n.Branch(guard("B", None), "A"),
        n.Branch(n.Logic("&&", n.Compare("!=", n.Start(), n.Name("C")), shared), "C"),
    ), "A")
    got = [r.program_branch for r in placed(reports, learned, written, actions)]  # type: ignore[union-attr]
    assert got == [None, 1, 0, 1]
