"""Shared fixtures and helpers for the ldips test suite."""

from __future__ import annotations

import os
from contextlib import contextmanager
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent
SKETCHES = ROOT / "sketches"
#: The public conformance cases, where the project's `../shared` exists (as in CI).
SHARED_CONFORMANCE = ROOT.parent / "shared" / "conformance" / "cases"
#: A copy of their `.asp` files, so that the corpora built from them (round
#: trips, robustness, the located-line check) are the same on a fresh clone
#: without `../shared`; `test_cli.py::test_conformance_copy_is_current` keeps
#: the copy equal to the original wherever the original exists.
CONFORMANCE = TESTS / "shared_conformance"
#: The data-driven checker cases (expected diagnostics inline).
CHECK_CASES = TESTS / "lang" / "check_cases"

#: Set LDIPS_UPDATE_EXPECTED=1 to rewrite inline expectations and golden files
#: from the current output (then review the diff before committing).
UPDATE = os.environ.get("LDIPS_UPDATE_EXPECTED") == "1"

#: The header most fixtures are written against: one input of each kind and
#: the dimensions the checker's rules need.
HEADER = """\
actions Wait, Go, Brake
input gap : num m
input v : num m/s
input a_max : num m/s^2
input t_gap : num s
input mass : num kg
input k : num 1
input pos : vec m
input vel : vec m/s
input ok : bool
"""


@contextmanager
def reaped(proc):  # noqa: ANN001, ANN201
    """``proc`` (a ``subprocess.Popen``) killed and waited for on leaving, if it still runs:
    a test that fails half-way leaves no process behind."""
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def run_cli(*args: str, input: str | None = None):  # noqa: ANN201, A002
    """``ldips ARGS`` through click's runner: the result, after checking that the
    command ended by exiting (never an exception) and printed no traceback."""
    from click.testing import CliRunner

    from ldips.cli import main

    result = CliRunner().invoke(main, list(args), input=input)
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
    assert "Traceback" not in result.output
    return result


@pytest.fixture
def header_text() -> str:
    return HEADER


def valid_files() -> list[Path]:
    """Valid `.asp` files bundled with the project and the public conformance cases."""
    groups = {
        SKETCHES: sorted(SKETCHES.glob("*.asp")),
        CONFORMANCE: sorted(p for p in CONFORMANCE.glob("*.asp") if "expect: ok" in p.read_text() or p.name == "rule.asp"),
        CHECK_CASES: sorted(CHECK_CASES.glob("ok_*.asp")),
    }
    # Never silently smaller: a lost directory or a broken glob would shrink every corpus built from this.
    least = {SKETCHES: 12, CONFORMANCE: 5, CHECK_CASES: 7}
    for where, files in groups.items():
        assert len(files) >= least[where], f"only {len(files)} valid .asp files in {where} (expected {least[where]} or more)"
    return [f for files in groups.values() for f in files]


def pytest_terminal_summary(terminalreporter, exitstatus, config):  # noqa: ANN001, ANN201, ARG001
    """Say which tests were skipped and why, even under -q: a skip must be seen."""
    skipped = terminalreporter.stats.get("skipped", [])
    if not skipped:
        return
    terminalreporter.section(f"{len(skipped)} skipped", sep="-")
    for report in skipped:
        reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)
        terminalreporter.write_line(f"SKIPPED {report.nodeid}: {reason.removeprefix('Skipped: ')}")


def expression_trees(names, numbers, functions, max_leaves: int):  # noqa: ANN001, ANN201
    """Random expression trees (hypothesis): every node kind, leaves from ``names`` and
    ``numbers``, calls of ``functions`` with up to three arguments (typed or not)."""
    from hypothesis import strategies as st

    from ldips.lang import nodes as n

    leaves = st.one_of(
        st.builds(n.Number, numbers), st.builds(n.Name, names), st.builds(n.Start),
        st.builds(n.BoolLit, st.booleans()),
        st.builds(n.Hole, st.sampled_from("xeb"), st.none() | st.from_regex(r"[A-Za-z0-9_]{1,5}", fullmatch=True)),
    )

    def extend(sub: st.SearchStrategy) -> st.SearchStrategy:
        return st.one_of(
            st.builds(n.Field, sub, st.sampled_from("xy")),
            st.builds(n.Neg, sub),
            st.builds(n.Not, sub),
            st.builds(n.Binary, st.sampled_from(n.ARITH_OPS), sub, sub),
            st.builds(n.Call, functions, st.lists(sub, max_size=3).map(tuple)),
            st.builds(n.Compare, st.sampled_from(n.CMP_OPS + n.EQ_OPS), sub, sub),
            st.builds(n.Logic, st.sampled_from(n.LOGIC_OPS), sub, sub),
        )

    return st.recursive(leaves, extend, max_leaves=max_leaves)


def checked(text: str, name: str = "<test>"):  # noqa: ANN201
    """``text`` parsed (keeping its text, as a file read is) and checked; it must have no errors."""
    from ldips.lang.checker import check
    from ldips.lang.diagnostics import Diagnostics
    from ldips.lang.parser import parse
    from ldips.lang.source import SourceFile

    diags = Diagnostics()
    tree = parse(SourceFile(name, text), diags)
    c = check(tree, name, diags) if tree is not None else None
    assert c is not None, [d.message for d in diags.items]
    return c


def recorded_runs(tmp_path: Path, truth: str, source: str, episodes: int = 10) -> str:
    """``ldips demos`` of the program ``truth`` on soccer-attacker (``episodes`` runs, one
    worker), with ``source`` written beside it as ``attacker.asp``: the CSV's path."""
    assert truth != source
    (tmp_path / "truth.asp").write_text(truth)
    (tmp_path / "attacker.asp").write_text(source)
    csv = str(tmp_path / "runs.csv")
    r = run_cli("demos", "--env", "soccer-attacker", "--policy", str(tmp_path / "truth.asp"), "-n", str(episodes),
                "--workers", "1", "-o", csv)
    assert r.exit_code == 0, r.output
    return csv
