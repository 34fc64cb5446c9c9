"""The paper's pruning ablation: features enumerated at depth 3 with and
without dimension and signature pruning, and what each program does on
fresh rows.

    .venv/bin/python benchmarks/ablation.py

For each task header (the Figure-1 kick state; the soccer attacker's
recorded demonstrations) the L2 sketch is synthesized with the four
combinations of ``dim_pruning`` and ``sig_pruning``; printed are the
features enumerated, the synthesis time and the accuracy on held-out rows.
"""

from __future__ import annotations

import time
from pathlib import Path

from ldips import api
from ldips.data.demos import split_holdout
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.source import SourceFile
from ldips.synth.run import Options, synthesize
from ldips.data.synthetic import demonstrate, kick_states

ROOT = Path(__file__).resolve().parent.parent


def rows_for(name: str):
    diags = Diagnostics()
    if name == "kick (Figure 1)":
        sketch = api.load_asp(ROOT / "sketches" / "kick.asp", diags)
        truth = api.load_program(ROOT / "sketches" / "kick_program.asp", diags)
        return sketch, demonstrate(truth, 400, 11, sampler=kick_states), demonstrate(truth, 3000, 12, sampler=kick_states)
    sketch = api.load_asp(ROOT / "sketches" / "attacker.asp", diags)
    demos, _ = api.load_demos_for(sketch.header, ROOT / "demos" / "attacker.csv", diags)
    train, test = split_holdout(demos, episodes=3, seed=0)
    return sketch, train, test


def main() -> None:
    print(f"{'task':<20} {'dim':>5} {'sig':>5} {'features':>9} {'seconds':>8} {'test acc':>8}")
    for name in ("kick (Figure 1)", "soccer attacker"):
        sketch, train, test = rows_for(name)
        for dim in (True, False):
            for sig in (True, False):
                t0 = time.perf_counter()
                r = synthesize(sketch, train, Options(depth=3, dim_pruning=dim, sig_pruning=sig))
                dt = time.perf_counter() - t0
                program = api.check_source(SourceFile("<synthesized>", r.text), Diagnostics())
                acc = api.evaluate(program, test)[1].accuracy
                print(f"{name:<20} {str(dim):>5} {str(sig):>5} {r.features.total_enumerated:>9} {dt:>8.2f} {acc:>8.3f}", flush=True)


if __name__ == "__main__":
    main()
