"""Synthesis time on a wide recording (issue 20, item 5): 20 inputs, about 3,000 decisions, 4 actions.

    .venv/bin/python benchmarks/bench_wide.py [--episodes 100] [--workers N] [--keep DIR]

Records the highway merge demonstrator of ``benchmarks/bench_generalize.py``
(the TTC rule that ignores the current action, with perception noise, a
reaction delay and stochastic switching) on ``--episodes`` training episodes
of its training seed, writes the task's header and the CSV, and runs ``ldips
synth HEADER DEMOS`` at default settings in a fresh process, as a user would.
Prints the wall time and the peak RSS of that process (``resource`` of the
child), the program, and how it decides 20 unseen episodes of the test seed
(balanced accuracy, changes found, false alarms per 1,000 decisions) and
1,000 simulator problems, beside the demonstrator's rule made deterministic.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import bench_generalize as bg

from ldips import api


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--workers", type=int, help="ldips synth --workers (default: synth's own)")
    ap.add_argument("--keep", help="write the header, CSV and program here instead of a temporary folder")
    args = ap.parse_args()
    case = bg._merge()
    task = case.task()
    header = bg._header(task)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.keep or tmp)
        out.mkdir(parents=True, exist_ok=True)
        rec = api.record_demos(task, case.demonstrator(0), args.episodes, case.train_seed)
        (out / "wide.csv").write_text(rec.csv)
        (out / "wide.asp").write_text(task.header_text())
        rows = rec.csv.count("\n") - 1
        cmd = [sys.executable, "-m", "ldips.cli", "synth", str(out / "wide.asp"), str(out / "wide.csv"),
               "-o", str(out / "program.asp"), "--quiet", "--force"]
        if args.workers is not None:
            cmd += ["--workers", str(args.workers)]
        t0 = time.perf_counter()
        done = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, "PYTHONHASHSEED": "0"})
        wall = time.perf_counter() - t0
        peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
        if done.returncode != 0:
            print(done.stderr, file=sys.stderr)
            return 1
        text = (out / "program.asp").read_text()
    print(f"merge recording: {args.episodes} episodes, {rows} decisions, 20 inputs, 4 actions")
    print(f"ldips synth: {wall:.1f} s wall, peak RSS {peak:.0f} MB")
    test = bg._record(task, case.demonstrator(0), 20, case.test_seed, header)
    print("| program | balanced | changes found | false alarms /1000 | branches | atoms | success |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for name, source in (("deterministic rule", case.rule), ("ldips L3", text)):
        prog = bg._program(source)
        j = bg._judge(name, api.predict(prog, test), test)
        branches, atoms = bg._size(prog.file.policy)  # type: ignore[arg-type]
        success = bg._success(task, api.policy_for_task(prog, task), 1000)
        print(f"| {name} | {j.balanced:.4f} | {j.found}/{j.changes} | {j.alarms_per_1000:.2f} | {branches} | "
              f"{atoms} | {success:.3f} |")
    print("\n```\n" + text.split("\n\n", 1)[-1].rstrip() + "\n```")
    return 0


if __name__ == "__main__":
    sys.exit(main())
