"""Benchmarks for the foundation (issue 2).

1. Evaluating a 5-branch program on a 100,000-row demonstration table
   (generated with ldips.data.synthetic), best of 5 wall times.
2. `ldips check` start-up: a fresh interpreter running the console entry
   point on a sketch, best of 5; and which heavy modules that path imported.

Usage: python benchmarks/bench_eval.py [--rows N] [--repeat K]
Prints plain lines; asserts nothing (tests/infra/test_startup.py does the asserting).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
KICK = ROOT / "sketches" / "kick.asp"

PROGRAM = """\
actions Goto, Inter, Kick, Wait
input p_r : vec m
input v_r : vec m/s
input p_b : vec m
input v_b : vec m/s

if start == Kick && dist(p_r, p_b) < 0.3: Kick
elif dist(p_r, p_b) < 0.2 && norm(v_r - v_b) < 0.5: Kick
elif norm(v_b) > 1 && dot(v_b, p_r - p_b) > 0: Inter
elif norm(v_b) > 1.5 || abs(cross(v_b, p_r - p_b)) / norm(v_b) > 2: Inter
elif start == Wait && (p_b - p_r).x > -1 && sq(norm(v_r)) < 0.25: Wait
else: Goto
"""

HEAVY = ("z3", "highway_env", "gymnasium", "torch", "matplotlib")


def bench_eval(rows: int, repeat: int) -> None:
    from ldips.api import check_source
    from ldips.lang.diagnostics import Diagnostics
    from ldips.lang.interp import decide_all
    from ldips.lang.source import SourceFile
    from ldips.data.synthetic import demonstrate, kick_states

    diags = Diagnostics()
    checked = check_source(SourceFile("bench.asp", PROGRAM), diags)
    assert checked is not None, [d.message for d in diags]
    policy = checked.file.policy
    demos = demonstrate(checked, rows, seed=0, sampler=kick_states)
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        codes = decide_all(policy, checked.header.actions, demos.inputs, demos.start)
        best = min(best, time.perf_counter() - t0)
    agree = float((codes == demos.next).mean())
    print(f"eval: rows={demos.n} branches={len(policy.branches)} best_of_{repeat}={best * 1000:.1f} ms "
          f"({demos.n / best / 1e6:.1f} M rows/s; agreement with labels {agree:.3f})")


def bench_startup(repeat: int) -> None:
    script = Path(sys.executable).with_name("ldips")
    cmd = [str(script)] if script.exists() else [sys.executable, "-m", "ldips.cli"]
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        proc = subprocess.run([*cmd, "check", str(KICK)], capture_output=True, text=True)
        best = min(best, time.perf_counter() - t0)
        assert proc.returncode == 0, proc.stderr
    print(f"startup: `{' '.join(Path(c).name for c in cmd)} check sketches/kick.asp` best_of_{repeat}={best * 1000:.0f} ms")
    probe = (
        "import sys, json\nfrom ldips import cli\n"
        f"try:\n    cli.main(['check', {str(KICK)!r}], standalone_mode=False)\nexcept SystemExit:\n    pass\n"
        f"print(json.dumps({{m: m in sys.modules for m in {HEAVY!r}}}))"
    )
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    imported = json.loads(proc.stdout.strip().splitlines()[-1])
    print("startup imports: " + ", ".join(f"{m}={'yes' if v else 'no'}" for m, v in imported.items()))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    bench_eval(args.rows, args.repeat)
    bench_startup(args.repeat)


if __name__ == "__main__":
    main()
