"""Synthesis that scales in rows (issue 10): the Figure-1 kick sketch (L1 + L2)
on 300,000 generated rows, wall time and peak memory against the file size.

    .venv/bin/python benchmarks/bench_rows.py [--rows 300000] [--limit-gb 8] [--pythonpath DIR]

The rows are labelled by ``sketches/kick_program.asp`` from the kick
scenario of :mod:`ldips.data.synthetic` (seed 1) and written once to
``/tmp/ldips_bench_rows/kick_ROWS.csv``; ``ldips synth sketches/kick.asp``
then runs on them in a fresh subprocess (under ``prlimit --as``), timed,
with the child's peak RSS. The program is scored with ``ldips eval`` on
20,000 fresh generated rows (seed 2). Target: < 60 s and < 1.5 GB.
``--pythonpath`` runs another checkout's ``ldips`` (e.g. main's).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

from bench_scale import NEUTRAL, child_env, run, which_ldips

from ldips import api
from ldips.data.demos import to_csv
from ldips.lang.diagnostics import Diagnostics
from ldips.data.synthetic import demonstrate, kick_states

ROOT = Path(__file__).resolve().parent.parent


def write(path: Path, rows: int, seed: int) -> None:
    if path.exists():
        return
    truth = api.load_program(ROOT / "sketches" / "kick_program.asp", Diagnostics())
    d = demonstrate(truth, rows, seed, sampler=kick_states)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(to_csv(truth.header, d.start, d.next, d.inputs), encoding="utf-8")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rows", type=int, default=300_000)
    ap.add_argument("--limit-gb", type=float, default=8.0)
    ap.add_argument("--pythonpath", default=None)
    ap.add_argument("--timeout", type=float, default=900.0)
    ap.add_argument("--out", type=Path, default=Path("/tmp/ldips_bench_rows"))
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        s = json.loads(args.child)
        status, wall, peak, tail = run(s["argv"], s["limit"], s["path"], s["timeout"])
        print(json.dumps({"status": status, "seconds": round(wall, 2), "peak_gb": round(peak, 3), "stderr": tail}))
        return
    train = args.out / f"kick_{args.rows}.csv"
    fresh = args.out / "kick_fresh_20000.csv"
    write(train, args.rows, 1)
    write(fresh, 20_000, 2)
    program = args.out / f"kick_{args.rows}_out{'_alt' if args.pythonpath else ''}.asp"
    program.unlink(missing_ok=True)
    argv = ["synth", str(ROOT / "sketches" / "kick.asp"), str(train), "-o", str(program), "--force"]
    spec = json.dumps({"argv": argv, "limit": args.limit_gb, "path": args.pythonpath, "timeout": args.timeout})
    res = json.loads(subprocess.run([sys.executable, os.path.abspath(__file__), "--child", spec], capture_output=True,
                                    text=True, check=True, cwd=NEUTRAL).stdout)
    size_mb = train.stat().st_size / 1e6
    acc = None
    if program.exists():
        out = subprocess.run([sys.executable, "-m", "ldips", "eval", str(program), str(fresh), "--format", "json"],
                             capture_output=True, text=True, env=child_env(args.pythonpath), cwd=NEUTRAL)
        try:
            acc = json.loads(out.stdout)["accuracy"]
        except (ValueError, KeyError):
            acc = None
    print(f"ldips from {which_ldips(args.pythonpath)}")
    print(f"rows {args.rows}  file {size_mb:.1f} MB  status {res['status']}  {res['seconds']:.1f} s  "
          f"peak {res['peak_gb']:.3f} GB ({res['peak_gb'] * 1e3 / size_mb:.1f}x the file)  "
          f"fresh accuracy {'-' if acc is None else f'{acc:.4f}'}")
    if res["status"] != 0:
        print("   ", res["stderr"])
    if program.exists():
        print("   ", program.read_text(encoding="utf-8").split("\n\n")[-1].strip().replace("\n", "\n    "))


if __name__ == "__main__":
    main()
