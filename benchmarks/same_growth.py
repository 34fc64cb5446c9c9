"""Behaviour check for the feature bank's guided growth: the same answers, byte for byte.

The bundled syntheses enumerate their depths whole (the memory budget holds
them), so ``same_programs.py`` never grows a depth per goal. This builds a
bank with a small budget on six bundled sketches and demonstrations (depth 3
grown, and depth 4 for kick_header; with and without the W502 stop), asks it
for the best atoms of 12 seeded random goals each, and records the answers
(feature, direction, score, interval, id), the counts per depth and the
warnings.

    python benchmarks/same_growth.py --write before.json     # on the old code
    python benchmarks/same_growth.py --compare before.json   # on the new: exit 1 on any difference
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # this checkout's ldips, not whichever one is installed
#: (sketch, demonstrations, memory budget [bytes], depth)
CASES = [
    ("sketches/kick.asp", "demos/kick.csv", 2_000_000, 4),
    ("sketches/attacker.asp", "demos/attacker.csv", 3_000_000, 3),
    ("sketches/passer.asp", "demos/passer.csv", 8_000_000, 3),
    ("sketches/deflector.asp", "demos/deflector.csv", 1_000_000, 3),
    ("sketches/kick_header.asp", "demos/kick.csv", 30_000_000, 4),
    ("sketches/deflector_sketch.asp", "demos/deflector.csv", 4_000_000, 3),
]


def probe() -> dict[str, object]:
    from ldips import api
    from ldips.lang.diagnostics import Diagnostics
    from ldips.synth.l2.bank import FeatureBank, Goal

    out: dict[str, object] = {}
    for sketch, csv, memory, depth in CASES:
        diags = Diagnostics()
        checked = api.load_asp(ROOT / sketch, diags)
        assert checked is not None, [d.message for d in diags.errors]
        demos, header = api.load_demos_for(checked.header, ROOT / csv, diags)
        assert demos is not None, [d.message for d in diags.errors]
        bank = FeatureBank(header or checked.header, demos.inputs, depth, memory_bytes=memory)
        rng = np.random.default_rng(7)
        answers = []
        for _ in range(12):
            rows = np.flatnonzero(rng.random(demos.n) < rng.uniform(0.2, 0.9))
            want = demos.next[rows] == rng.integers(0, len(demos.actions))
            weight = np.where(want, rng.uniform(0.5, 3.0), 1.0)
            got = bank.best_atoms(Goal(rows.astype(np.int64), want, weight.astype(np.float64)), 8)
            answers.append([[a.feature.text, a.upper, round(a.score, 9), a.lo, a.hi, a.feature_id] for a in got])
        s = bank.stats
        out[sketch] = {"answers": answers, "built": {str(k): v for k, v in s.built.items()},
                       "kept": {str(k): v for k, v in s.kept.items()}, "growths": s.growths,
                       "exhaustive_depth": s.exhaustive_depth, "features": len(bank),
                       "warnings": [[code, {k: str(v) for k, v in fields.items()}] for code, fields in bank.warnings]}
        print(f"{sketch:32s} depth {bank.exhaustive_depth} enumerated, {s.growths} growths, {len(bank)} features, "
              f"warnings {[c for c, _ in bank.warnings]}", flush=True)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    group = ap.add_mutually_exclusive_group(required=True)
    group.add_argument("--write", metavar="FILE")
    group.add_argument("--compare", metavar="FILE")
    args = ap.parse_args()
    got = probe()
    if args.write:
        Path(args.write).write_text(json.dumps(got, indent=1, sort_keys=True) + "\n", encoding="utf-8")
        return 0
    want = json.loads(Path(args.compare).read_text(encoding="utf-8"))
    got = json.loads(json.dumps(got))  # the record's own types (tuples as lists)
    bad = [k for k in got if want.get(k) != got[k]]
    for k in bad:
        print(f"DIFFERENT: {k}")
    print(f"{len(got) - len(bad)} of {len(got)} cases identical")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
