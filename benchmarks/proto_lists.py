"""Prototype: L3 as an ordered decision list over all rows, start tests as literals."""
from __future__ import annotations

import itertools
import sys
import time
from dataclasses import replace

import numpy as np

from ldips import api
from ldips.lang import nodes as n
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.pretty import policy as pretty_policy
from ldips.lang.source import SourceFile
from ldips.data.folds import Tally, fold_count, folds, successors
from ldips.data.score import changes, score
from ldips.synth.budget import Budget
from ldips.synth.l2.bank import FeatureBank
from ldips.synth.l3.predicates import Candidates, learn, to_expr
from ldips.synth.options import Options


def with_start_flags(c: Candidates, d, actions) -> Candidates:
    names = tuple(f"start=={a}" for a in actions)
    flags = np.stack([d.start[c.rows] == i for i in range(len(actions))])
    return replace(c, flag_names=c.flag_names + names, flags=np.concatenate([c.flags, flags]) if c.flags.size else flags)


def fix_start(e: n.Expr) -> n.Expr:
    if isinstance(e, n.Name) and e.name.startswith("start=="):
        return n.Compare("==", n.Start(), n.Name(e.name[len("start=="):]))
    return n.map_children(e, fix_start)


def decision_list(c, d, actions, order, opt, budget, fold):
    nxt = d.next[c.rows]
    remaining = np.ones(c.count, dtype=bool)
    held_rem = np.ones(c.count, dtype=bool)
    pred_train = np.full(c.count, order[-1])
    pred_held = np.full(c.count, order[-1])
    branches = []
    for b in order[:-1]:
        y = nxt == b
        if not (y & remaining).any():
            continue
        learned = learn(c, remaining, y, opt, budget, fold)
        truth = learned.solved.truth & remaining
        held = (learned.held_out if learned.held_out is not None else learned.solved.truth) & held_rem
        expr, _ = to_expr(c, learned.solved)
        expr = fix_start(expr)
        if expr == n.BoolLit(False):
            continue
        branches.append(n.Branch(expr, actions[b]))
        from ldips.lang.pretty import expr as pe
        print("   ", actions[b], pe(expr), "train pos", int((y&remaining).sum()), "held true", int(held.sum()), "truth", int(truth.sum()), "cfg", learned.config)
        pred_train[truth] = b
        pred_held[held] = b
        remaining &= ~learned.solved.truth
        held_rem &= ~held
    if not branches:
        branches = [n.Branch(n.BoolLit(True), actions[order[-1]])]
    return n.Policy(tuple(branches), actions[order[-1]]), pred_train, pred_held


def switch_f1(pred, c, d):
    nxt = d.next[c.rows]
    start = d.start[c.rows]
    scores = []
    for s, b in sorted(set(zip(start[start != nxt].tolist(), nxt[start != nxt].tolist()))):
        mode = start == s
        t = Tally.near(pred == b, nxt == b, mode, c.after)
        scores.append(t.f1)
    return float(np.mean(scores)) if scores else 1.0


def main():
    import benchmarks.bench_generalize as bg
    case = bg.CASES[sys.argv[1]]()
    k = int(sys.argv[2]) if len(sys.argv) > 2 else 10
    depth = int(sys.argv[3]) if len(sys.argv) > 3 else 3
    task = case.task()
    header = bg._header(task)
    train = bg._record(task, case.demonstrator(0), k, case.train_seed, header)
    test = bg._record(task, case.demonstrator(0), 20, case.test_seed, header)
    actions = header.header.actions
    opt = Options(min_accuracy=0.0, depth=depth)
    budget = Budget.start(6000)
    t0 = time.perf_counter()
    bank = FeatureBank(header.header, train.inputs, depth, seed=0)
    kf = fold_count(train, None)
    fold_all = folds(train, kf, 0)
    rows = np.ones(train.n, dtype=bool)
    goals = [(train.next == a, np.ones(train.n)) for a in range(len(actions))]
    c = Candidates.build(bank, train, header.header, rows, goals)
    c = with_start_flags(c, train, actions)
    print(f"candidates {len(c.exprs)} built in {time.perf_counter() - t0:.1f} s")
    results = []
    for order in [tuple(int(x) for x in o.split(',')) for o in sys.argv[4].split(';')] if len(sys.argv) > 4 else itertools.permutations(range(len(actions))):
        t1 = time.perf_counter()
        policy, ptrain, pheld = decision_list(c, train, actions, order, opt, budget, fold_all[c.rows])
        f1 = switch_f1(pheld, c, train)
        tr = (ptrain == train.next).mean()
        results.append((f1, tr, order, policy, time.perf_counter() - t1))
        print(f"order {[actions[i] for i in order]}: cv switch-F1 {f1:.3f} train acc {tr:.4f} ({time.perf_counter() - t1:.1f} s)")
    best = max(results, key=lambda r: (round(r[0], 6), r[1]))
    policy = best[3]
    print(pretty_policy(policy))
    prog = n.AspFile(header.file.decls, policy)
    pred = api.predict(prog, test)
    s = score(pred, test)
    ch = changes(pred, test)
    text = api.asp_file_text(prog) if hasattr(api, "asp_file_text") else None
    from ldips.lang.pretty import asp_file
    checked = bg._program(asp_file(prog))
    succ = bg._success(task, api.policy_for_task(checked, task), 1000)
    print(f"unseen: balanced {s.balanced_accuracy:.4f} acc {s.accuracy:.4f} found {ch.found}/{ch.changes} "
          f"alarms/1000 {ch.false_alarms_per_1000:.2f} success {succ:.3f}")


if __name__ == "__main__" and sys.argv[1] != "pooled":
    with api.quiet_numerics():
        main()


def pooled(c, d, actions, opt, budget, fold, order=None):
    """S2: per target action a condition pooled over the starts it is switched to from."""
    from ldips.lang.pretty import expr as pe
    nxt = d.next[c.rows]
    start = d.start[c.rows]
    k = len(actions)
    targets = [b for b in range(k) if ((start != b) & (nxt == b)).any()]
    # quick order: rarest switch first
    if order is None:
        order = sorted(targets, key=lambda b: int(((start != b) & (nxt == b)).sum()))
    claimed = np.zeros(c.count, dtype=bool)
    held_claimed = np.zeros(c.count, dtype=bool)
    pred_train = start.copy()
    pred_held = start.copy()
    branches = []
    for b in order:
        rows = (start != b) & ~claimed
        y = nxt == b
        learned = learn(c, rows, y, opt, budget, fold)
        truth = learned.solved.truth & rows
        held = (learned.held_out if learned.held_out is not None else learned.solved.truth) & (start != b) & ~held_claimed
        expr, _ = to_expr(c, learned.solved)
        expr = fix_start(expr)
        print("   ->", actions[b], pe(expr), "pos", int((y & rows).sum()), "cfg", learned.config)
        if expr == n.BoolLit(False):
            continue
        guard = n.Compare("!=", n.Start(), n.Name(actions[b]))
        branches.append(n.Branch(n.Logic("&&", guard, expr), actions[b]))
        pred_train[truth] = b
        pred_held[held] = b
        claimed |= truth
        held_claimed |= held
    stays = np.bincount(nxt[start == nxt], minlength=k)
    default = int(np.argmax(np.bincount(start, minlength=k)))
    for a in range(k):
        if a != default and (start == a).any():
            branches.append(n.Branch(n.Compare("==", n.Start(), n.Name(actions[a])), actions[a]))
    return n.Policy(tuple(branches), actions[default]), pred_train, pred_held


def main2():
    import benchmarks.bench_generalize as bg
    k = int(sys.argv[3])
    depth = int(sys.argv[4])
    if sys.argv[2].startswith("file:"):
        from ldips.envs import get_task
        env, csv = sys.argv[2][5:].split(",")
        task = get_task(env)
        header = bg._header(task)
        diags = Diagnostics()
        train, _ = api.load_demos(api.read_source(csv), header.header, diags)
        ref = {"soccer-attacker": "sketches/attacker_ref.asp", "soccer-deflector": "sketches/deflector_ref.asp", "highway": "sketches/passer_ref.asp"}[env]
        case = bg.Case(env, lambda: task, lambda seed: api.policy_for_task(bg._program(open(ref).read()), task), open(ref).read())
        test = bg._record(task, case.demonstrator(0), 20, 2, header)
    else:
        case = bg.CASES[sys.argv[2]]()
        task = case.task()
        header = bg._header(task)
        train = bg._record(task, case.demonstrator(0), k, case.train_seed, header)
        test = bg._record(task, case.demonstrator(0), 20, case.test_seed, header)
    actions = header.header.actions
    opt = Options(min_accuracy=0.0, depth=depth)
    budget = Budget.start(6000)
    bank = FeatureBank(header.header, train.inputs, depth, seed=0)
    fold_all = folds(train, fold_count(train, None), 0)
    goals = [(train.next == a, (train.start != a).astype(float)) for a in range(len(actions))
             if ((train.start != a) & (train.next == a)).any()]
    c = Candidates.build(bank, train, header.header, np.ones(train.n, dtype=bool), goals)
    c = with_start_flags(c, train, actions)
    print("candidates", len(c.exprs), "R in?", any("sq(vel)" in __import__("ldips.lang.pretty", fromlist=["expr"]).expr(e) and "target" in __import__("ldips.lang.pretty", fromlist=["expr"]).expr(e) for e in c.exprs))
    t1 = time.perf_counter()
    policy, ptrain, pheld = pooled(c, train, actions, opt, budget, fold_all[c.rows])
    print(pretty_policy(policy), f"({time.perf_counter() - t1:.1f} s)")
    print("cv switch-F1", switch_f1(pheld, c, train), "train acc", (ptrain == train.next).mean())
    prog = n.AspFile(header.file.decls, policy)
    pred = api.predict(prog, test)
    s = score(pred, test)
    ch = changes(pred, test)
    from ldips.lang.pretty import asp_file
    checked = bg._program(asp_file(prog))
    succ = bg._success(task, api.policy_for_task(checked, task), int(sys.argv[5]) if len(sys.argv) > 5 else 1000)
    print(f"unseen: balanced {s.balanced_accuracy:.4f} acc {s.accuracy:.4f} found {ch.found}/{ch.changes} "
          f"alarms/1000 {ch.false_alarms_per_1000:.2f} success {succ:.3f}")


if __name__ == "__main__" and sys.argv[1] == "pooled":
    with api.quiet_numerics():
        main2()
