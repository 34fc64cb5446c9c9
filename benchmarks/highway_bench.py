"""Run an .asp program on a highway task's standard test set and time it.

Takes: ``--env highway|highway-twoway``, a program, and optionally the
episode count, seed and worker count (defaults: the task's standard test set,
2 workers). Prints one JSON object: outcome counts and rates with 95% Wilson
intervals, wall time, the simulation's CPU time (all workers; on an idle
machine the wall time is about cpu_s / workers) and the mean simulated
episode length.

    .venv/bin/python benchmarks/highway_bench.py --env highway sketches/passer_ref.asp
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from ldips.api import policy_for_task
from ldips.envs import get_task


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("program")
    parser.add_argument("--env", default="highway", choices=["highway", "highway-twoway"])
    parser.add_argument("--episodes", type=int, default=None)
    parser.add_argument("--seed", type=int, default=None)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)

    task = get_task(args.env)
    episodes = args.episodes if args.episodes is not None else task.standard_episodes
    seed = args.seed if args.seed is not None else task.standard_seed
    policy = policy_for_task(args.program, task)
    done = 0

    def progress(n: int) -> None:
        nonlocal done
        done += n
        print(f"\r{done}/{episodes}", end="", file=sys.stderr, flush=True)

    began = time.perf_counter()
    result = task.run(policy, episodes, seed, workers=args.workers, progress=progress)
    print(file=sys.stderr)
    report = {
        "env": task.name,
        "program": args.program,
        "episodes": episodes,
        "seed": seed,
        "workers": args.workers,
        "outcomes": dict(result.outcomes),
        "rates": {k: round(result.rate(k), 4) for k in result.outcomes},
        "ci95": {k: [round(x, 4) for x in result.ci95(k)] for k in result.outcomes},
        "wall_s": round(time.perf_counter() - began, 1),
        "cpu_s": round(float(result.extra["cpu_s"]), 1),
        "cpu_ms_per_episode": round(1000 * float(result.extra["cpu_s"]) / max(episodes, 1), 1),
        "mean_episode_s": round(float(result.extra["mean_episode_s"]), 2),
    }
    print(json.dumps(report))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
