"""Learning from unlabeled demonstrations (issue 24): EM against the true labels and the observation model alone.

    .venv/bin/python benchmarks/bench_unlabeled.py [--train 15] [--test 10] [--noise 1.0] [--sim 1000]
                                                   [--iterations 10] [--json OUT.json] [--show]

The braking task (``ldips/envs/braking``) played by its human-like
demonstrator (``brake_spread`` 0.02): each recorded row gets the acceleration
command its demonstrated action produces (Accelerate 2.5 m/s^2, Cruise 0,
Brake ``-decMax``) plus normal noise of ``--noise`` m/s^2, as a joystick
records it; the ``start``/``next`` labels are then removed and kept aside
as the truth. Every method fills the same sketch (the reference's structure
and braking feature, thresholds as holes; ``--sketch feature``: the braking
feature a hole too) with ldips synthesis, from:

* the true labels (the ceiling);
* the observation model alone: each row's most likely action (naive), or a
  sticky HMM's most likely sequence (smoothed: EM's initial labels);
* EM (``ldips.api.learn_unlabeled``), M-step on the Viterbi labels or on the
  posterior argmax.

Columns: the inferred labels' accuracy against the truth on the training
episodes; on ``--test`` unseen episodes (open loop, on the demonstrated start
actions) balanced accuracy, accuracy and the demonstrated changes found within
2 rows (:func:`ldips.data.score.changes`); success in the simulator on
``--sim`` problems of the task's standard seed; wall time. Peak RSS at the end.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import resource
import sys
import time
from typing import Any

import numpy as np

from ldips import api
from ldips.data.demos import Demos
from ldips.data.score import changes, score
from ldips.envs.braking.task import ACCEL_MPS2, ACTIONS, Demonstrator
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.source import SourceFile
from ldips.synth.options import Options
from ldips.unlabeled.em import initial_labels, read_unlabeled

MODEL = """\
observe acc : num m/s^2          # the recorded acceleration command
motor Accelerate: acc ~ normal({accel:g}, {noise:g} m/s^2)
motor Cruise: acc ~ normal(0, {noise:g} m/s^2)
motor Brake: acc ~ normal(-decMax, {noise:g} m/s^2)
"""
#: The policies the methods fill: the reference's structure and features with thresholds
#: as holes, or with the braking feature a hole too (searched at synthesis's default depth).
SKETCHES = {
    "thresholds": """
if start == Brake || (target - pos) * decMax / sq(vel) < ?x: Brake
elif start == Cruise || vel / vMax > ?x: Cruise
else: Accelerate
""",
    "feature": """
if start == Brake || ?e < ?x: Brake
elif start == Cruise || vel / vMax > ?x: Cruise
else: Accelerate
""",
}


def _sketch(task: Any, noise: float, policy: str) -> str:
    return task.header_text() + MODEL.format(accel=ACCEL_MPS2, noise=noise) + SKETCHES[policy]


def _commands(demos: Demos, noise: float, seed: int) -> np.ndarray:
    """The acceleration each row's demonstrated action commands, with joystick noise."""
    mean = np.select([demos.next == 0, demos.next == 1], [ACCEL_MPS2, 0.0], -demos.inputs["decMax"])
    return mean + np.random.default_rng(seed).normal(0.0, noise, demos.n)


def _unlabeled_csv(recorded: str, acc: np.ndarray) -> str:
    """The recording without its labels, with the command column."""
    rows = list(csv.reader(io.StringIO(recorded)))
    drop = {rows[0].index("start"), rows[0].index("next")}
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([c for i, c in enumerate(rows[0]) if i not in drop] + ["acc[m/s^2]"])
    for r, a in zip(rows[1:], acc):
        w.writerow([c for i, c in enumerate(r) if i not in drop] + [repr(float(a))])
    return buf.getvalue()


def _load(text: str, checked: api.Checked, name: str) -> Demos:
    diags = Diagnostics()
    demos, _ = api.load_demos(SourceFile.of(name, text), checked.header, diags)
    assert demos is not None, [d.message for d in diags.items]
    return demos


def _relabel(demos: Demos, labels: np.ndarray) -> Demos:
    start = demos.start.copy()
    assert demos.episode is not None
    first = np.r_[True, demos.episode[1:] != demos.episode[:-1]]
    start[~first] = labels[:-1][~first[1:]]
    start[first] = labels[first]
    from dataclasses import replace

    return replace(demos, start=start, next=labels)


def _judge(method: str, checked_sketch: api.Checked, program: Any, test: Demos, task: Any, sim: int,
           label_acc: float, seconds: float, text: str) -> dict[str, object]:
    predicted = api.predict(program, test)
    s, c = score(predicted, test), changes(predicted, test)
    checked = api.check_source(SourceFile.of("<program>", text), Diagnostics())
    assert checked is not None
    policy = api.policy_for_task(checked, task)
    success = task.run(policy, sim, task.standard_seed).rate("success") if sim else float("nan")
    return {"method": method, "label_accuracy": label_acc, "balanced": s.balanced_accuracy, "accuracy": s.accuracy,
            "changes": c.changes, "found": c.found, "alarms_per_1000": c.false_alarms_per_1000,
            "success": success, "seconds": seconds, "program": text.split("\n\n")[-1].strip()}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--train", type=int, default=15)
    ap.add_argument("--test", type=int, default=10)
    ap.add_argument("--noise", type=float, default=1.0, help="command noise [m/s^2]")
    ap.add_argument("--sim", type=int, default=1000)
    ap.add_argument("--iterations", type=int, default=10)
    ap.add_argument("--sketch", choices=sorted(SKETCHES), default="thresholds")
    ap.add_argument("--json")
    ap.add_argument("--show", action="store_true", help="print the programs and EM's iterations")
    args = ap.parse_args()
    task = api.get_task("braking")
    demonstrator = Demonstrator(brake_spread=0.02, seed=0)
    sketch_text = _sketch(task, args.noise, args.sketch)
    diags = Diagnostics()
    sketch = api.check_source(SourceFile.of("<braking sketch>", sketch_text), diags)
    assert sketch is not None, [d.message for d in diags.items]
    t0 = time.perf_counter()
    rec = api.record_demos(task, demonstrator, args.train, 1)
    train = _load(rec.csv, sketch, "<train>")
    test = _load(api.record_demos(task, demonstrator, args.test, 2).csv, sketch, "<test>")
    unl_csv = SourceFile.of("<train, unlabeled>", _unlabeled_csv(rec.csv, _commands(train, args.noise, 7)))
    truth = train.next
    print(f"braking, {args.train} training episodes ({train.n} decisions, {int((train.next != train.start).sum())} "
          f"changes), {args.test} unseen ({test.n} decisions, {int((test.next != test.start).sum())} changes), "
          f"command noise {args.noise:g} m/s^2, sketch {args.sketch}; recording {time.perf_counter() - t0:.1f} s")
    rows = []
    options = Options()

    def synth(demos: Demos, method: str, label_acc: float) -> None:
        t = time.perf_counter()
        d = Diagnostics()
        done = api.synthesize(sketch, demos, d, sketch_name="<braking sketch>", options=options)
        assert done is not None, [x.message for x in d.items]
        rows.append(_judge(method, sketch, done.result.program, test, task, args.sim, label_acc,
                           time.perf_counter() - t, done.text))

    synth(train, "L3 on the true labels (ceiling)", 1.0)
    d = Diagnostics()
    data = read_unlabeled(sketch, unl_csv, d, "<braking sketch>")
    assert data is not None, [x.message for x in d.items]
    for init in ("argmax", "smoothed"):
        labels = initial_labels(data, init)
        synth(_relabel(train, labels), f"observation model alone ({init}), then L3", float((labels == truth).mean()))
    runs = {}
    for decode in ("viterbi", "posterior"):
        t = time.perf_counter()
        d = Diagnostics()
        got = api.learn_unlabeled(SourceFile.of("<braking sketch>", sketch_text), unl_csv, d, options=options,
                                  iterations=args.iterations, decode=decode)
        assert got is not None, [x.message for x in d.items]
        runs[decode] = got
        done = got.synthesis
        rows.append(_judge(f"EM ({decode} labels)", sketch, done.result.program, test, task, args.sim,
                           float((got.learned.labels == truth).mean()), time.perf_counter() - t, done.text))
        rows[-1]["em"] = got.learned.as_json()
    print("| method | train labels accuracy | unseen balanced | unseen accuracy | changes found | "
          "false alarms /1000 | success | s |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['method']} | {r['label_accuracy']:.4f} | {r['balanced']:.4f} | {r['accuracy']:.4f} | "
              f"{r['found']}/{r['changes']} | {r['alarms_per_1000']:.2f} | {r['success']:.3f} | {r['seconds']:.1f} |")
    ceiling = rows[0]["balanced"]
    for r in rows[3:]:
        gap = float(r["balanced"]) - float(ceiling)  # type: ignore[arg-type]
        print(f"{r['method']}: balanced accuracy {gap:+.4f} from the ceiling's (target: no lower than -0.02)")
    if args.show:
        for r in rows:
            print(f"\n{r['method']}:\n{r['program']}")
        for decode, got in runs.items():
            print(f"\nEM, {decode}:\n{got.learned.summary()}")
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"\npeak RSS {peak:.0f} MB")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(rows, fh, indent=1, default=float)
    return 0


if __name__ == "__main__":
    sys.exit(main())
