"""Rare transitions (issue 10 item 4): are held-out action changes found, without false alarms?

    .venv/bin/python benchmarks/bench_rare.py [--quick]

A robot drives along a line towards obstacles; the demonstrator, who sees
the true state, switches Cruise -> Slow when the time to contact
``gap / v`` drops below 2.5 s, Slow -> Stop when ``gap < 0.6 m`` and
Stop -> Cruise once the obstacle has moved on (``gap > 3 m``). The recorded
inputs are noisy (``--noise``, a fraction of each input's typical size)
and come with distractors (a lateral offset, another robot's speed, a
clock). Each episode is 300 decisions at 10 Hz with a handful of changes
(3 per approach, two or three approaches), so every transition other than
"keep going" is rare: about 2% of the rows.

Programs are synthesized from ``--train`` episodes and judged on as many
fresh episodes, row by row with the demonstrated start action (open loop):
a change of the held-out demonstrations (``start != next``) is *found* when
the program switches the same way (same start, same next) at that row or at
most 3 rows before it; a *false alarm* is any row where the program switches
and no such change follows within 3 rows. Printed per configuration: the
fraction of held-out changes found, false alarms, held-out row accuracy,
synthesis wall and CPU time, and the program's size (branches, atoms).

Configurations: plain weights without cross-validation (the old default),
``--balanced`` without cross-validation, and the default (episode-wise
cross-validation choosing size, weighting and depth).
"""

from __future__ import annotations

import resource
import sys
import time
from dataclasses import fields

import numpy as np

from ldips.lang import nodes as n
from ldips.lang.checker import check
from ldips.data.demos import Demos
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.interp import decide_all
from ldips.lang.parser import parse_text
from ldips.synth.run import Options, synthesize

HEADER = """actions Cruise, Slow, Stop
input gap : num m          # distance to the obstacle ahead
input v : num m/s          # own speed
input lateral : num m      # offset from the lane centre (a distractor)
input v_other : num m/s    # another robot's speed (a distractor)
input clock : num s        # time since the episode began (a distractor)
"""
ACTIONS = ("Cruise", "Slow", "Stop")
DT = 0.1  # [s] between decisions
ROWS = 300  # decisions per episode
WINDOW = 3  # rows: a change found this early still counts


def episode(rng: np.random.Generator, noise: float) -> dict[str, np.ndarray]:
    """One episode: the true state evolves, the demonstrator decides on it, the recording is noisy."""
    gap = rng.uniform(8.0, 15.0)
    v = rng.uniform(1.0, 1.5)
    cruise_v = rng.uniform(1.2, 1.8)
    action = 0  # Cruise
    wait = 0
    lateral, v_other = rng.normal(0, 0.2), rng.uniform(0.5, 2.0)
    cols: dict[str, list] = {k: [] for k in ("start", "next", "gap", "v", "lateral", "v_other", "clock")}
    for i in range(ROWS):
        start = action
        if action == 0 and gap / max(v, 1e-6) < 2.5:
            action = 1
        elif action == 1 and gap < 0.6:
            action = 2
        elif action == 2 and gap > 3.0:
            action = 0
        cols["start"].append(start)
        cols["next"].append(action)
        cols["gap"].append(gap)
        cols["v"].append(v)
        cols["lateral"].append(lateral)
        cols["v_other"].append(v_other)
        cols["clock"].append(i * DT)
        # the skills: accelerate to a cruise speed, creep, stand still
        target = cruise_v if action == 0 else 0.25 if action == 1 else 0.0
        v += np.clip(target - v, -1.0 * DT, 0.6 * DT)
        gap -= v * DT
        if action == 2:
            wait += 1
            if wait > rng.integers(10, 30):  # the obstacle moves on
                gap += rng.uniform(8.0, 15.0)
                wait = 0
        lateral += rng.normal(0, 0.02)
        v_other = max(0.0, v_other + rng.normal(0, 0.05))
    out = {k: np.asarray(v_, dtype=np.float64) for k, v_ in cols.items()}
    # what the robot records: each input with noise of its typical size times `noise`
    for k, scale in (("gap", 5.0), ("v", 1.0), ("lateral", 0.2), ("v_other", 1.0)):
        out[k] = out[k] + rng.normal(0.0, noise * scale, ROWS)
    return out


def demos(episodes: int, seed: int, noise: float) -> Demos:
    rng = np.random.default_rng(seed)
    parts = [episode(rng, noise) for _ in range(episodes)]
    cat = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    inputs = {k: cat[k] for k in ("gap", "v", "lateral", "v_other", "clock")}
    ep = np.repeat(np.arange(episodes), ROWS)
    return Demos("<rare>", ACTIONS, inputs, cat["start"].astype(np.int64), cat["next"].astype(np.int64),
                 ep.astype(np.int64), cat["clock"])


def changes_found(predicted: np.ndarray, d: Demos) -> tuple[int, int, int]:
    """(held-out changes, found within WINDOW rows before or at, false alarms)."""
    change = d.next != d.start
    switch = predicted != d.start
    assert d.episode is not None
    found = 0
    for i in np.flatnonzero(change):
        lo = i
        while lo > 0 and i - lo < WINDOW and d.episode[lo - 1] == d.episode[i] and d.start[lo - 1] == d.start[i]:
            lo -= 1
        if np.any(switch[lo : i + 1] & (predicted[lo : i + 1] == d.next[i])):
            found += 1
    alarms = 0
    for j in np.flatnonzero(switch):
        hi = j
        while hi + 1 < d.n and hi - j < WINDOW and d.episode[hi + 1] == d.episode[j]:
            hi += 1
        ok = change[j : hi + 1] & (d.next[j : hi + 1] == predicted[j]) & (d.start[j : hi + 1] == d.start[j])
        alarms += not ok.any()
    return int(change.sum()), found, alarms


def _atoms(policy: n.Policy) -> int:
    return sum(1 for b in policy.branches for e in n.walk(b.cond) if isinstance(e, n.Compare) and e.op not in ("==", "!="))


def options(**kw: object) -> Options:
    """Options with only the fields this version of ldips has (the benchmark runs on older versions too)."""
    names = {f.name for f in fields(Options)}
    return Options(**{k: v for k, v in kw.items() if k in names})  # type: ignore[arg-type]


def main() -> None:
    quick = "--quick" in sys.argv
    noise = float(sys.argv[sys.argv.index("--noise") + 1]) if "--noise" in sys.argv else 0.02
    train_n = int(sys.argv[sys.argv.index("--train") + 1]) if "--train" in sys.argv else (6 if quick else 10)
    diags = Diagnostics()
    sketch = check(parse_text(HEADER), "<rare>", diags)
    assert sketch is not None, diags.items
    train, test = demos(train_n, 1, noise), demos(train_n, 2, noise)
    print(f"{train_n} training and {train_n} held-out episodes of {ROWS} rows, noise {noise:g}; "
          f"training changes {int((train.next != train.start).sum())}, held-out {int((test.next != test.start).sum())}")
    print(f"{'configuration':<34} {'found':>9} {'alarms':>6} {'acc':>6} {'wall s':>7} {'cpu s':>6} {'branches':>8} {'atoms':>5}")
    configs = [("plain, no cross-validation", options(cv=0, min_accuracy=0.0)),
               ("--balanced, no cross-validation", options(cv=0, balanced=True, min_accuracy=0.0)),
               ("default (cross-validation)", options(min_accuracy=0.0))]
    for name, opt in configs:
        cpu0 = resource.getrusage(resource.RUSAGE_SELF).ru_utime
        t0 = time.perf_counter()
        result = synthesize(sketch, train, opt)
        wall = time.perf_counter() - t0
        cpu = resource.getrusage(resource.RUSAGE_SELF).ru_utime - cpu0
        policy = result.program.policy
        assert policy is not None
        predicted = decide_all(policy, ACTIONS, test.inputs, test.start)
        total, found, alarms = changes_found(predicted, test)
        acc = float((predicted == test.next).mean())
        print(f"{name:<34} {found:>4}/{total:<4} {alarms:>6} {acc:>6.3f} {wall:>7.1f} {cpu:>6.1f} "
              f"{len(policy.branches):>8} {_atoms(policy):>5}", flush=True)
        if "-v" in sys.argv:
            print(result.text.split("\n\n", 1)[-1])
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(f"peak RSS {peak / 1024:.0f} MB")


if __name__ == "__main__":
    main()
