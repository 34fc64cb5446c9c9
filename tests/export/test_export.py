"""ldips export: the Python module and the C++ header decide as the evaluator does, on every
row of every bundled demonstration file and on 100,000 states per program drawn around its
thresholds (special values included); standard library only; located errors."""

from __future__ import annotations

import ast
import importlib.util
import math
import shutil
import subprocess
import sys
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT, SKETCHES, run_cli
from ldips import api
from ldips.data.demos import Demos
from ldips.export.sample import States, sample_states
from ldips.lang.checker import Checked
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.interp import decide_all

#: The labelled recordings (an unlabeled one, without ``next``, has no decisions to compare).
DEMOS = sorted(p for p in (ROOT / "demos").glob("*.csv")
               if "next" in p.read_text().split("\n", 1)[0].split(","))
#: A program using every operator and input kind, so every helper of both languages is exercised.
EVERY_OPERATOR = """\
actions Hold, Turn, Go, Stop
input p : vec m          # position
input v : vec m/s        # velocity
input w : num 1/s        # turn rate
input d : num m
input a : num m^2
input ok : bool
input class : num s      # a name both languages reserve

if start == Stop && !ok: Stop
elif angle(v) > 1.2 && norm(v) / (d + d) > 0.5 || sin(w * class) > 0.3: Turn
elif cos(angle(p - v * class)) < -0.5 && abs(cross(p, v)) > 2: Turn
elif sqrt(sq(d)) - dist(p, -p) > 0.1 && dot(v / w, p) > 1 || (p / d).x < -2: Go
elif d / w / class > 3 && (2 * p - v * class).y >= 0 || !(v.x <= 0.25): Go
elif ok && sqrt(a) < 1.5 && d * d > 0.5: Hold
else: Stop
"""
SAMPLES = 100_000


def _programs() -> dict[str, tuple[Checked, api.SourceFile]]:
    out = {}
    for path in sorted(SKETCHES.glob("*.asp")):
        src = api.read_source(path)
        checked = api.check_source(src, Diagnostics())
        if checked is not None and checked.file.is_program:
            out[path.name] = (checked, src)
    src = api.SourceFile("every_operator.asp", EVERY_OPERATOR)
    checked = api.check_source(src, Diagnostics())
    assert checked is not None
    out[src.name] = (checked, src)
    return out


PROGRAMS = _programs()


@cache
def _demos_of(name: str) -> tuple[Demos, ...]:
    return tuple(_demos_for(PROGRAMS[name][0]))


def _demos_for(checked: Checked) -> list[Demos]:
    """Every bundled demonstration file the program's header reads."""
    found = []
    names = {name for name, _ in checked.header.inputs}
    for path in DEMOS:
        with path.open() as f:
            columns = {c.split("[")[0].removesuffix(".x").removesuffix(".y") for c in f.readline().strip().split(",")}
        if not names <= columns:
            continue
        diags = Diagnostics()
        table, _ = api.load_demos_for(checked.header, path, diags)
        if table is not None and not diags.has_errors:
            found.append(table)
    return found


def test_the_corpus_is_what_it_should_be() -> None:
    assert len(PROGRAMS) >= 9  # the bundled programs and the every-operator one
    covered = {t.name for name in PROGRAMS for t in _demos_of(name)}
    assert covered == {str(p) for p in DEMOS}, "a bundled demonstration file no program reads"


@cache
def _python_module(name: str):  # noqa: ANN202
    checked, src = PROGRAMS[name]
    code = api.export_program(checked, src, "python")
    path = Path(f"/tmp/ldips_export_{name.replace('.', '_')}.py")
    path.write_text(code)
    spec = importlib.util.spec_from_file_location(f"exported_{name.replace('.', '_')}", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def _python_decisions(name: str, checked: Checked, inputs: dict, start: np.ndarray) -> np.ndarray:
    mod = _python_module(name)
    prog = PROGRAMS[name][0]
    fields = [(f, t) for f, t in prog.header.inputs]
    idents = {f.name: f.ident for f in _fields(name)}
    columns = {f: inputs[f].tolist() for f, _ in fields}
    actions = list(mod.Action)
    out = np.empty(start.shape[0], dtype=np.int64)
    for i in range(start.shape[0]):
        kw = {}
        for f, _ in fields:
            v = columns[f][i]
            kw[idents[f]] = tuple(v) if isinstance(v, list) else v
        out[i] = int(mod.decide(mod.Inputs(**kw), actions[int(start[i])]))
    return out


@cache
def _fields(name: str):  # noqa: ANN202
    from ldips.export import python
    from ldips.export.common import prepare

    checked, src = PROGRAMS[name]
    return prepare(checked, src.name, src.text, python.RESERVED).fields


def _expected(checked: Checked, inputs: dict, start: np.ndarray) -> np.ndarray:
    policy = checked.file.policy
    assert policy is not None
    with np.errstate(all="ignore"):
        return decide_all(policy, checked.header.actions, inputs, start)


@cache
def _states(name: str) -> States:
    checked, _ = PROGRAMS[name]
    demos = _demos_of(name)
    return sample_states(checked, SAMPLES, seed=7, demos=demos[0] if demos else None)


def _decides_as_the_evaluator(name: str, decide) -> np.ndarray:  # noqa: ANN001
    """``decide(inputs, start)`` (an export) equals the evaluator on every row of every bundled
    demonstration file the program reads and on its sampled states; the evaluator's decisions there."""
    checked, _ = PROGRAMS[name]
    for table in _demos_of(name):
        got = decide(dict(table.inputs), table.start)
        assert np.array_equal(got, _expected(checked, table.inputs, table.start)), table.name
    states = _states(name)
    want = _expected(checked, states.inputs, states.start)
    bad = np.flatnonzero(decide(states.inputs, states.start) != want)
    assert bad.size == 0, f"{bad.size} states differ, first {int(bad[0])}"
    return want


@pytest.mark.parametrize("name", sorted(PROGRAMS))
def test_python_export_decides_as_the_evaluator(name: str) -> None:
    checked, _ = PROGRAMS[name]
    want = _decides_as_the_evaluator(name, lambda inputs, start: _python_decisions(name, checked, inputs, start))
    # The states exercise every branch of the reference programs (not a vacuous corpus).
    assert len(np.unique(want)) == len(set(b.action for b in checked.file.policy.branches) |
                                       {checked.file.policy.default})


def _compiler() -> str | None:
    return shutil.which("c++")


@cache
def _binary(name: str, tmp: str) -> Path:
    checked, src = PROGRAMS[name]
    header = Path(tmp) / f"{name.replace('.', '_')}.hpp"
    header.write_text(api.export_program(checked, src, "cpp"))
    exe = Path(tmp) / name.replace(".", "_")
    subprocess.run(["c++", "-std=c++17", "-O2", "-Wall", "-Wextra", "-Werror", "-ffp-contract=off",
                    "-DLDIPS_POLICY_MAIN", "-x", "c++", str(header), "-o", str(exe)], check=True)
    return exe


def _csv(checked: Checked, inputs: dict, start: np.ndarray) -> str:
    """The states as a demonstration CSV, every double written exactly (``repr``; nan, inf)."""
    head = ["start"]
    cols = [[checked.header.actions[int(a)] for a in start]]
    for name, _ in checked.header.inputs:
        v = np.asarray(inputs[name])
        if v.ndim == 2:
            head += [f"{name}.x", f"{name}.y"]
            cols += [list(map(repr, v[:, 0].tolist())), list(map(repr, v[:, 1].tolist()))]
        elif v.dtype == bool:
            head.append(name)
            cols.append(["true" if b else "false" for b in v.tolist()])
        else:
            head.append(name)
            cols.append(list(map(repr, v.tolist())))
    return ",".join(head) + "\n" + "\n".join(map(",".join, zip(*cols))) + "\n"


def _cpp_decisions(exe: Path, checked: Checked, inputs: dict, start: np.ndarray) -> np.ndarray:
    csv = _csv(checked, inputs, start)
    run = subprocess.run([str(exe)], input=csv, capture_output=True, text=True, check=True)
    names = run.stdout.split()
    return np.array([checked.header.actions.index(a) for a in names], dtype=np.int64)


@pytest.mark.skipif(_compiler() is None, reason="no C++ compiler (c++) on this machine")
@pytest.mark.parametrize("name", sorted(PROGRAMS))
def test_cpp_export_decides_as_the_evaluator(name: str, tmp_path_factory: pytest.TempPathFactory) -> None:
    checked, _ = PROGRAMS[name]
    exe = _binary(name, str(tmp_path_factory.getbasetemp()))
    _decides_as_the_evaluator(name, lambda inputs, start: _cpp_decisions(exe, checked, inputs, start))


def test_the_states_hit_the_thresholds_and_the_special_values() -> None:
    """The sampler is not vacuous: many states decide within rounding of a threshold."""
    from ldips.lang.interp import values
    from ldips.lang.thresholds import comparisons

    checked, _ = PROGRAMS["attacker_ref.asp"]
    states = _states("attacker_ref.asp")
    policy = checked.file.policy
    near = 0
    for c in comparisons(policy):
        with np.errstate(all="ignore"):
            f = values(c.feature, states.inputs, states.start, checked.header.actions)
        near += int(np.sum(np.abs(f - c.value) <= 1e-12 * max(1.0, abs(c.value))))
    assert near > SAMPLES // 5
    column = states.inputs["v_b"]
    assert np.isnan(column).any() and np.isinf(column).any()


def test_only_the_standard_library_is_imported() -> None:
    checked, src = PROGRAMS["every_operator.asp"]
    tree = ast.parse(api.export_program(checked, src, "python"))
    imported = {a.name.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.Import) for a in node.names}
    imported |= {node.module.split(".")[0] for node in ast.walk(tree)
                 if isinstance(node, ast.ImportFrom) and node.module}
    assert imported <= set(sys.stdlib_module_names) | {"__future__"}
    code = api.export_program(checked, src, "cpp")
    includes = {line.split()[1] for line in code.splitlines() if line.startswith("#include")}
    assert includes <= {"<cmath>", "<limits>", "<cstdlib>", "<iostream>", "<string>", "<vector>"}


def test_the_header_comment_holds_the_source_units_and_intervals() -> None:
    checked, src = PROGRAMS["attacker_ref.asp"]
    table = _demos_of("attacker_ref.asp")[0]
    code = api.export_program(checked, src, "cpp", demos=table)
    assert "//   input v_b : vec m/s              # ball velocity" in code
    assert "Vec2 v_b;  // [m/s] ball velocity" in code
    from ldips.export.common import intervals
    from ldips.lang.thresholds import comparisons

    k = next(i for i, c in enumerate(comparisons(checked.file.policy)) if c.value == 0.45)
    lo, hi = intervals(checked, table)[k]
    assert lo < 0.45 < hi
    assert f"dist(p_r, p_b) < 0.45 m   [line 12, column 39]   any value in ({lo:.6g} m, {hi:.6g} m)" in code
    # The interval is exact: inside it every demonstrated row is decided alike, just outside it not.
    from dataclasses import replace

    from ldips.lang import nodes as n

    def decisions(value: float) -> np.ndarray:
        def sub(e: n.Expr) -> n.Expr:
            if isinstance(e, n.Number) and e.value == 0.45:
                return n.Number(value)
            return n.map_children(e, sub)

        pol = checked.file.policy
        pol = replace(pol, branches=tuple(replace(b, cond=sub(b.cond)) for b in pol.branches))
        return decide_all(pol, checked.header.actions, table.inputs, table.start)

    base = decisions(0.45)
    assert np.array_equal(decisions((lo + 0.45) / 2), base) and np.array_equal(decisions((hi + 0.45) / 2), base)
    assert np.array_equal(decisions(math.nextafter(lo, 1)), base) and np.array_equal(decisions(hi), base)
    assert not np.array_equal(decisions(lo), base)
    assert not np.array_equal(decisions(math.nextafter(hi, 2)), base)


def test_reserved_names_get_a_suffix() -> None:
    checked, src = PROGRAMS["every_operator.asp"]
    py = api.export_program(checked, src, "python")
    cpp = api.export_program(checked, src, "cpp")
    assert "    class_: float  # [s] a name both languages reserve" in py
    assert "double class_;  // [s] a name both languages reserve" in cpp


def test_cli_export(tmp_path: Path) -> None:
    out = tmp_path / "policy.hpp"
    r = run_cli("export", str(SKETCHES / "deflector_ref.asp"), "--lang", "cpp", "-o", str(out),
                "--demos", str(ROOT / "demos" / "deflector.csv"))
    assert r.exit_code == 0, r.output
    assert "namespace deflector_ref {" in out.read_text()
    r = run_cli("export", str(SKETCHES / "deflector_ref.asp"), "--lang", "python")
    assert r.exit_code == 0 and "def decide(inputs: Inputs, start: Action) -> Action:" in r.stdout
    r = run_cli("export", str(SKETCHES / "deflector.asp"), "--lang", "python")
    assert r.exit_code == 1 and "E304" in r.output
    r = run_cli("export", str(SKETCHES / "deflector_ref.asp"), "--lang", "java")
    assert r.exit_code == 2
    r = run_cli("export", str(SKETCHES / "deflector_ref.asp"), "--lang", "python", "--namespace", "x")
    assert r.exit_code == 2
    r = run_cli("export", str(SKETCHES / "deflector_ref.asp"), "--lang", "cpp", "--demos",
                str(ROOT / "demos" / "passer.csv"))
    assert r.exit_code == 1 and "error[E4" in r.output
