"""Benchmark: ldips verify's time per question on the bundled reference programs.

For each reference: the properties below (true and false ones), every branch's
reachability and every action pair, over the ranges observed in its bundled
demonstrations (--ranges-from) and over the unbounded domain. Prints, per program
and domain, the answers and the wall time per kind of question (mean and slowest).

Usage: python benchmarks/bench_verify.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ldips import api  # noqa: E402
from ldips.lang.diagnostics import Diagnostics  # noqa: E402

CASES = {
    "attacker_ref.asp": ("attacker.csv", ["start == Goto && dist(p_r, p_b) > 1 => next != Kick",
                                          "next == Kick => dist(p_r, p_b) < 0.45",
                                          "next == Kick => norm(v_b) < 0.5"]),
    "deflector_ref.asp": ("deflector.csv", ["start == Kick => next == Kick",
                                            "next == Setup => dist(p_r, p_b) >= 0.6",
                                            "next == Setup => norm(v_b) > 1"]),
    "passer_ref.asp": ("passer.csv", ["left && gap_front / v_ego < 2 => next != Pass",
                                      "!left && next == Pass => gap_adj_front > 15 && gap_adj_rear > 10",
                                      "!left && next == Pass => gap_adj_front > 20"]),
    "kick_program.asp": ("kick.csv", ["start == Kick => next == Kick", "next == Inter => norm(v_b) > 1.5"]),
}


def main() -> None:
    for program, (demos, props) in CASES.items():
        diags = Diagnostics()
        checked = api.load_program(ROOT / "sketches" / program, diags)
        assert checked is not None
        table, _ = api.load_demos_for(checked.header, ROOT / "demos" / demos, diags)
        properties = api.parse_properties(checked, api.assertion_sources(props), diags, program)
        assert properties is not None
        for domain, ranges in (("observed", table), ("unbounded", None)):
            t0 = time.perf_counter()
            report = api.verify(checked, properties, ranges_from=ranges)
            total = time.perf_counter() - t0
            parts = []
            for kind in ("assert", "branch", "transition"):
                answers = [a for a in report.answers if a.kind == kind]
                secs = [a.seconds for a in answers]
                statuses = sorted({a.status for a in answers})
                parts.append(f"{len(answers)} {kind} ({'/'.join(statuses)}) mean {sum(secs) / len(secs):.2f} s, "
                             f"max {max(secs):.2f} s")
            print(f"{program} [{domain}]: {total:.1f} s total; " + "; ".join(parts), flush=True)


if __name__ == "__main__":
    main()
