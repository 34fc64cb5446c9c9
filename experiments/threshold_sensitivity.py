"""How much each threshold of a program matters: every one moved by -50% and +50%, the rest kept.

    nice -n 10 .venv/bin/python experiments/threshold_sensitivity.py soccer-attacker sketches/attacker_ref.asp \
        [--episodes N] [--physics P] [--workers 2] [--out FILE.json]

Plays the program and each of its 2 x (thresholds) variants on the first N problems of the
task's standard test set (default: all of it) and prints, per threshold, the success with it
at half and at one and a half times its value, and the change from the program's own rate in
points. The bar of docs/soccer.md: every move costs at least 2 points.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ldips import api  # noqa: E402
from ldips.lang.diagnostics import Diagnostics  # noqa: E402
from ldips.lang.source import SourceFile  # noqa: E402
from ldips.repair.fit import find_sites, set_thresholds  # noqa: E402


def rate(task, text: str, episodes: int, physics: str | None, workers: int) -> tuple[float, tuple[float, float]]:  # noqa: ANN001
    diags = Diagnostics()
    checked = api.check_source(SourceFile("<variant>", text), diags)
    assert checked is not None, [d.message for d in diags.errors]
    result = api.run_task(task, api.policy_for_task(checked, task), episodes, None, physics=physics, workers=workers)
    return result.rate("success"), result.ci95("success")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("env")
    ap.add_argument("program", type=Path)
    ap.add_argument("--episodes", type=int, default=None)
    ap.add_argument("--physics", default=None)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    task = api.get_task(args.env)
    n = args.episodes or task.standard_episodes
    text = args.program.read_text()
    diags = Diagnostics()
    checked = api.check_source(SourceFile(str(args.program), text), diags)
    assert checked is not None and checked.file.policy is not None
    sites, _ = find_sites(checked.file.policy, checked.header.input_types)
    base, base_ci = rate(task, text, n, args.physics, args.workers)
    print(f"{args.program}: {100 * base:.2f}% ({100 * base_ci[0]:.2f}-{100 * base_ci[1]:.2f}) on {n} problems")
    rows = []
    for site in sites:
        entry = {"threshold": site.comparison, "line": site.span.line, "column": site.span.column,
                 "value": site.value, "unit": site.unit}
        for factor in (0.5, 1.5):
            moved, _, _ = set_thresholds(checked.file, {site.index: site.value * factor})
            r, ci = rate(task, moved, n, args.physics, args.workers)
            entry[f"x{factor:g}"] = {"value": site.value * factor, "success": r, "ci95": list(ci),
                                     "points": 100 * (r - base)}
        rows.append(entry)
        print(f"  {site.comparison:<42} x0.5: {100 * entry['x0.5']['success']:6.2f}% "
              f"({entry['x0.5']['points']:+6.2f})   x1.5: {100 * entry['x1.5']['success']:6.2f}% "
              f"({entry['x1.5']['points']:+6.2f})", flush=True)
    doc = {"env": args.env, "program": str(args.program), "episodes": n, "physics": args.physics or "default",
           "success": base, "ci95": list(base_ci), "thresholds": rows}
    if args.out is not None:
        args.out.write_text(json.dumps(doc, indent=1) + "\n")


if __name__ == "__main__":
    main()
