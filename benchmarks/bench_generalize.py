"""Generalization from demonstrators that are not our reference programs.

    .venv/bin/python benchmarks/bench_generalize.py [--cases braking,...] [--train 3,10] [--test 20]
                                                   [--sim 1000] [--json OUT.json] [--show]

Each case is a simulated task and a demonstrator that is not a reference
program: it switches stochastically near its boundary, late or early, or
from noisy perception. Programs are synthesized by LDIPS-L3 from the task's
header alone with default settings, as a new user would, from ``--train``
episodes, and judged on ``--test`` episodes they did not see (open loop, on the
demonstrated start actions) and in closed loop in the simulator on ``--sim``
problems of the task's standard test seed. Beside them: the demonstrator's own
rule made deterministic (the program it would be without its noise) and a
decision tree on the raw inputs chosen by episode-wise cross-validation
(:func:`ldips.baselines.tree.train_tree`).

Columns: balanced accuracy and accuracy on the unseen episodes; the
demonstrated action changes found within 2 rows and the false alarms per
1,000 decisions (:func:`ldips.data.score.changes`); program size (branches,
atoms); simulator success; synthesis wall time; and whether the generating
feature was recovered (its normal form appears among the program's features).
Peak RSS of the process is printed at the end.
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pathlib import Path

from ldips.synth.options import Options
from ldips import api
from ldips.data.demos import Demos
from ldips.data.score import changes, score
from ldips.envs.base import Task
from ldips.lang import nodes as n
from ldips.lang.checker import Checked
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.source import SourceFile


ROOT = Path(__file__).resolve().parent.parent

@dataclass(frozen=True)
class Case:
    """A task, a demonstrator of it, the demonstrator's rule made deterministic."""

    name: str
    task: Callable[[], Task]
    demonstrator: Callable[[int], Any]  # seed -> batch policy
    rule: str  # the deterministic rule as an .asp program
    #: the quantity the rule compares (its normal form is looked for in the program)
    feature: str | None = None
    train_seed: int = 1
    test_seed: int = 2
    notes: str = ""


def _braking() -> Case:
    from ldips.envs.braking.task import BrakingTask, Demonstrator, REFERENCE

    return Case("braking", BrakingTask, lambda seed: Demonstrator(brake_spread=0.02, seed=seed), REFERENCE,
                "(target - pos) * decMax / sq(vel)",
                notes="switches Accelerate/Cruise -> Brake with probability sigmoid((0.55 - r) / 0.02) per step, "
                      "r = (target - pos) * decMax / vel^2; Accelerate -> Cruise with sigmoid((vel - vMax) / 0.1 m/s)")


def _merge() -> Case:
    from ldips.envs.highway.merge import REFERENCE, Demonstrator, MergeTask

    return Case("merge", MergeTask, lambda seed: Demonstrator(seed=seed), REFERENCE, "rf_x - x",
                train_seed=53, test_seed=54,
                notes="the TTC rule of sketches/merge_ref.asp, ignoring the current action, driven with perception "
                      "noise (1 m, 0.5 m/s), a reaction delay of 1 step and stochastic switching near each threshold")


def _attacker() -> Case:
    from ldips.envs import get_task
    from ldips.envs.demonstrators import demonstrator

    task = get_task("soccer-attacker")
    text = (ROOT / "sketches" / "attacker_ref.asp").read_text()
    reference = api.policy_for_task(_program(text), task)
    return Case("attacker", lambda: task, lambda seed: demonstrator(task, reference, f"human:seed={seed}"), text,
                "dist(p_r, p_b)",
                notes="the attacker reference played by the human profile (docs/demonstrators.md: reaction delay "
                      "0.15-0.3 s, perception noise 3 cm / 0.1 m/s correlated over 0.3 s, hesitation, about one "
                      "wrong switch per minute)")


CASES: dict[str, Callable[[], Case]] = {"attacker": _attacker, "braking": _braking, "merge": _merge}


@dataclass
class Judged:
    method: str
    balanced: float
    accuracy: float
    changes: int
    found: int
    alarms_per_1000: float
    branches: int | None = None
    atoms: int | None = None
    success: float | None = None
    seconds: float | None = None
    feature_found: bool | None = None
    program: str | None = None
    extra: dict[str, object] = field(default_factory=dict)


def _header(task: Task) -> Checked:
    diags = Diagnostics()
    checked = api.check_source(SourceFile.of(f"<{task.name} header>", task.header_text()), diags)
    assert checked is not None, [d.message for d in diags.items]
    return checked


def _record(task: Task, policy: Any, episodes: int, seed: int, header: Checked) -> Demos:
    rec = api.record_demos(task, policy, episodes, seed)
    diags = Diagnostics()
    demos, _ = api.load_demos(SourceFile.of(f"<{task.name} seed {seed}>", rec.csv), header.header, diags)
    assert demos is not None, [d.message for d in diags.items]
    return demos


def _program(text: str) -> Checked:
    diags = Diagnostics()
    checked = api.check_source(SourceFile.of("<program>", text), diags)
    assert checked is not None, [d.message for d in diags.items]
    return checked


def _size(policy: n.Policy) -> tuple[int, int]:
    atoms = sum(1 for b in policy.branches for e in n.walk(b.cond)
                if isinstance(e, n.Compare) and e.op not in n.EQ_OPS)
    return len(policy.branches), atoms


def _judge(method: str, predicted: np.ndarray, test: Demos) -> Judged:
    s = score(predicted, test)
    c = changes(predicted, test)
    return Judged(method, s.balanced_accuracy, s.accuracy, c.changes, c.found, c.false_alarms_per_1000)


def _success(task: Task, policy: Any, episodes: int) -> float:
    return task.run(policy, episodes, task.standard_seed).rate("success")


def _feature_found(program: n.AspFile, feature: str | None, header: Checked) -> bool | None:
    """Does the program compare a feature whose normal form is the generating feature's
    (up to a constant factor, as the enumerator keys features), or its reciprocal?"""
    if feature is None or program.policy is None:
        return None
    from ldips.lang.types import Vec
    from ldips.synth.l2 import normal

    types = header.header.input_types

    def form(e: n.Expr, atoms: normal.Atoms) -> normal.Form | None:
        from ldips.lang import ops

        match e:
            case n.Name(name=name):
                t = types[name]
                return normal.leaf(atoms, name, "vec" if isinstance(t, Vec) else "num")
            case n.Binary(op=op, left=l, right=r):
                a, b = form(l, atoms), form(r, atoms)
                return None if a is None or b is None else normal.apply(atoms, ops.INFIX[op], (a, b))
            case n.Call(func=f, args=args):
                fs = [form(a, atoms) for a in args]
                return None if any(x is None for x in fs) else normal.apply(atoms, ops.FUNCTIONS[f], tuple(fs))  # type: ignore[arg-type]
            case n.Field(base=b, field=fld):
                fb = form(b, atoms)
                return None if fb is None else normal.apply(atoms, ops.FIELDS[fld], (fb,))
            case n.Neg(operand=o):
                return form(o, atoms)
        return None

    atoms = normal.Atoms()
    want_expr = _expr_of(feature)
    want = form(want_expr, atoms)
    if want is None:
        return None
    for b in program.policy.branches:
        for e in n.walk(b.cond):
            if isinstance(e, n.Compare) and e.op not in n.EQ_OPS:
                for side in (e.left, e.right):
                    f = form(side, atoms)
                    if f is not None and f.key == want.key:
                        return True
                    # its reciprocal decides the same atoms (a constant product: no normal form)
                    if f is not None and f.kind == "num" and form(n.Binary("*", want_expr, side), atoms) is None:
                        return True
    return False


def _expr_of(text: str) -> n.Expr:
    from ldips.lang.parser import parse_text

    f = parse_text(f"actions A, B\nif {text} > 0: A\nelse: B\n")
    assert f.policy is not None
    cond = f.policy.branches[0].cond
    assert isinstance(cond, n.Compare)
    return cond.left


def run_case(case: Case, train_sizes: list[int], test_episodes: int, sim_episodes: int,
             show: bool, synth: dict[str, Any] | None = None) -> list[dict[str, object]]:
    task = case.task()
    header = _header(task)
    demonstrator = case.demonstrator(0)
    rule = _program(case.rule)
    test = _record(task, demonstrator, test_episodes, case.test_seed, header)
    out: list[dict[str, object]] = []
    reference = {
        "demonstrator": _success(task, demonstrator, sim_episodes),
        "rule": _success(task, api.policy_for_task(rule, task), sim_episodes),
    }
    rule_judged = _judge("deterministic rule", api.predict(rule, test), test)
    rule_judged.branches, rule_judged.atoms = _size(rule.file.policy)  # type: ignore[arg-type]
    rule_judged.success = reference["rule"]
    print(f"\n## {case.name}: {case.notes}")
    print(f"demonstrator's own success {reference['demonstrator']:.3f}, its rule made deterministic "
          f"{reference['rule']:.3f} ({sim_episodes} problems of seed {task.standard_seed}); "
          f"unseen: {test_episodes} episodes, {test.n} decisions, {int((test.next != test.start).sum())} changes")
    for k in train_sizes:
        train = _record(task, demonstrator, k, case.train_seed, header)
        rows = [rule_judged]
        diags = Diagnostics()
        t0 = time.perf_counter()
        done = api.synthesize(header, train, diags, sketch_name=f"<{case.name} header>",
                              options=Options(**(synth or {})))
        wall = time.perf_counter() - t0
        assert done is not None, [d.message for d in diags.items]
        program = done.result.program
        assert program.policy is not None
        j = _judge("ldips L3", api.predict(program, test), test)
        j.branches, j.atoms = _size(program.policy)
        j.seconds = wall
        j.success = _success(task, api.policy_for_task(_program(done.text), task), sim_episodes)
        j.feature_found = _feature_found(program, case.feature, header)
        j.program = done.text.split("\n\n", 1)[-1] if "\n\n" in done.text else done.text
        rows.append(j)
        from ldips.baselines.tree import train_tree

        t0 = time.perf_counter()
        tree, report = train_tree(train, header.header)
        tj = _judge("decision tree (CV)", tree(test.start, test.inputs), test)
        tj.seconds = time.perf_counter() - t0
        tj.success = _success(task, tree, sim_episodes)
        tj.extra = {"leaves": getattr(report, "leaves", None)}
        rows.append(tj)
        print(f"\n{case.name}, {k} training episodes ({train.n} decisions, "
              f"{int((train.next != train.start).sum())} changes):")
        print(f"| method | balanced | accuracy | changes found | false alarms /1000 | branches | atoms | success | s | feature |")
        print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---|")
        for r in rows:
            print(f"| {r.method} | {r.balanced:.4f} | {r.accuracy:.4f} | {r.found}/{r.changes} "
                  f"({r.found / max(r.changes, 1):.3f}) | {r.alarms_per_1000:.2f} | {r.branches or '-'} | "
                  f"{r.atoms if r.atoms is not None else '-'} | {r.success:.3f} | "
                  f"{'-' if r.seconds is None else f'{r.seconds:.1f}'} | "
                  f"{'-' if r.feature_found is None else 'yes' if r.feature_found else 'no'} |")
        if show:
            print("\n```\n" + (j.program or "").rstrip() + "\n```")
        out.append({"case": case.name, "train_episodes": k, "train_decisions": train.n,
                    "test_episodes": test_episodes, "test_decisions": test.n, "sim_episodes": sim_episodes,
                    "demonstrator_success": reference["demonstrator"],
                    "rows": [r.__dict__ for r in rows]})
        sys.stdout.flush()
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--train", default="3,10")
    ap.add_argument("--test", type=int, default=20)
    ap.add_argument("--sim", type=int, default=1000)
    ap.add_argument("--json")
    ap.add_argument("--show", action="store_true", help="print the synthesized programs")
    ap.add_argument("--depth", type=int, help="synth --depth (default: synth's own default)")
    args = ap.parse_args()
    results = []
    with api.quiet_numerics():
        for name in args.cases.split(","):
            results += run_case(CASES[name](), [int(k) for k in args.train.split(",")], args.test, args.sim,
                                args.show, {} if args.depth is None else {"depth": args.depth})
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"\npeak RSS {peak:.0f} MB")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(results, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
