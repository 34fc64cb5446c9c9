"""Behaviour check for refactorings: every bundled synthesis and repair, byte for byte.

Runs ``ldips synth`` on every bundled sketch and header with its
demonstrations (the attacker and deflector headers are their sketches'
headers alone), and ``ldips repair`` of every reference on its real-world
corrections, each in a fresh process as a user runs them. Records per case
the exit status, the program printed (stdout), the ``--report`` JSON with
its timings removed (they are the only part that may differ) and the
summary on stderr with its times removed (progress is off: ``--quiet``).
A record without summaries (made before they were recorded) is compared
on the rest.

    python benchmarks/same_programs.py --write before.json     # on the old code
    python benchmarks/same_programs.py --compare before.json   # on the new: exit 1 on any difference
    python benchmarks/same_programs.py --compare before.json --save after.json   # keep the new record to diff

The reports name the sketch and the demonstrations by absolute path, so a
record made in one checkout compares with a run in another only with
``--root-as`` the first checkout's folder (``--root-as /work/main``).
Repair's Z3 calls have a timeout (30 s): on a loaded machine one can time
out and leave a threshold unmoved; ``--solver-timeout MS`` gives repair
more (when Z3 finishes, the repair is the same).

A refactoring that claims "behaviour unchanged" runs both and says so.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: name: (command, sketch or program, demonstrations)
SYNTH = {
    "kick": ("sketches/kick.asp", "demos/kick.csv"),
    "kick_header": ("sketches/kick_header.asp", "demos/kick.csv"),
    "attacker": ("sketches/attacker.asp", "demos/attacker.csv"),
    "attacker_sketch": ("sketches/attacker_sketch.asp", "demos/attacker.csv"),
    "attacker_header": ("header:sketches/attacker.asp", "demos/attacker.csv"),
    "deflector": ("sketches/deflector.asp", "demos/deflector.csv"),
    "deflector_sketch": ("sketches/deflector_sketch.asp", "demos/deflector.csv"),
    "deflector_header": ("header:sketches/deflector.asp", "demos/deflector.csv"),
    "passer_sketch": ("sketches/passer_sketch.asp", "demos/passer.csv"),
    "passer_header": ("sketches/passer.asp", "demos/passer.csv"),
}
REPAIR = {
    "repair_attacker": ("sketches/attacker_ref.asp", "demos/attacker_real.csv"),
    "repair_deflector": ("sketches/deflector_ref.asp", "demos/deflector_real.csv"),
    "repair_attacker_hand": ("sketches/attacker_ref.asp", "demos/attacker_real_hand.csv"),
    "repair_deflector_hand": ("sketches/deflector_ref.asp", "demos/deflector_real_hand.csv"),
}
#: report keys that hold timings (removed before comparing)
TIMING_KEYS = {"seconds", "seconds_total", "seconds_breakdown", "wall_seconds", "elapsed_s", "time_s"}
#: times in the summary on stderr ("synthesized in 1.23 s", "L1 0.50 s")
TIMES = re.compile(r"\d+(\.\d+)? s\b")


def _header_only(path: Path, tmp: Path) -> Path:
    """The file's header: every line before the first ``if``."""
    lines = path.read_text(encoding="utf-8").split("\n")
    cut = next(i for i, ln in enumerate(lines) if ln.startswith("if "))
    out = tmp / f"{path.stem}_header.asp"
    out.write_text("\n".join(lines[:cut]).rstrip("\n") + "\n", encoding="utf-8")
    return out


def _strip(obj: object) -> object:
    if isinstance(obj, dict):
        return {k: _strip(v) for k, v in obj.items() if k not in TIMING_KEYS}
    if isinstance(obj, list):
        return [_strip(v) for v in obj]
    return obj


def run_case(command: str, asp: str, csv: str, tmp: Path, root_as: str | None = None,
             solver_timeout_ms: int | None = None) -> dict[str, object]:
    ldips = [sys.executable, "-m", "ldips.cli"]
    asp_path = _header_only(ROOT / asp.split(":", 1)[1], tmp) if asp.startswith("header:") else ROOT / asp
    report = tmp / "report.json"
    report.unlink(missing_ok=True)
    args = [*ldips, command, str(asp_path), str(ROOT / csv), "--report", str(report)] + \
        (["--quiet"] if command == "synth" else []) + \
        (["--solver-timeout", str(solver_timeout_ms)] if command == "repair" and solver_timeout_ms else [])
    proc = subprocess.run(args, capture_output=True, text=True, cwd=ROOT, timeout=1800)
    rep = _strip(json.loads(report.read_text())) if report.exists() else None
    stdout = proc.stdout.replace(str(tmp), "<tmp>")
    rep_text = json.dumps(rep, sort_keys=True).replace(str(tmp), "<tmp>")
    summary = TIMES.sub("<t> s", proc.stderr.replace(str(tmp), "<tmp>"))
    if root_as is not None:
        stdout, rep_text = stdout.replace(str(ROOT), root_as), rep_text.replace(str(ROOT), root_as)
        summary = summary.replace(str(ROOT), root_as)
    return {
        "exit": proc.returncode,
        "program": stdout,
        "program_sha256": hashlib.sha256(stdout.encode()).hexdigest(),
        "report_sha256": hashlib.sha256(rep_text.encode()).hexdigest(),
        "summary": summary,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    group = ap.add_mutually_exclusive_group(required=True)
    group.add_argument("--write", metavar="FILE")
    group.add_argument("--compare", metavar="FILE")
    ap.add_argument("--only", nargs="*", help="case names (default: all)")
    ap.add_argument("--save", metavar="FILE", help="with --compare: also write this run's record (to diff what differs)")
    ap.add_argument("--solver-timeout", type=int, metavar="MS", help="repair's Z3 timeout (default: repair's own)")
    ap.add_argument("--root-as", metavar="DIR",
                    help="write this checkout's folder as DIR in the reports (to compare with a record made in DIR)")
    args = ap.parse_args()
    cases = {**{k: ("synth", *v) for k, v in SYNTH.items()}, **{k: ("repair", *v) for k, v in REPAIR.items()}}
    if args.only:
        cases = {k: v for k, v in cases.items() if k in args.only}
    got: dict[str, dict[str, object]] = {}
    with tempfile.TemporaryDirectory() as t:
        for name, (command, asp, csv) in cases.items():
            got[name] = run_case(command, asp, csv, Path(t), args.root_as, args.solver_timeout)
            print(f"{name:24s} exit {got[name]['exit']}  program {str(got[name]['program_sha256'])[:12]}  "
                  f"report {str(got[name]['report_sha256'])[:12]}", flush=True)
    if args.write:
        Path(args.write).write_text(json.dumps(got, indent=1, sort_keys=True) + "\n", encoding="utf-8")
        return 0
    if args.save:
        Path(args.save).write_text(json.dumps(got, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    want = json.loads(Path(args.compare).read_text(encoding="utf-8"))

    def differing(k: str) -> list[str]:
        mine, theirs = got[k], want.get(k)
        if theirs is None:
            return ["case"]
        return [f for f in mine if (f in theirs or f != "summary") and theirs.get(f) != mine[f]]

    bad = [k for k in got if differing(k)]
    for k in bad:
        print(f"DIFFERENT: {k} ({', '.join(differing(k))})")
    print(f"{len(got) - len(bad)} of {len(got)} cases identical")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
