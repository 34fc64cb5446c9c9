"""Mutation testing with mutmut, stage by stage (issue 19 item 3; `make mutation`).

    .venv/bin/python tests/mutants/mutation.py                      # every stage, every mutant
    .venv/bin/python tests/mutants/mutation.py --stage repair       # one stage (repeatable)
    .venv/bin/python tests/mutants/mutation.py --sample 150         # a seeded random sample per stage
    .venv/bin/python tests/mutants/mutation.py --report             # the scores of what has run, no new runs
    .venv/bin/python tests/mutants/mutation.py --survivors repair   # the surviving mutants' diffs

Takes: the stages below — the files mutmut mutates and the fast test files
that exercise them (not the whole suite: a mutant runs only those of its
stage's tests that call the mutated function, fastest first, stopping at the
first failure); the accepted equivalent mutants, named with their reasons in
``docs/mutation-equivalents.md``.
Returns (prints): per stage, mutants killed / survived / not covered by the
stage's tests / timed out, and the score: killed (timeouts count as killed)
over the mutants tried that are not accepted as equivalent.

Each stage runs in its own copy of the work tree, ``out/mutation/STAGE/``
(tracked and untracked-but-not-ignored files, refreshed before each run;
mutmut's ``[tool.mutmut]`` settings are extended there with the stage's
files and tests), so the work tree is never modified and mutmut's memory of
what it has tried survives between runs: a second run only retries mutants
of functions that changed. Not part of the default suite (hours for every
mutant on 2 cores). Exit status 1 if a stage scores below ``--target``.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
OUT = ROOT / "out" / "mutation"
EQUIVALENTS = ROOT / "docs" / "mutation-equivalents.md"


@dataclass(frozen=True)
class Stage:
    name: str
    mutate: tuple[str, ...]  # fnmatch patterns of the files to mutate (``*`` crosses folders)
    tests: tuple[str, ...]  # the stage's fast test files
    skip: tuple[str, ...] = ()  # patterns of files left alone (another stage's)


STAGES: tuple[Stage, ...] = (
    Stage("lang", ("ldips/lang/*.py",),
          ("tests/lang/test_dims.py", "tests/lang/test_units.py", "tests/lang/test_ops.py",
           "tests/lang/test_nodes.py", "tests/lang/test_check_cases.py", "tests/lang/test_golden.py",
           "tests/lang/test_messages.py", "tests/lang/test_dim_inference.py", "tests/lang/test_roundtrip.py",
           "tests/lang/test_spans.py"),
          skip=("ldips/lang/interp.py",)),
    Stage("synth", ("ldips/synth/*.py",),
          ("tests/synth/test_solve.py", "tests/synth/test_bank.py", "tests/synth/test_normal.py",
           "tests/synth/test_scale_parts.py", "tests/synth/test_synth.py", "tests/synth/test_synth_stages.py",
           "tests/synth/test_golden_synth.py", "tests/synth/test_synth_scale.py")),
    Stage("repair", ("ldips/repair/*.py",),
          ("tests/repair/test_repair.py", "tests/repair/test_repair_properties.py", "tests/repair/test_repair_errors.py",
           "tests/repair/test_repair_extend.py", "tests/repair/test_repair_limits.py", "tests/repair/test_repair_text.py")),
    Stage("evaluation", ("ldips/lang/interp.py", "ldips/data/score.py"),
          ("tests/lang/test_interp.py", "tests/data/test_score.py", "tests/envs/test_action_order.py",
           "tests/data/test_explain.py", "tests/synth/test_synth.py")),
    Stage("csv", ("ldips/data/demos.py",),
          ("tests/data/test_robustness.py", "tests/data/test_csv_roundtrip.py", "tests/data/test_csv_details.py", "tests/lang/test_units.py", "tests/lang/test_messages.py",
           "tests/lang/test_golden.py", "tests/cli/test_cli.py")),
)
BY_NAME = {s.name: s for s in STAGES}

SKIP_DIRS = {".git", ".venv", "__pycache__", ".hypothesis", ".pytest_cache", "build", "dist", "out", "mutants"}


def tracked_files(root: Path) -> list[str]:
    proc = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=root, capture_output=True)
    if proc.returncode == 0:
        return [p for p in proc.stdout.decode().split("\0") if p and (root / p).is_file()]
    return [str(p.relative_to(root)) for p in root.rglob("*")
            if p.is_file() and not SKIP_DIRS & set(p.relative_to(root).parts) and ".egg-info" not in str(p)]


def stage_config(stage: Stage) -> str:
    """The copy's ``[tool.mutmut]`` additions for ``stage``: its files and tests,
    and every other top-level file and folder (the tests read sketches, demos,
    docs, benchmarks ...; mutmut copies ``ldips`` and ``tests`` itself)."""
    def toml_list(items: tuple[str, ...] | list[str]) -> str:
        return "[" + ", ".join(json.dumps(i) for i in items) + "]"
    rest = sorted({Path(rel).parts[0] for rel in tracked_files(ROOT)} - {"ldips", "tests", "pyproject.toml"})
    return (f"also_copy = {toml_list(rest)}\n"
            f"only_mutate = {toml_list(stage.mutate)}\n"
            f"do_not_mutate = {toml_list(stage.skip)}\n"
            f"pytest_add_cli_args_test_selection = {toml_list([t for t in stage.tests if (ROOT / t).exists()])}\n"
            'pytest_add_cli_args = ["-p", "no:cacheprovider", "-p", "no:randomly"]\n')


def refresh_copy(stage: Stage) -> Path:
    """``out/mutation/STAGE`` holding the work tree's files as they are now
    (changed files rewritten; mutmut's own ``mutants/`` kept)."""
    work = OUT / stage.name
    wanted = set(tracked_files(ROOT))
    for rel in sorted(wanted):
        src, dst = ROOT / rel, work / rel
        if not dst.exists() or dst.read_bytes() != src.read_bytes():
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst)
    for path in list(work.rglob("*")):
        rel = path.relative_to(work)
        if path.is_file() and rel.parts[0] not in ("mutants", "shared") and str(rel) not in wanted:
            path.unlink()
    pyproject = work / "pyproject.toml"
    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    assert "[tool.mutmut]" in text, "pyproject.toml has no [tool.mutmut] section"
    pyproject.write_text(text.rstrip("\n") + "\n" + stage_config(stage), encoding="utf-8")
    shared = ROOT.parent / "shared"
    # the tests run inside work/mutants: ROOT.parent / "shared" is work/shared there
    if shared.is_dir() and not (work / "shared").exists():
        (work / "shared").symlink_to(shared.resolve(), target_is_directory=True)
    return work


def results(work: Path) -> dict[str, int | None]:
    """mutmut's exit code per mutant tried so far (from its ``.meta`` files)."""
    out: dict[str, int | None] = {}
    for meta in (work / "mutants").rglob("*.py.meta"):
        out.update(json.loads(meta.read_text())["exit_code_by_key"])
    return out


def equivalents() -> dict[str, str]:
    """Accepted equivalent mutants: ``- `NAME`: reason`` lines of docs/mutation-equivalents.md."""
    if not EQUIVALENTS.exists():
        return {}
    found = re.findall(r"^[-*] `(ldips\.[\w.]+__mutmut_\d+)`:? (.+)$", EQUIVALENTS.read_text(encoding="utf-8"), re.M)
    return dict(found)


KILLED, TIMEOUT, SURVIVED, UNCOVERED = "killed", "timeout", "survived", "no tests"


def status(code: int | None) -> str | None:
    from mutmut.stats import status_by_exit_code

    return None if code is None else status_by_exit_code[code]


#: mutmut started with the ``ldips`` modules that start-up imported forgotten. The
#: installed ``ldips_gym.pth`` imports ``ldips.gym_hook`` when Python starts, before
#: mutmut puts ``mutants/`` first on ``sys.path``; the package found then (the
#: editable install's, unmutated) would serve every later ``import ldips...``, so no
#: test would ever reach a mutant ("could not find any test case for any mutant").
MUTMUT = ("import sys\n"
          "for name in [m for m in sys.modules if m == 'ldips' or m.startswith('ldips.')]:\n"
          "    del sys.modules[name]\n"
          "sys.argv[0] = 'mutmut'\n"
          "from mutmut.__main__ import cli\n"
          "cli()\n")


def mutmut_command(*args: str) -> list[str]:
    return [sys.executable, "-c", MUTMUT, *args]


def mutmut(work: Path, *args: str) -> int:
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    env.pop("LDIPS_UPDATE_EXPECTED", None)
    with open(work / "mutmut.log", "a", encoding="utf-8") as log:
        log.write(f"\n$ mutmut {' '.join(args[:8])}{' ...' if len(args) > 8 else ''}\n")
        log.flush()
        # its own session: an interrupted run ends mutmut's forked workers too
        proc = subprocess.Popen(mutmut_command(*args), cwd=work, env=env,
                                stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        try:
            return proc.wait()
        except KeyboardInterrupt:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait()
            raise


def chosen(names: list[str], sample: int | None, seed: int) -> list[str]:
    return names if sample is None or sample >= len(names) else sorted(random.Random(seed).sample(names, sample))


def run_stage(stage: Stage, sample: int | None, seed: int, workers: int) -> float:
    work = refresh_copy(stage)
    began = time.monotonic()
    # mutmut makes the mutants (again only of changed files) and records which
    # tests call which function; asked for a mutant that does not exist it
    # then stops (an assertion, in mutmut.log) before running any
    mutmut(work, "run", "--max-children", str(workers), "ldips.no_such_mutant__mutmut_0")
    names = sorted(results(work))
    if not names:
        print(f"== {stage.name}: mutmut made no mutants; see {work / 'mutmut.log'}", flush=True)
        return time.monotonic() - began
    picked = chosen(names, sample, seed)
    done = results(work)
    todo = [m for m in picked if done.get(m) is None]
    print(f"== {stage.name}: {len(names)} mutants, {len(picked)} chosen, {len(todo)} to run "
          f"({', '.join(stage.mutate)}; tests: {' '.join(stage.tests)})", flush=True)
    if todo:
        # every mutant when all are chosen (mutmut then keeps what it knows), else the sample by name
        code = mutmut(work, "run", "--max-children", str(workers), *(todo if len(picked) < len(names) else []))
        if code != 0:
            print(f"   mutmut exited {code}; see {work / 'mutmut.log'}", flush=True)
    spent = time.monotonic() - began
    print(f"   {spent:.0f} s", flush=True)
    return spent


def summary(stage: Stage, sample: int | None, seed: int) -> dict[str, object] | None:
    work = OUT / stage.name
    if not (work / "mutants").exists():
        return None
    everything = results(work)
    names = sorted(everything)
    picked = set(chosen(names, sample, seed))
    got = {m: status(c) for m, c in everything.items() if m in picked}
    tried = {m: s for m, s in got.items() if s is not None}
    equivalent = equivalents()
    counts = {k: 0 for k in (KILLED, TIMEOUT, SURVIVED, UNCOVERED, "equivalent", "other")}
    survivors = []
    for m, s in sorted(tried.items()):
        if m in equivalent:
            counts["equivalent"] += 1
        elif s in (KILLED, TIMEOUT, SURVIVED, UNCOVERED):
            counts[s] += 1
            if s in (SURVIVED, UNCOVERED):
                survivors.append(m)
        else:
            counts["other"] += 1
    judged = counts[KILLED] + counts[TIMEOUT] + counts[SURVIVED] + counts[UNCOVERED]
    score = (counts[KILLED] + counts[TIMEOUT]) / judged if judged else float("nan")
    return {"stage": stage.name, "mutants": len(names), "chosen": len(picked), "tried": len(tried), **counts,
            "score": score, "ci95": wilson(counts[KILLED] + counts[TIMEOUT], judged), "survivors": survivors}


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95% interval of a proportion k/n (Wilson): what a sample says of the whole stage's score."""
    if n == 0:
        return (float("nan"), float("nan"))
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * ((p * (1 - p) / n + z * z / (4 * n * n)) ** 0.5) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--stage", action="append", choices=list(BY_NAME), help="run this stage (repeatable; default: all)")
    ap.add_argument("--sample", type=int, help="a seeded random sample of this many mutants per stage")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=1, help="mutmut's --max-children (the machine has 2 cores)")
    ap.add_argument("--report", action="store_true", help="only print the scores of what has run")
    ap.add_argument("--survivors", choices=list(BY_NAME), help="print the diffs of a stage's survivors")
    ap.add_argument("--target", type=float, default=0.9, help="exit 1 if a stage scores below this")
    ap.add_argument("--json", action="store_true", help="print the summary as JSON")
    args = ap.parse_args(argv)
    stages = [BY_NAME[s] for s in args.stage] if args.stage else list(STAGES)

    if args.survivors:
        stage = BY_NAME[args.survivors]
        s = summary(stage, args.sample, args.seed)
        for m in (s or {}).get("survivors", []):
            print(subprocess.run(mutmut_command("show", m), cwd=OUT / stage.name, capture_output=True, text=True).stdout)
        return 0
    if not args.report:
        for stage in stages:
            run_stage(stage, args.sample, args.seed, args.workers)
    rows = [s for s in (summary(stage, args.sample, args.seed) for stage in stages) if s is not None]
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        print(f"{'stage':<11} {'mutants':>7} {'tried':>6} {'killed':>6} {'timeout':>7} {'survived':>8} "
              f"{'no tests':>8} {'equiv.':>6} {'score':>6}  95% interval")
        for r in rows:
            lo, hi = r["ci95"]
            print(f"{r['stage']:<11} {r['mutants']:>7} {r['tried']:>6} {r[KILLED]:>6} {r[TIMEOUT]:>7} {r[SURVIVED]:>8} "
                  f"{r[UNCOVERED]:>8} {r['equivalent']:>6} {r['score']:>6.1%}  {lo:.0%}-{hi:.0%}")
    return 1 if any(r["score"] < args.target for r in rows if r["stage"] in ("lang", "synth", "repair")) else 0


if __name__ == "__main__":
    sys.exit(main())
