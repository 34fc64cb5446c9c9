"""Run a program on a soccer task's full standard test set and print rate, interval and wall time.

Usage: python benchmarks/soccer_standard.py ENV PROGRAM.asp [--workers N] [--physics P] [--episodes N]
"""

from __future__ import annotations

import argparse
import json

from ldips.api import policy_for_task
from ldips.envs import get_task


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("env")
    ap.add_argument("program")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--physics", default=None)
    ap.add_argument("--episodes", type=int, default=None)
    ap.add_argument("--seed", type=int, default=None)
    args = ap.parse_args()
    task = get_task(args.env)
    policy = policy_for_task(args.program, task)
    n = task.standard_episodes if args.episodes is None else args.episodes
    seed = task.standard_seed if args.seed is None else args.seed
    r = task.run(policy, n, seed, workers=args.workers, physics=args.physics)
    lo, hi = r.ci95()
    print(json.dumps({
        "env": r.env, "program": args.program, "episodes": r.episodes, "seed": r.seed,
        "physics": r.extra["physics"], "workers": args.workers,
        "success_rate": round(r.rate("success"), 4), "ci95": [round(lo, 4), round(hi, 4)],
        "outcomes": dict(r.outcomes), "seconds": round(r.seconds, 2),
    }))


if __name__ == "__main__":
    main()
