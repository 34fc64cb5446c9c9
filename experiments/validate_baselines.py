"""Train the three baselines on each task's bundled demonstrations and play them.

    nice -n 10 .venv/bin/python experiments/validate_baselines.py [--episodes 300 300 200] [--workers 2]

For every task (attacker, deflector, passer) and baseline (LSTM, tree on raw
inputs, tree on LDIPS's depth-3 feature bank): the held-out figures of its
training (``docs/baselines.md``), the training time, and its success rate with
the 95% interval on the first N problems of the task's standard test set,
through the task's episode runner. One JSON object per line on stdout, a
table on stderr. The settings are those of the full reproduction
(``ldips.reproduce.plan.FULL``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    from ldips import api
    from ldips.baselines.episodes import run
    from ldips.baselines.lstm import train_lstm
    from ldips.baselines.tree import train_tree
    from ldips.lang.diagnostics import Diagnostics
    from ldips.envs import get_task
    from ldips.reproduce.cells import header_of
    from ldips.reproduce.plan import FULL, TASKS
    from ldips.lang.source import SourceFile

    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, nargs=3, default=[300, 300, 200], metavar=("ATTACKER", "DEFLECTOR", "PASSER"))
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    for setup, episodes in zip(TASKS, args.episodes):
        diags = Diagnostics()
        header = api.check_source(SourceFile(setup.header, header_of((ROOT / setup.header).read_text())), diags).header
        demos, _ = api.load_demos_for(header, ROOT / setup.demos, diags)
        task = get_task(setup.env)
        for kind in ("lstm", "tree_raw", "tree_bank"):
            if kind == "lstm":
                policy, report = train_lstm(demos, header, FULL.lstm)
                model = f"best epoch {report.best_epoch} of {report.epochs_run}"
            else:
                depth = FULL.depth[setup.key] if kind == "tree_bank" else None
                policy, report = train_tree(demos, header, depth, FULL.tree)
                model = f"{report.columns} columns, max depth {report.max_depth}, min leaf {report.min_leaf}, {report.leaves} leaves"
            t0 = time.perf_counter()
            result = run(task, policy, episodes, task.standard_seed, workers=args.workers)
            lo, hi = result.ci95()
            line = {"task": setup.key, "baseline": kind, "heldout": report.heldout.as_json(), "model": model,
                    "train_s": round(report.seconds, 1), "episodes": episodes,
                    "success_rate": result.rate("success"), "ci95": [lo, hi], "outcomes": dict(result.outcomes),
                    "run_s": round(time.perf_counter() - t0, 1)}
            print(json.dumps(line), flush=True)
            h = report.heldout
            print(f"{setup.key:<9} {kind:<9} held-out acc {h.accuracy:.3f} bal {h.balanced_accuracy:.3f} "
                  f"changes {h.change_recall:.0%} of {h.changes:<4} train {report.seconds:6.1f} s  "
                  f"success {100 * result.rate('success'):5.1f}% ({100 * lo:.1f}-{100 * hi:.1f}) n={episodes} "
                  f"run {time.perf_counter() - t0:6.1f} s  [{model}]", file=sys.stderr, flush=True)


if __name__ == "__main__":
    main()
