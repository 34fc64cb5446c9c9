"""Synthesis benchmarks (issues 3 and 10): fresh-row accuracy, wall and CPU
time per case, the exact threshold path against Z3-only on the same
problems, and whether --timeout holds.

    .venv/bin/python benchmarks/bench_synth.py [--quick]

Columns: training, cross-validated (where the run cross-validates; "-"
otherwise) and fresh-row test accuracy, fresh recall of the case's rare
transition (where it has one), features enumerated, the synthesis wall and
CPU time; then the threshold (L1) problems that run met, solved again with
the exact path and with Z3 alone (at most 40, evenly sampled), total
seconds of each, their ratio, and how many optima differed.

Cases: the one-threshold stop/go rule, the Figure-1 kick rule from its
sketch (L2) and from the header alone (L3), a depth-3 feature mixing three
dimensions, the 5%-noise variant, a 700-row 4-action set with vector
inputs (L3), a 500-row 3-action L3 problem at depth 3; and (issue 10) a
five-atom condition from the header alone (beyond the old three), and the
kick rule with only three Goto -> Kick training rows (a rare transition that
should borrow Inter -> Kick's condition). Each is synthesized once with the
default engine and options.

Budgets: ``ldips synth sketches/passer.asp demos/passer.csv --timeout S`` as
a subprocess, wall time to exit and the exit status, for S = 0.1, 5 and 30
(the whole search takes about 70 s).

The script runs against older versions of ldips too (options they do not
have are left out), for before/after comparisons in one session:
``PYTHONPATH=OLD_CHECKOUT .venv/bin/python benchmarks/bench_synth.py``.
"""

from __future__ import annotations

import sys
import time

from ldips.lang.checker import check
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.parser import parse_text
import ldips.synth.l1.solve
from ldips import api
from ldips.synth.run import Options, synthesize
from ldips.data.synthetic import demonstrate, kick_states

STOP_GO = "actions Stop, Go\ninput gap : num m\ninput v : num m/s\ninput t_h : num s\n"
KICK = "actions Goto, Inter, Kick\ninput p_r : vec m\ninput v_r : vec m/s\ninput p_b : vec m\ninput v_b : vec m/s\n"
KICK_TRUTH = KICK + "\nif start == Kick || (dist(p_r, p_b) < 0.2 && norm(v_r - v_b) < 0.5): Kick\nelif norm(v_b) > 1: Inter\nelse: Goto\n"
FOUR = ("actions Wait, Approach, Grab, Retreat\ninput p_r : vec m\ninput v_r : vec m/s\ninput p_o : vec m\n"
        "input v_o : vec m/s\n")
FOUR_TRUTH = FOUR + """
if start == Grab && norm(v_o) > 1: Retreat
elif start == Grab: Grab
elif dist(p_r, p_o) < 0.3 && norm(v_r - v_o) < 0.6: Grab
elif start == Retreat && dist(p_r, p_o) < 2: Retreat
elif norm(v_o) < 1.2: Approach
else: Wait
"""

FIVE = "actions Stop, Go\ninput a : num m\ninput b : num m\ninput c : num s\ninput d : num s\ninput e : num m/s\n"
FIVE_TRUTH = FIVE + "\nif a < 3 && b > 1 && c < 4 && d > 1.5 && e < 1.5: Stop\nelse: Go\n"


def few_goto_kick(d):  # noqa: ANN001, ANN201
    """The kick rows with only the first three Goto -> Kick rows kept."""
    import numpy as np

    rare = np.flatnonzero((d.start == 0) & (d.next == 2))
    keep = np.ones(d.n, dtype=bool)
    keep[rare[3:]] = False
    return d.subset(keep)


CASES = [
    # name, sketch, truth, rows, sampler, noise, min_accuracy, train transform, rare transition
    ("stop/go threshold (L1)", STOP_GO + "\nif gap < ?x: Stop\nelse: Go\n", STOP_GO + "\nif gap < 2.5: Stop\nelse: Go\n", 200, None, 0.0, 1.0, None, None),
    ("kick, Figure-1(c) sketch (L1+L2)", KICK + "\nif start == Kick || (dist(p_r, p_b) < ?x && norm(v_r - v_b) < ?x): Kick\nelif ?e > ?x: Inter\nelse: Goto\n", KICK_TRUTH, 400, kick_states, 0.0, 1.0, None, None),
    ("kick, header only (L3)", KICK, KICK_TRUTH, 400, kick_states, 0.0, 1.0, None, None),
    ("depth-3 feature gap - v*t_h (L2)", STOP_GO + "\nif ?e < ?x: Stop\nelse: Go\n", STOP_GO + "\nif gap - v * t_h < 1.5: Stop\nelse: Go\n", 400, None, 0.0, 1.0, None, None),
    ("5% label noise, header only (L3)", STOP_GO, STOP_GO + "\nif gap / v < 1.2: Stop\nelse: Go\n", 400, None, 0.05, 0.9, None, None),
    ("700 rows, 4 actions, vectors (L3)", FOUR, FOUR_TRUTH, 700, None, 0.0, 1.0, None, None),
    ("500 rows, 3 actions, depth 3 (L3)", KICK, KICK_TRUTH, 500, kick_states, 0.0, 1.0, None, None),
    ("five-atom condition (L3)", FIVE, FIVE_TRUTH, 1200, None, 0.0, 1.0, None, None),
    ("3 Goto -> Kick rows (L3, rare)", KICK, KICK_TRUTH, 400, kick_states, 0.0, 1.0, few_goto_kick, ("Goto", "Kick")),
]


def rare_kick() -> None:
    """The bundled demos/kick.csv with three of its eight Goto -> Kick rows
    kept, judged on demos/kick_test.csv: is the rare switch learned?"""
    from pathlib import Path

    from ldips.lang.diagnostics import Diagnostics

    root = Path(__file__).resolve().parent.parent
    diags = Diagnostics()
    header = api.load_asp(root / "sketches" / "kick_header.asp", diags)
    train, _ = api.load_demos_for(header.header, root / "demos" / "kick.csv", diags)
    test, _ = api.load_demos_for(header.header, root / "demos" / "kick_test.csv", diags)
    t0 = time.perf_counter()
    result = synthesize(header, few_goto_kick(train), options())
    wall = time.perf_counter() - t0
    fresh = api.evaluate(checked(result.text), test)[1]
    (t,) = [t for t in fresh.transitions if (t.start, t.next) == ("Goto", "Kick")]
    (line,) = [b for b in result.text.splitlines() if b.split(":")[-1].strip() == "Kick" and "start == Goto" in b]
    print(f"demos/kick.csv with 3 Goto -> Kick rows: fresh Goto -> Kick {t.correct}/{t.n}, accuracy {fresh.accuracy:.3f}"
          f" ({wall:.2f} s): {line.strip()}", flush=True)


def options(**kw: object) -> Options:
    """Options with only the fields this version of ldips has."""
    from dataclasses import fields

    names = {f.name for f in fields(Options)}
    return Options(**{k: v for k, v in kw.items() if k in names})  # type: ignore[arg-type]


def checked(text: str):
    diags = Diagnostics()
    c = check(parse_text(text), "<bench>", diags)
    assert c is not None, diags.items
    return c


def record_problems(sketch, train, options):
    """Synthesize once, keeping every threshold problem the engine solved."""
    import importlib

    # the stages that call ldips.synth.l1.solve.solve (this version's or an older one's)
    stages = []
    for name in ("ldips.synth.run", "ldips.synth.l1.atoms", "ldips.synth.l3.policies", "ldips.synth.l3.predicates", "ldips.synth.fill"):
        try:
            module = importlib.import_module(name)
        except ImportError:
            continue
        if getattr(module, "solve", None) is ldips.synth.l1.solve.solve:
            stages.append(module)
    seen = []
    real = ldips.synth.l1.solve.solve

    def spy(problem, **kw):
        seen.append(problem)
        return real(problem, **kw)

    for m in stages:
        m.solve = spy
    try:
        t0 = time.perf_counter()
        result = synthesize(sketch, train, options)
        elapsed = time.perf_counter() - t0
    finally:
        for m in stages:
            m.solve = real
    return result, elapsed, seen


def compare_engines(problems, limit: int):
    """Solve the same problems with the exact path and with Z3 alone: total seconds each."""
    from ldips.synth.l1.solve import solve

    if len(problems) > limit:  # an even, deterministic sample
        step = len(problems) / limit
        problems = [problems[int(i * step)] for i in range(limit)]
    t_exact = t_z3 = 0.0
    mismatches = 0
    for p in problems:
        t0 = time.perf_counter()
        a = solve(p, engine="auto")
        t_exact += time.perf_counter() - t0
        t0 = time.perf_counter()
        b = solve(p, engine="z3", timeout_ms=60_000)
        t_z3 += time.perf_counter() - t0
        mismatches += abs(a.score - b.score) > 1e-6
    return len(problems), t_exact, t_z3, mismatches


def budgets() -> None:
    """--timeout on the passer header: wall time to exit, exit status."""
    import subprocess
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    ldips = [sys.executable, "-m", "ldips"]
    for timeout in ("0.1", "5", "30"):
        t0 = time.perf_counter()
        done = subprocess.run(ldips + ["synth", "sketches/passer.asp", "demos/passer.csv", "--timeout", timeout],
                              cwd=root, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        marked = "ran out" in done.stdout.split("\n\n")[0]
        print(f"synth passer --timeout {timeout:>4}: exit {done.returncode} after {wall:6.2f} s wall"
              f" (program marked as found in time: {'yes' if marked else 'no'})", flush=True)


def main() -> None:
    import resource

    quick = "--quick" in sys.argv
    print(f"{'case':<36} {'rows':>5} {'train':>6} {'cv':>6} {'test':>6} {'rare':>9} {'features':>8} {'wall s':>7}"
          f" {'cpu s':>6} {'L1 probs':>8} {'exact s':>8} {'z3 s':>8} {'ratio':>6} {'diff':>4}")
    for name, sketch, truth, rows, sampler, noise, min_acc, transform, rare in CASES:
        t_c, s_c = checked(truth), checked(sketch)
        kw = {"sampler": sampler} if sampler else {}
        train = demonstrate(t_c, rows, 11, noise=noise, **kw)
        if transform is not None:
            train = transform(train)
        test = demonstrate(t_c, 3000, 12, **kw)
        cpu0 = resource.getrusage(resource.RUSAGE_SELF).ru_utime
        fast, t_fast, problems = record_problems(s_c, train, options(min_accuracy=min_acc))
        cpu = resource.getrusage(resource.RUSAGE_SELF).ru_utime - cpu0
        fresh = api.evaluate(checked(fast.text), test)[1]
        feats = fast.features.total_enumerated if fast.features else 0
        cv = getattr(fast, "cross_validation", None)
        cv_text = f"{cv.score.accuracy:.3f}" if cv is not None else "-"
        rare_text = "-"
        if rare is not None:
            (t,) = [t for t in fresh.transitions if (t.start, t.next) == rare]
            rare_text = f"{t.correct}/{t.n}"
        line = (f"{name:<36} {train.n:>5} {fast.training.accuracy:>6.3f} {cv_text:>6} {fresh.accuracy:>6.3f}"
                f" {rare_text:>9} {feats:>8} {t_fast:>7.2f} {cpu:>6.2f}")
        if not quick:
            k, te, tz, diff = compare_engines(problems, limit=40)
            line += f" {k:>8} {te:>8.3f} {tz:>8.2f} {tz / max(te, 1e-9):>6.0f} {diff:>4}"
        print(line, flush=True)
    rare_kick()
    if not quick:
        budgets()


if __name__ == "__main__":
    main()
