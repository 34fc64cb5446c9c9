"""pips import benchmarks (issue 6): reading speed, and synthesis on pips-format data.

    .venv/bin/python benchmarks/bench_pips.py

1. Import time of a ~500 kB examples file (pretty-printed, as pips writes
   them, and one element per line), best of 5, next to a bare
   ``json.loads`` of the same text.
2. A realistic data set in this format: 10 episodes x 100 decisions of the
   stop/go corridor task of demos/pips/generate.py (seeds 100-109; 2-3
   transitions of each kind per episode, measurement noise), imported with
   the bundled library; synthesized from the header alone on 8 episodes
   (``Options(balanced=True, min_accuracy=0.9)``) and scored on the 2
   held-out episodes; the ground truth's own score is printed alongside.
"""

from __future__ import annotations

import importlib.util
import json
import time
from collections import Counter
from pathlib import Path

import numpy as np

from ldips import api
from ldips.data.demos import load_demos
from ldips.lang.diagnostics import Diagnostics
from ldips.data.importers.pips import import_pips
from ldips.lang.source import SourceFile
from ldips.synth.run import Options, synthesize

ROOT = Path(__file__).resolve().parent.parent
PIPS = ROOT / "demos" / "pips"

_spec = importlib.util.spec_from_file_location("pips_generate", PIPS / "generate.py")
gen = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(gen)


def best_of(k: int, fn) -> float:  # noqa: ANN001
    times = []
    for _ in range(k):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def bench_import() -> None:
    print("== import speed")
    for layout, dump in (("pretty (indent 2)", lambda e: json.dumps(e, indent=2)), ("one element per line", gen.examples_text)):
        rows = 100
        while True:  # grow until the text is about 500 kB
            elements = gen.simulate(7, rows)
            text = dump(elements)
            if len(text) >= 500_000:
                break
            rows = int(rows * 500_000 / len(text)) + 10
        src = SourceFile("big.json", text)

        def run() -> None:
            diags = Diagnostics()
            assert import_pips([src], None, diags) is not None, [d.message for d in diags]

        t_import = best_of(5, run)
        t_json = best_of(5, lambda: json.loads(text))
        print(f"  {layout}: {len(text) / 1000:.0f} kB, {rows} elements: import_pips {t_import * 1000:.0f} ms "
              f"(json.loads alone {t_json * 1000:.0f} ms)")


def bench_synthesis(episodes: int = 10, rows: int = 100, train_episodes: int = 8) -> None:
    print(f"== synthesis: {episodes} episodes x {rows} decisions, train on {train_episodes}, test on the rest")
    sources = [SourceFile(f"ep{i}.json", gen.examples_text(gen.simulate(100 + i, rows))) for i in range(episodes)]
    library = SourceFile("library.json", json.dumps(gen.library()))
    diags = Diagnostics()
    t0 = time.perf_counter()
    imp = import_pips(sources, library, diags)
    t_import = time.perf_counter() - t0
    assert imp is not None, [d.message for d in diags.errors]
    sketch = api.check_source(SourceFile("stopgo.asp", imp.header_text), diags)
    demos, _ = load_demos(SourceFile("stopgo.csv", imp.csv_text()), sketch.header, diags)
    assert demos is not None, [d.message for d in diags.errors]
    acts = demos.actions
    per_ep = [Counter((acts[a], acts[b]) for a, b in zip(demos.start[demos.episode == e], demos.next[demos.episode == e]) if a != b)
              for e in range(episodes)]
    kinds = sorted({k for c in per_ep for k in c})
    print(f"  imported {imp.rows} rows in {t_import * 1000:.0f} ms; changes of action per episode (min-max): "
          + ", ".join(f"{a}->{b} {min(c[(a, b)] for c in per_ep)}-{max(c[(a, b)] for c in per_ep)}" for a, b in kinds))
    print(f"  rows that change action: {int((demos.start != demos.next).sum())} of {demos.n}")
    train = demos.subset(demos.episode < train_episodes)
    test = demos.subset(demos.episode >= train_episodes)
    truth = api.load_program(PIPS / "stopgo_truth.asp", diags)
    for balanced in (True, False):
        t0 = time.perf_counter()
        result = synthesize(sketch, train, Options(balanced=balanced, min_accuracy=0.9))
        t_synth = time.perf_counter() - t0
        program = api.check_source(SourceFile("<synth>", result.text), diags)
        _, held = api.evaluate(program, test)
        print(f"  balanced={balanced}: synthesis {t_synth:.2f} s; training accuracy {result.training.accuracy:.4f} "
              f"(balanced {result.training.balanced_accuracy:.4f}); held-out accuracy {held.accuracy:.4f} "
              f"(balanced {held.balanced_accuracy:.4f}, {held.rows} rows)")
        for t in held.transitions:
            if t.start != t.next:
                print(f"      held-out {t.start} -> {t.next}: {t.correct}/{t.n}")
        if balanced:
            policy = result.text.split("\n\n", 1)[-1].strip().replace("\n", "\n      ")
            print(f"    program:\n      {policy}")
    _, truth_held = api.evaluate(truth, test)
    print(f"  ground truth on the held-out rows: accuracy {truth_held.accuracy:.4f} "
          f"(balanced {truth_held.balanced_accuracy:.4f}) — the ceiling set by measurement noise")


def main() -> None:
    np.seterr(all="ignore")
    bench_import()
    bench_synthesis()


if __name__ == "__main__":
    main()
