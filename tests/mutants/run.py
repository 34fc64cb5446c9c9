"""Plant known bugs one at a time and report which tests catch each.

    .venv/bin/python tests/mutants/run.py              # every mutant, its own test files
    .venv/bin/python tests/mutants/run.py --all        # every mutant against the whole default suite
    .venv/bin/python tests/mutants/run.py --only ID …  # some mutants (see --list)
    .venv/bin/python tests/mutants/run.py --markdown   # the table as Markdown

Takes: the catalogue in ``tests/mutants/catalogue.py`` — each mutant is a
few exact text edits to the sources, sketches or tests (or a file deleted).
Returns (prints): per mutant, the tests that fail with it planted; a
mutant caught by fewer than two tests is flagged WEAK, by none SURVIVED
(EQUIVALENT when the catalogue says it cannot change any tested
behaviour), and one whose text no longer occurs (the code it targets was
rewritten) STALE — update its edit, do not drop it.

The work tree is never modified: the tracked and untracked (not ignored)
files are copied to a temporary directory, ``../shared`` is linked beside
the copy, and pytest runs there with ``PYTHONPATH`` pointing at the copy
(ahead of the editable install). The unmutated copy runs first; tests that
fail without any mutant are reported and not counted as catches. Not part
of the default suite (it runs the suite once per mutant: minutes).
Exit status 1 if any mutant survived or was stale, else 0.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))

from catalogue import MUTANTS, Edit, Mutant  # noqa: E402

#: --all runs the default suite without the packaging test (a wheel build, ~10 s, no mutant reaches it).
ALL_TESTS = ["tests", "--deselect", "tests/infra/test_wheel.py::test_wheel_installs_and_checks"]


SKIP_DIRS = {".git", ".venv", "__pycache__", ".hypothesis", ".pytest_cache", "build", "dist", "out"}


def tracked_files(root: Path) -> list[str]:
    """The work tree's files: git's tracked and untracked-but-not-ignored ones, or,
    outside a git checkout (an unpacked archive), every file but caches and the venv."""
    proc = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=root, capture_output=True)
    if proc.returncode == 0:
        return [p for p in proc.stdout.decode().split("\0") if p and (root / p).is_file()]
    return [str(p.relative_to(root)) for p in root.rglob("*")
            if p.is_file() and not SKIP_DIRS & set(p.relative_to(root).parts) and not p.name.endswith(".egg-info")
            and ".egg-info" not in str(p.relative_to(root))]


def make_copy(dest: Path) -> Path:
    repo = dest / ROOT.name
    for rel in tracked_files(ROOT):
        target = repo / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / rel, target)
    shared = ROOT.parent / "shared"
    if shared.is_dir():
        (dest / "shared").symlink_to(shared, target_is_directory=True)
    return repo


def apply(repo: Path, mutant: Mutant) -> tuple[dict[str, bytes | None], str | None]:
    """Apply the edits; return the original bytes of each touched file (to restore)
    and None, or a reason the mutant is stale (nothing is left applied then)."""
    saved: dict[str, bytes | None] = {}
    for e in mutant.edits:
        path = repo / e.path
        if e.path not in saved:
            saved[e.path] = path.read_bytes() if path.exists() else None
        if not path.exists():
            restore(repo, saved)
            return {}, f"{e.path} does not exist"
        if e.old is None:
            path.unlink()
            continue
        text = path.read_text(encoding="utf-8")
        found = text.count(e.old)
        if found != e.count:
            restore(repo, saved)
            return {}, f"{e.path}: {found} occurrences of {e.old!r} (expected {e.count})"
        path.write_text(text.replace(e.old, e.new or ""), encoding="utf-8")
    return saved, None


def restore(repo: Path, saved: dict[str, bytes | None]) -> None:
    for rel, data in saved.items():
        path = repo / rel
        if data is None:
            path.unlink(missing_ok=True)
        else:
            path.write_bytes(data)


def run_pytest(repo: Path, targets: list[str], report: Path) -> tuple[set[str], set[str], float, str]:
    """Failed (or erroring) test ids; known-bug tests (xfail, strict) that passed
    instead — a mutant that happens to hide a known bug, not a catch; wall time;
    the tail of the output."""
    env = {**os.environ, "PYTHONPATH": str(repo), "PYTHONDONTWRITEBYTECODE": "1"}
    env.pop("LDIPS_UPDATE_EXPECTED", None)
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "no:randomly",
           f"--junitxml={report}", "-o", "junit_family=xunit1", *targets]
    t0 = time.monotonic()
    proc = subprocess.run(cmd, cwd=repo, env=env, capture_output=True, text=True)
    elapsed = time.monotonic() - t0
    failed: set[str] = set()
    flipped: set[str] = set()
    if report.exists():
        for case in ET.parse(report).iter("testcase"):
            bad = case.find("failure")
            if bad is None:
                bad = case.find("error")
            if bad is None:
                continue
            cls = case.get("classname", "").replace(".", "/")
            name = f"{cls}.py::{case.get('name')}" if cls else case.get("name", "?")
            (flipped if "XPASS(strict)" in (bad.get("message") or "") else failed).add(name)
        report.unlink()
    tail = "\n".join((proc.stdout + proc.stderr).strip().splitlines()[-3:])
    if not failed and not flipped and proc.returncode not in (0, 5):
        failed.add(f"<pytest exit {proc.returncode}: {tail}>")  # collection error etc.
    return failed, flipped, elapsed, tail


def short(test_id: str) -> str:
    return test_id.removeprefix("tests/")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--all", action="store_true", help="run the whole default suite for every mutant")
    ap.add_argument("--only", nargs="+", metavar="ID", help="run only these mutants")
    ap.add_argument("--list", action="store_true", help="list the mutants and exit")
    ap.add_argument("--markdown", action="store_true", help="print the result table as Markdown")
    ap.add_argument("--keep", action="store_true", help="keep the temporary copy (its path is printed)")
    args = ap.parse_args(argv)

    chosen = [m for m in MUTANTS if not args.only or m.id in args.only]
    unknown = set(args.only or ()) - {m.id for m in MUTANTS}
    if unknown:
        ap.error(f"unknown mutant(s): {', '.join(sorted(unknown))}")
    if args.list:
        for m in MUTANTS:
            print(f"{m.id:<28} {m.why}")
        return 0

    tmp = Path(tempfile.mkdtemp(prefix="ldips-mutants-"))
    try:
        repo = make_copy(tmp)
        probe = subprocess.run([sys.executable, "-c", "import ldips; print(ldips.__file__)"], cwd=repo,
                               env={**os.environ, "PYTHONPATH": str(repo)}, capture_output=True, text=True)
        if not probe.stdout.startswith(str(repo)):
            print(f"the copy's ldips is not the one imported ({probe.stdout.strip()}); aborting", file=sys.stderr)
            return 2
        report = tmp / "junit.xml"
        targets_of = {m.id: (ALL_TESTS if args.all else list(m.tests)) for m in chosen}
        union = ALL_TESTS if args.all else sorted({t for m in chosen for t in m.tests})
        print(f"copy: {repo}\nbaseline: {' '.join(union)}", flush=True)
        baseline, flipped, secs, tail = run_pytest(repo, union, report)
        print(f"  {tail.splitlines()[-1] if tail else ''} ({secs:.0f} s)", flush=True)
        for t in sorted(baseline | flipped):
            print(f"  fails without any mutant (not counted): {short(t)}")
        rows = []
        for m in chosen:
            saved, stale = apply(repo, m)
            if stale:
                rows.append((m, "STALE", [], stale, 0.0))
                print(f"{m.id}: STALE ({stale})", flush=True)
                continue
            try:
                failed, flipped, secs, _ = run_pytest(repo, targets_of[m.id], report)
            finally:
                restore(repo, saved)
            caught = sorted(failed - baseline)
            for t in sorted(flipped):
                print(f"    (not counted: known-bug test now passes: {short(t)})", flush=True)
            verdict = "SURVIVED" if not caught else ("WEAK" if len(caught) < 2 else "caught")
            if m.equivalent and not caught:
                verdict = "EQUIVALENT"
            rows.append((m, verdict, caught, "", secs))
            print(f"{m.id}: {verdict} by {len(caught)} ({secs:.0f} s)", flush=True)
            for t in caught:
                print(f"    {short(t)}", flush=True)
        print()
        if args.markdown:
            print("| mutant | what it plants | verdict | caught by |")
            print("| --- | --- | --- | --- |")
            for m, verdict, caught, why, _ in rows:
                cell = "<br>".join(f"`{short(t)}`" for t in caught) or why or "–"
                print(f"| `{m.id}` | {m.why} | {verdict} ({len(caught)}) | {cell} |")
        else:
            for m, verdict, caught, why, _ in rows:
                print(f"{m.id:<28} {verdict:<9} {len(caught):>3}  {why}")
        return 1 if any(v in ("SURVIVED", "STALE") for _, v, *_ in rows) else 0
    finally:
        if args.keep:
            print(f"kept {tmp}")
        else:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
