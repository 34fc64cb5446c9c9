"""Benchmark of ``ldips repair`` as a user runs it (issue 22, item 12): whole-process wall
time and peak RSS (``/usr/bin/time -f "%e %M"``) of a fresh ``python -m ldips.cli repair``.

Cases: the 240-row golden case (6 thresholds), the bundled real-physics
corrections of both soccer references (``demos/*_real.csv``: 2,505 and 2,704
rows), and the deflector's with one movable threshold (``--only``: the scan, no
Z3). Best and median of ``--repeat`` runs; the first run of each case is a
warm-up (not counted), so byte-compiled modules are cached as after an install.

Usage: python benchmarks/bench_repair.py [--repeat K] [--python PATH] [--only NAME]
Prints one line per case; asserts nothing.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = ROOT / "tests" / "golden" / "repair"

CASES = {
    "golden-comments": [str(GOLDEN / "comments.asp"), str(GOLDEN / "comments.csv")],
    "deflector-real": [str(ROOT / "sketches" / "deflector_ref.asp"), str(ROOT / "demos" / "deflector_real.csv")],
    "deflector-real-one": [str(ROOT / "sketches" / "deflector_ref.asp"), str(ROOT / "demos" / "deflector_real.csv"),
                           "--only", "12:39"],
    "attacker-real": [str(ROOT / "sketches" / "attacker_ref.asp"), str(ROOT / "demos" / "attacker_real.csv")],
}


def once(python: str, args: list[str], out: Path) -> tuple[float, int]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    cmd = ["/usr/bin/time", "-f", "%e %M", python, "-m", "ldips.cli", "repair", *args, "-o", str(out), "--force"]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=tempfile.gettempdir())
    last = proc.stderr.strip().splitlines()[-1].split()
    return float(last[0]), int(last[1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--python", default=sys.executable)
    ap.add_argument("--only", action="append")
    opts = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for name, args in CASES.items():
            if opts.only and name not in opts.only:
                continue
            out = Path(tmp) / f"{name}.asp"
            once(opts.python, args, out)  # warm-up: byte-compiled modules cached
            runs = [once(opts.python, args, out) for _ in range(opts.repeat)]
            walls = [w for w, _ in runs]
            print(f"{name}: wall best {min(walls):.2f} s, median {statistics.median(walls):.2f} s; "
                  f"peak RSS {max(m for _, m in runs) / 1024:.0f} MB ({opts.repeat} runs)")


if __name__ == "__main__":
    main()
