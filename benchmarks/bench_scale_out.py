"""Scale-out benchmark (issue 12): the same work on 1 and 2 local workers and on Ray.

    nice -n 10 .venv/bin/python benchmarks/bench_scale_out.py [--passer-episodes N] [--only CASES] [--json OUT]
    nice -n 10 .venv/bin/python benchmarks/bench_scale_out.py --interleaved ROUNDS [--passer-episodes N] ...

Each case runs on every executor (local, 1 worker; local, 2 workers; Ray,
2 actors on a local Ray instance started here) as ``ldips run`` would run
it: the simulator's modules imported first, a fresh pool per run (its
start-up in the time), fresh Ray actors per run on the one Ray instance
(whose start-up is reported apart, with the other fixed costs). Cases:

* ``attacker`` — ``sketches/attacker_ref.asp`` on the soccer attacker's
  standard set (12,000 episodes, seed 0);
* ``passer`` — ``sketches/passer_ref.asp`` on the highway passer's standard
  set (4,960 episodes, seed 2020; ``--passer-episodes`` for fewer);
* ``synth`` — L3 synthesis of the passer from its header alone
  (``sketches/passer.asp`` + ``demos/passer.csv``), the folds' searches on
  each executor (a fresh pool per run; Ray's actors of the one instance);
  "same result" compares the program's text (sha256).

Prints a Markdown table: wall time, speed-up over 1 worker, the simulation's
CPU seconds (all workers), parallel efficiency (1-worker wall / (workers x
wall)), and whether the per-episode outcomes equal the 1-worker run's
(``outcome_digest``). Then the executors' fixed costs: start-up (a local
pool of 2 by fork; a Ray instance) and the round-trip overhead per work unit
(a map of 2,000 no-op units on warm workers), and the peak RSS of this
process and of its waited-for children (pool workers; Ray's workers are
children of Ray's raylet and are not counted). The machine is shared: say
what else ran (``uptime`` is printed before and after).

``--interleaved ROUNDS``: for a machine whose load drifts (other users):
the cases' batches (those of a 2-worker run) are cut into ROUNDS slices and
every slice runs on each executor in turn, rotating the order; the walls are
summed per executor (a set of fewer than 4 x ROUNDS batches, the attacker's
6, is run whole ROUNDS times instead, and the mean per set reported). Absolute times still depend on the load, but the
executors share it alike, so their ratio (the speed-up) is meaningful. Ray
start-up is not in these times.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ldips import api  # noqa: E402
from ldips.envs import get_task  # noqa: E402
from ldips.envs.base import Job, _simulate_unit, batch_bounds  # noqa: E402
from ldips.infra.executor import LocalExecutor, RayExecutor  # noqa: E402
from ldips.infra.extras import require  # noqa: E402

SIM_CASES = {
    "attacker": ("soccer-attacker", "sketches/attacker_ref.asp", None),
    "passer": ("highway", "sketches/passer_ref.asp", None),
}


def noop(shared: object, unit: int) -> int:
    return unit


def uptime() -> str:
    return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()


def unit_overhead_ms(ex, units: int = 2000) -> float:  # noqa: ANN001
    """Milliseconds per no-op unit, workers already started (the shared object is kept)."""
    shared = object()
    ex.map(noop, list(range(50)), shared=shared)  # start / warm the workers
    began = time.perf_counter()
    ex.map(noop, list(range(units)), shared=shared)
    return 1000 * (time.perf_counter() - began) / units


def _row(case: str, env: str, n: int, label: str, workers: int, wall: float, result) -> dict:  # noqa: ANN001
    print(f"  {case} {label} x{workers}: {wall:.1f} s, {dict(result.outcomes)}", file=sys.stderr, flush=True)
    return {"case": case, "env": env, "episodes": n, "executor": label, "workers": workers, "wall_s": wall,
            "cpu_s": result.extra["cpu_s"], "outcomes": dict(result.outcomes),
            "digest": result.extra["outcome_digest"]}


def run_local(case: str, episodes: int | None) -> list[dict]:
    """1 worker (in-process) and a fresh pool of 2, as `ldips run --workers N` runs them."""
    env, program, _ = SIM_CASES[case]
    task = get_task(env)
    policy = api.policy_for_task(ROOT / program, task)
    require(task.requires, env)  # imported before the pool forks, as `ldips run` does
    n = episodes or task.standard_episodes
    rows = []
    for workers in (1, 2):
        began = time.perf_counter()
        with LocalExecutor(workers) as ex:  # pool start-up is part of the time
            result = task.run(policy, n, task.standard_seed, executor=ex)
        rows.append(_row(case, env, n, "local", workers, time.perf_counter() - began, result))
    return rows


def run_ray(case: str, episodes: int | None) -> dict:
    """Fresh actors (2) on the Ray instance this process started; its start-up is reported apart."""
    env, program, _ = SIM_CASES[case]
    task = get_task(env)
    policy = api.policy_for_task(ROOT / program, task)
    n = episodes or task.standard_episodes
    began = time.perf_counter()
    with RayExecutor(workers=2) as ex:  # joins the running instance: closing kills only the actors
        result = task.run(policy, n, task.standard_seed, executor=ex)
    return _row(case, env, n, "ray", 2, time.perf_counter() - began, result)


def interleaved(case: str, episodes: int | None, rounds: int, executors: list[tuple[str, object]]) -> list[dict]:
    """The same batches on every executor, in ``rounds`` slices run in rotating order.

    On a shared machine the load drifts over minutes; alternating the
    executors slice by slice gives each the same conditions on average, so
    their ratio means something even when the absolute times do not.
    """
    env, program, _ = SIM_CASES[case]
    task = get_task(env)
    policy = api.policy_for_task(ROOT / program, task)
    n = episodes or task.standard_episodes
    job = Job(n, task.standard_seed)
    task.prepare(job)
    bounds = batch_bounds(n, 2, *task.batch_episodes)
    if len(bounds) >= 4 * rounds:
        step = -(-len(bounds) // rounds)
        groups = [bounds[k:k + step] for k in range(0, len(bounds), step)]
        repeats = 1
    else:
        # Too few batches to slice (a slice of one batch would run in-process):
        # every round runs the whole set again; times are per set.
        groups, repeats = [bounds] * rounds, rounds
    shared = (task, policy, job)  # one object: the workers load it once
    keys = [f"{label} x{ex.workers}" for label, ex in executors]
    wall = dict.fromkeys(keys, 0.0)
    cpu = dict.fromkeys(keys, 0.0)
    codes: dict[str, list] = {k: [] for k in keys}
    runs = list(zip(keys, (ex for _, ex in executors)))
    for r, group in enumerate(groups):
        for key, ex in runs[r % len(runs):] + runs[:r % len(runs)]:
            began = time.perf_counter()
            out = ex.map(_simulate_unit, group, shared=shared)
            wall[key] += time.perf_counter() - began
            cpu[key] += sum(c for _, c in out)
            codes[key] += [int(x) for b, _ in out for x in b.outcome]
    rows = []
    for key, (label, ex) in zip(keys, executors):
        first = codes[key][:n]
        counts = {name: first.count(k) for k, name in enumerate(task.outcomes)}
        print(f"  interleaved {case} {key}: {wall[key] / repeats:.1f} s per set, {counts}", file=sys.stderr,
              flush=True)
        rows.append({"case": case, "env": env, "episodes": n, "executor": label, "workers": ex.workers,
                     "wall_s": wall[key] / repeats, "cpu_s": cpu[key] / repeats, "outcomes": counts,
                     "identical": codes[key] == codes[keys[0]], "rounds": len(groups), "repeats": repeats})
    base = rows[0]
    for r in rows:
        r["speedup"] = base["wall_s"] / r["wall_s"]
        r["efficiency"] = base["wall_s"] / (r["workers"] * r["wall_s"])
    return rows


def _passer_header():  # noqa: ANN202 - (Checked, Demos)
    from ldips.lang.diagnostics import Diagnostics

    diags = Diagnostics()
    checked = api.load_asp(ROOT / "sketches/passer.asp", diags)
    table, header = api.load_demos_for(checked.header, ROOT / "demos/passer.csv", diags)
    assert table is not None, [d.message for d in diags]
    if header is not None and header is not checked.header:
        from dataclasses import replace

        checked = replace(checked, header=header)
    return checked, table


def synth_case(label: str, ex) -> dict:  # noqa: ANN001
    """L3 synthesis of the passer from its header on ``ex`` (its folds' searches spread over the workers)."""
    import hashlib

    from ldips.synth.run import Options, synthesize

    checked, table = _passer_header()
    began = time.perf_counter()
    result = synthesize(checked, table, Options(), executor=ex)
    wall = time.perf_counter() - began
    digest = hashlib.sha256(result.text.encode()).hexdigest()[:16]
    print(f"  synth {label} x{ex.workers}: {wall:.1f} s, program {digest}", file=sys.stderr, flush=True)
    return {"case": "synth", "env": "passer header", "episodes": None, "executor": label, "workers": ex.workers,
            "wall_s": wall, "cpu_s": None, "outcomes": {}, "digest": digest, "accuracy": result.training.accuracy}


def _synth_rows(executors: list[tuple[str, object]], rounds: int) -> list[dict]:
    """Each executor synthesizes ``rounds`` times, in rotating order; the mean wall per run."""
    runs: dict[str, list[dict]] = {}
    for r in range(rounds):
        for label, ex in executors[r % len(executors):] + executors[:r % len(executors)]:
            runs.setdefault(f"{label} x{ex.workers}", []).append(synth_case(label, ex))  # type: ignore[attr-defined]
    rows = []
    for got in runs.values():
        row = dict(got[0])
        row["wall_s"] = sum(g["wall_s"] for g in got) / len(got)
        row["runs"] = len(got)
        row["identical_runs"] = all(g["digest"] == got[0]["digest"] for g in got)
        rows.append(row)
    return rows


def _finish(rows: list[dict]) -> None:
    """Speed-up, efficiency and sameness against the case's 1-worker row."""
    for r in rows:
        base = next(b for b in rows if b["case"] == r["case"] and b["workers"] == 1)
        r["speedup"] = base["wall_s"] / r["wall_s"]
        r["efficiency"] = base["wall_s"] / (r["workers"] * r["wall_s"])
        r["identical"] = r["digest"] == base["digest"] and r["outcomes"] == base["outcomes"] and r.get(
            "identical_runs", True)


def _table(rows: list[dict]) -> None:
    print("| case | episodes | executor | workers | wall [s] | speed-up | CPU [s] | efficiency | same result |")
    print("| --- | ---: | --- | ---: | ---: | ---: | ---: | ---: | --- |")
    for r in rows:
        cpu = "-" if r["cpu_s"] is None else f"{r['cpu_s']:.1f}"
        what = "L3 synthesis (passer header)" if r["case"] == "synth" else f"{r['case']} ({r['env']})"
        print(f"| {what} | {r['episodes'] or '-'} | {r['executor']} | {r['workers']} | {r['wall_s']:.1f} | "
              f"{r['speedup']:.2f} | {cpu} | {r['efficiency']:.2f} | {'yes' if r['identical'] else 'NO'} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--passer-episodes", type=int, help="fewer passer episodes than the standard 4,960")
    ap.add_argument("--attacker-episodes", type=int, help="fewer attacker episodes than the standard 12,000")
    ap.add_argument("--only", default="attacker,passer,synth", help="comma-separated cases")
    ap.add_argument("--json", help="also write the rows as JSON here")
    ap.add_argument("--interleaved", type=int, metavar="ROUNDS",
                    help="instead: run the cases' batches in ROUNDS slices, the executors (1 and 2 local "
                         "workers, Ray) alternating slice by slice")
    args = ap.parse_args()
    if args.interleaved:
        main_interleaved(args)
        return
    cases = args.only.split(",")
    print(f"before: {uptime()}", file=sys.stderr)

    wanted = [(c, n) for c, n in (("attacker", args.attacker_episodes), ("passer", args.passer_episodes))
              if c in cases]
    fixed = []
    with LocalExecutor(2) as pool:
        began = time.perf_counter()
        pool.map(noop, [0, 1], shared=object())
        fixed.append({"executor": "local pool, 2 workers (fork)", "start_s": time.perf_counter() - began,
                      "unit_ms": unit_overhead_ms(pool)})
    # Local runs first: once Ray's threads run in this process, new pools
    # would spawn instead of fork (which `ldips run` never has to).
    rows = [r for case, n in wanted for r in run_local(case, n)]
    if "synth" in cases:
        for workers in (1, 2):
            with LocalExecutor(workers) as ex:  # a fresh pool, as one `ldips synth --workers N` has
                rows.append(synth_case("local", ex))
    began = time.perf_counter()
    ray = RayExecutor(workers=2, address="local")
    try:
        ray_start = time.perf_counter() - began
        began = time.perf_counter()
        ray.map(noop, [0, 1], shared=object())
        fixed.append({"executor": "Ray, local instance, 2 actors", "start_s": ray_start,
                      "actors_s": time.perf_counter() - began, "unit_ms": unit_overhead_ms(ray)})
        ray._kill_actors()  # each case starts its own actors
        rows += [run_ray(case, n) for case, n in wanted]
        if "synth" in cases:
            rows.append(synth_case("ray", ray))
            ray._kill_actors()
    finally:
        ray.close()
    _finish(rows)
    order = [c for c, _ in wanted] + ["synth"]
    rows.sort(key=lambda r: order.index(r["case"]))
    kids = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    after = uptime()
    _table(rows)
    print()
    print("| executor | start-up [s] | per-unit overhead [ms] |")
    print("| --- | ---: | ---: |")
    for f in fixed:
        start = f"{f['start_s']:.2f}" + (f" (+{f['actors_s']:.2f} actors)" if "actors_s" in f else "")
        print(f"| {f['executor']} | {start} | {f['unit_ms']:.3f} |")
    me = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(f"\npeak RSS: this process {me / 1024:.0f} MB, largest waited-for child {kids / 1024:.0f} MB")
    print(f"after: {after}", file=sys.stderr)
    if args.json:
        Path(args.json).write_text(json.dumps({"rows": rows, "fixed": fixed}, indent=2) + "\n")
    if any(not r["identical"] for r in rows):
        sys.exit(1)


def main_interleaved(args: argparse.Namespace) -> None:
    print(f"before: {uptime()}", file=sys.stderr)
    cases = [(c, n) for c, n in (("attacker", args.attacker_episodes), ("passer", args.passer_episodes))
             if c in args.only.split(",")]
    for case, _ in cases:
        require(get_task(SIM_CASES[case][0]).requires, case)
    rows: list[dict] = []
    # The pool forks before Ray's threads exist, and keeps its workers.
    with LocalExecutor(1) as one, LocalExecutor(2) as two:
        two.map(noop, [0, 1], shared=object())
        with RayExecutor(workers=2, address="local") as ray:
            executors = [("local", one), ("local", two), ("ray", ray)]
            for case, n in cases:
                rows += interleaved(case, n, args.interleaved, executors)
            if "synth" in args.only.split(","):
                synth = _synth_rows(executors, args.interleaved)
                _finish(synth)
                rows += synth
    _table(rows)
    print(f"\n{rows[0]['rounds'] if rows else 0} rounds, executors alternating", file=sys.stderr)
    print(f"after: {uptime()}", file=sys.stderr)
    if args.json:
        Path(args.json).write_text(json.dumps({"interleaved": rows}, indent=2) + "\n")
    if any(not r["identical"] for r in rows):
        sys.exit(1)


if __name__ == "__main__":
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    main()
