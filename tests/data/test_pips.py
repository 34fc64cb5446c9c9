"""Importing pips JSON demonstrations.

End to end on the bundled stop/go example (import -> ldips check -> synth
-> eval), the header and operator mapping, and one small bad file per
error class: each gives its located message, exit status 1 and no
traceback. The 500 kB timing lives in benchmarks/bench_pips.py.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from click.testing import CliRunner

from ldips import api
from ldips.cli import main
from ldips.data.demos import load_demos
from ldips.lang.diagnostics import Diagnostics
from ldips.data.importers.pips import import_pips
from ldips.cli import import_group
from ldips.lang.source import SourceFile
from ldips.synth.run import Options, synthesize
from ldips.lang.types import Bool, Num, Vec
from ldips.lang.dims import Dim
from conftest import ROOT

PIPS = ROOT / "demos" / "pips"
BUNDLED = [PIPS / f"stopgo_{i}.json" for i in range(3)]
LIBRARY = PIPS / "library.json"


def run(*args: str):
    return CliRunner().invoke(import_group, ["pips", *args])


def entry(name: str, kind: str, value, dim=(0, 0, 0)) -> dict:
    return {"name": name, "type": kind, "dim": list(dim), "value": value}


def element(start="Go", output="Go", d=2.0, p=(0.0, 1.0), ok=True) -> dict:
    return {
        "start": entry("start", "STATE", start),
        "d": entry("d", "NUM", d, (1, 0, 0)),
        "p": entry("p", "VEC", list(p), (1, 0, 0)),
        "ok": entry("ok", "BOOL", ok),
        "output": entry("output", "STATE", output),
    }


def good() -> list[dict]:
    return [element(), element("Go", "Stop", d=0.5), element("Stop", "Stop", d=0.4)]


def dumps(elements) -> str:
    """One element per line, so that each element's line is its index + 2."""
    return "[\n" + ",\n".join(json.dumps(e) for e in elements) + "\n]\n"


# -- end to end on the bundled example --------------------------------------------------------
def test_import_check_synth_eval_end_to_end(tmp_path: Path) -> None:
    csv, asp = tmp_path / "stopgo.csv", tmp_path / "stopgo.asp"
    r = run(*map(str, BUNDLED), "--library", str(LIBRARY), "-o", str(csv), "--header", str(asp))
    assert r.exit_code == 0, r.output
    assert "wrote" in r.stderr and re.search(r"\b300 decisions in 3 episodes\b", r.stderr), r.stderr
    # The library declares SqDist a length, as pips computes it ((u - v).norm()): nothing to say.
    assert "(SqDist)" not in r.stderr and "W615" not in r.stderr and "sqrt" not in r.stderr
    assert "warning[W613]: library entry 8 (Neg)" in r.stderr

    checked = CliRunner().invoke(main, ["check", str(asp), str(csv)])
    assert checked.exit_code == 0, checked.output

    diags = Diagnostics()
    sketch = api.load_asp(asp, diags)
    assert sketch is not None and sketch.file.policy is None
    demos, _ = api.load_demos_for(sketch.header, csv, diags)
    assert demos is not None and not diags.has_errors, [d.message for d in diags]
    assert sorted(set(demos.episode.tolist())) == [0, 1, 2]

    train, test = demos.subset(demos.episode < 2), demos.subset(demos.episode == 2)
    result = synthesize(sketch, train, Options(balanced=True, min_accuracy=0.9))
    program = api.check_source(SourceFile("<synth>", result.text), diags)
    assert program is not None, [d.message for d in diags]
    _, held_out = api.evaluate(program, test)
    # The bar is what the ground truth itself scores on the held-out episode of
    # its own (noisy) recordings: 0.98, balanced 0.966.
    truth = api.load_program(PIPS / "stopgo_truth.asp", diags)
    _, truth_held = api.evaluate(truth, test)
    assert (truth_held.accuracy, round(truth_held.balanced_accuracy, 4)) == (0.98, 0.9663)
    assert held_out.accuracy >= truth_held.accuracy, result.text
    assert held_out.balanced_accuracy >= truth_held.balanced_accuracy - 1e-12, result.text
    # The bar has teeth: "always keep the current action", right on every row
    # without a transition (0.89, balanced 0.884), does not reach it.
    keep = api.check_source(SourceFile("<keep>", asp.read_text() + "\nif start == Go: Go\nelif start == Slow: Slow\nelse: Stop\n"), diags)
    assert keep is not None, [d.message for d in diags]
    _, trivial = api.evaluate(keep, test)
    assert trivial.accuracy < truth_held.accuracy and trivial.balanced_accuracy < truth_held.balanced_accuracy
    # The ground truth agrees with its own recordings almost everywhere.
    assert api.evaluate(truth, demos)[1].accuracy >= 0.97


def test_header_actions_inputs_units_and_ops() -> None:
    diags = Diagnostics()
    imp = import_pips([SourceFile.read(p) for p in BUNDLED], SourceFile.read(LIBRARY), diags)
    assert imp is not None
    assert imp.header.actions == ("Go", "Slow", "Stop")  # order of first appearance
    assert dict(imp.header.inputs) == {
        "d_person": Num(Dim(1, 0, 0)), "v": Num(Dim(1, -1, 0)), "p_robot": Vec(Dim(1, 0, 0)), "person_moving": Bool()}
    assert re.search(r"^input v +: num m/s$", imp.header_text, re.M)
    assert re.search(r"^input person_moving : bool$", imp.header_text, re.M)
    assert imp.header.ops == ("+", "-", "/", "abs", "norm", "dist", ".x", "sin")
    assert imp.unsupported == ("Neg",)
    assert imp.inputs["p_robot"].shape == (300, 2) and imp.inputs["person_moving"].dtype == bool
    assert imp.inputs["d_person"].shape == (300,)
    assert np.array_equal(np.bincount(imp.episode), [100, 100, 100])
    # Rare transitions: a few changes among long runs of the same action.
    changes = int((imp.start != imp.next).sum())
    assert 10 <= changes <= 40


def test_without_library_no_ops_line_and_every_operator(tmp_path: Path) -> None:
    (tmp_path / "a.json").write_text(dumps(good()))
    r = run(str(tmp_path / "a.json"), "-o", str(tmp_path / "o.csv"), "--header", str(tmp_path / "o.asp"))
    assert r.exit_code == 0, r.output
    text = (tmp_path / "o.asp").read_text()
    assert "ops" not in text.split("\n", 1)[1]
    assert "input d  : num m\ninput p  : vec m\ninput ok : bool\n" in text
    diags = Diagnostics()
    header = api.load_asp(tmp_path / "o.asp", diags).header
    demos, _ = load_demos(SourceFile.read(tmp_path / "o.csv"), header, diags)
    assert demos is not None and demos.n == 3 and not diags.items


def test_list_valued_keys_skipped_with_one_warning(tmp_path: Path) -> None:
    rows = good()
    for e in rows:
        e["obstacles"] = [{"p": [1, 2]}]
        e["walls"] = []
    (tmp_path / "a.json").write_text(dumps(rows))
    (tmp_path / "b.json").write_text(dumps(rows))
    r = run(str(tmp_path / "a.json"), str(tmp_path / "b.json"), "-o", str(tmp_path / "o.csv"),
            "--header", str(tmp_path / "o.asp"))
    assert r.exit_code == 0, r.output
    warnings = [ln for ln in r.stderr.splitlines() if "warning[" in ln]
    assert len(warnings) == 1
    assert "W612" in warnings[0] and "'obstacles', 'walls'" in warnings[0] and "(6 examples)" in warnings[0]


def test_library_mapping_and_dimension_contradictions(tmp_path: Path) -> None:
    lib = [
        {"op": "NormSq", "inputType": ["VEC"], "inputDim": [[1, -1, 0]], "outputType": "NUM", "outputDim": [2, -2, 0]},
        {"op": "Plus", "inputType": ["NUM", "NUM"], "inputDim": [[1, 0, 0], [1, -1, 0]], "outputType": "NUM", "outputDim": [1, 0, 0]},
        {"op": "VecY", "inputType": ["VEC"], "inputDim": [[1, 0, 0]], "outputType": "NUM", "outputDim": [1, 0, 0]},
        {"op": "Times"},
        {"op": "Neg"}, {"op": "Neg"}, {"op": "StraightFreePathLength"},
    ]
    (tmp_path / "lib.json").write_text(json.dumps(lib, indent=1))
    diags = Diagnostics()
    imp = import_pips([SourceFile("a.json", dumps(good()))], SourceFile.read(tmp_path / "lib.json"), diags)
    assert imp is not None
    assert imp.header.ops == ("norm", "+", ".y", "*")
    assert imp.unsupported == ("Neg", "StraightFreePathLength")
    messages = [d.message for d in diags]
    assert sum("'Neg'" in m for m in messages) == 1  # once per operator, not per entry
    assert any("NormSq" in m and "not squared" in m for m in messages)
    assert any("entry 1 (Plus)" in m and "cannot combine length (m) and velocity (m/s)" in m for m in messages)
    assert not diags.has_errors


# -- errors: located, collected, never a traceback ----------------------------------------------
def _bad_value(field: str, value):
    rows = good()
    rows[1][field]["value"] = value
    return dumps(rows)


def _edit(i: int, fn):
    rows = good()
    fn(rows[i])
    return dumps(rows)


BAD = [
    # id, file text, code, line, message fragment
    ("invalid-json", '[\n{"start": {"type": "STATE", "value": "Go"},\n', "E602", 3, "line 3, column 1"),
    ("invalid-json-inner", '[\n{"d": {"type": "NUM", "value": 1.0,, }}\n]', "E602", 2, "Expecting property name"),
    ("trailing-data", dumps(good()) + "{}", "E602", 6, "extra data after the closing ']'"),
    ("top-level-object", '{"start": 1}', "E603", 1, "must be a JSON list of examples (one object per decision), found an object"),
    ("top-level-number", "  42 ", "E603", 1, "found a number"),
    ("empty-file", "", "E603", 1, "found an empty file"),
    ("empty-list", "[]", "E610", 1, "no examples: the list is empty"),
    ("element-not-object", dumps([element(), [1, 2], element()]), "E605", 3, "element 1: expected an object"),
    ("missing-value", _edit(1, lambda e: e["d"].pop("value")), "E604", 3, "element 1, key 'd': missing field 'value'"),
    ("missing-type", _edit(2, lambda e: e["p"].pop("type")), "E604", 4, "element 2, key 'p': missing field 'type'"),
    ("missing-dim", _edit(1, lambda e: e["d"].pop("dim")), "E604", 3, "element 1, key 'd': missing field 'dim'"),
    ("missing-output", _edit(1, lambda e: e.pop("output")), "E604", 3, "element 1: missing the STATE entry 'output'"),
    ("missing-variable", _edit(2, lambda e: e.pop("ok")), "E604", 4, "element 2: missing key 'ok' (first given in"),
    ("late-variable", _edit(2, lambda e: e.update(extra=entry("extra", "NUM", 1.0))), "E606", 4,
     "element 2, key 'extra': the variable first appears here; the 2 earlier examples do not have it"),
    ("vec-not-pair", _bad_value("p", [1.0]), "E605", 3, "element 1, key 'p': a VEC value is a list of two numbers [x, y], found a list [1.0]"),
    ("vec-strings", _bad_value("p", ["1", "2"]), "E605", 3, "a VEC value is a list of two numbers"),
    ("num-string", _bad_value("d", "far"), "E605", 3, 'element 1, key \'d\': a NUM value is a number, found a string "far"'),
    ("num-bool", _bad_value("d", True), "E605", 3, "a NUM value is a number, found a boolean true"),
    ("num-nan", _bad_value("d", float("nan")), "E605", 3, "a NUM value must be finite"),
    ("bool-int", _bad_value("ok", 1), "E605", 3, "element 1, key 'ok': a BOOL value is true or false, found a number 1"),
    ("state-not-string", _bad_value("start", 3), "E605", 3, "a STATE value is an action name (a string)"),
    ("bad-dim", _edit(1, lambda e: e["d"].update(dim=[1, 0])), "E605", 3, "'dim' must be three integer exponents"),
    ("unknown-type", _edit(1, lambda e: e["d"].update(type="FLOAT")), "E605", 3, 'unknown type "FLOAT"'),
    ("name-mismatch", _edit(1, lambda e: e["d"].update(name="dist")), "E605", 3, "the entry's name is \"dist\" but its key is 'd'"),
    ("inconsistent-dim", _edit(2, lambda e: e["d"].update(dim=[1, -1, 0])), "E606", 4,
     "element 2, key 'd': is NUM [1, -1, 0] (velocity (m/s)) here but NUM [1, 0, 0] (length (m)) in "),
    ("inconsistent-type", _edit(1, lambda e: e.update(d=entry("d", "VEC", [1, 2], (1, 0, 0)))), "E606", 3,
     "element 1, key 'd': is VEC [1, 0, 0] (length (m)) here but NUM"),
    ("start-not-state", _edit(1, lambda e: e.update(start=entry("start", "NUM", 1.0))), "E605", 3,
     "element 1, key 'start': 'start' is the STATE entry for the action being executed; found type \"NUM\""),
    ("unknown-state", _edit(1, lambda e: e.update(mode=entry("mode", "STATE", "Go"))), "E607", 3,
     "element 1, key 'mode': unknown STATE 'mode'"),
    ("action-keyword", _bad_value("output", "if"), "E608", 3, "'if' cannot be an action name in ldips: it is a keyword"),
    ("action-not-identifier", _bad_value("output", "go left"), "E608", 3, "'go left' cannot be an action name"),
    ("reserved-input", _edit(0, lambda e: e.update(t=entry("t", "NUM", 1.0, (0, 1, 0)))), "E608", 2,
     "'t' cannot be an input name in ldips: the demonstration CSV reserves the column name 't'"),
    ("one-action", dumps([element(), element()]), "E610", 0, "only one action (Go) appears in the examples"),
    ("huge-integer", "[" + "1" * 5000 + "]", "E602", 1, "element 0"),
    ("deep-nesting", "[" + "[" * 100_000 + "]" * 100_000 + "]", "E602", 1, "nested too deeply"),
]


@pytest.mark.parametrize("text,code,line,fragment", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_examples_give_a_located_error(tmp_path: Path, text: str, code: str, line: int, fragment: str) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text(text)
    out = tmp_path / "o.csv"
    r = run(str(bad), "-o", str(out), "--header", str(tmp_path / "o.asp"))
    assert r.exit_code == 1, r.output
    assert isinstance(r.exception, SystemExit)  # not a traceback
    assert "Traceback" not in r.output
    where = f"{bad}:{line}:" if line else f"{bad}: "
    lines = [ln for ln in r.stderr.splitlines() if f"error[{code}]" in ln]
    assert lines, r.stderr
    assert any(ln.startswith(where) and fragment in ln for ln in lines), r.stderr
    assert not out.exists()


def test_errors_are_collected_and_capped_per_file(tmp_path: Path) -> None:
    rows = [element(d="far") for _ in range(50)]
    rows[0]["d"]["value"] = 1.0
    (tmp_path / "a.json").write_text(dumps(rows))
    (tmp_path / "b.json").write_text(dumps([element(p=(1, "x")), element(ok="yes")]))
    r = run(str(tmp_path / "a.json"), str(tmp_path / "b.json"), "-o", str(tmp_path / "o.csv"),
            "--header", str(tmp_path / "o.asp"))
    assert r.exit_code == 1
    assert r.stderr.count("error[E605]") == 20 + 2  # 20 of a.json's 49, both of b.json's
    lines = r.stderr.splitlines()
    cap = [i for i, ln in enumerate(lines) if "error[E609]: 29 more errors in this file are not shown" in ln]
    assert len(cap) == 1 and lines[cap[0]].startswith(str(tmp_path / "a.json"))
    # listed after a.json's errors that are shown, before b.json's
    assert all(i < cap[0] for i, ln in enumerate(lines) if ln.startswith(str(tmp_path / "a.json")) and "E605" in ln)
    assert "element 49, key 'd'" not in r.stderr and "element 20, key 'd'" in r.stderr


BAD_LIBRARY = [
    ("not-a-list", '{"op": "Plus"}', "E603", "must be a JSON list of operators"),
    ("missing-op", '[{"opp": "Plus"}]', "E611", "library entry 0: missing field 'op'"),
    ("bad-dims", '[{"op": "Norm", "inputType": ["VEC"], "inputDim": [1, 0, 0], "outputType": "NUM", "outputDim": [1, 0, 0]}]',
     "E611", "library entry 0 (Norm): inputDim is one [length, time, mass] list per input"),
    ("partial-signature", '[{"op": "Norm", "inputType": ["VEC"]}]', "E611", "missing fields 'inputDim', 'outputType', 'outputDim'"),
    ("nothing-supported", '[{"op": "Neg"}]', "E610", "no operator of the library has an ldips counterpart"),
    ("invalid-json", '[{"op": "Plus"}', "E602", "expected ',' or ']' after element 0, found end of file"),
]


@pytest.mark.parametrize("text,code,fragment", [b[1:] for b in BAD_LIBRARY], ids=[b[0] for b in BAD_LIBRARY])
def test_bad_library_gives_a_located_error(tmp_path: Path, text: str, code: str, fragment: str) -> None:
    (tmp_path / "a.json").write_text(dumps(good()))
    (tmp_path / "lib.json").write_text(text)
    r = run(str(tmp_path / "a.json"), "--library", str(tmp_path / "lib.json"), "-o", str(tmp_path / "o.csv"),
            "--header", str(tmp_path / "o.asp"))
    assert r.exit_code == 1 and isinstance(r.exception, SystemExit), r.output
    assert any("lib.json:1:" in ln and f"error[{code}]" in ln and fragment in ln for ln in r.stderr.splitlines()), r.stderr


# -- the command's files ------------------------------------------------------------------------
def test_refuses_to_overwrite_without_force(tmp_path: Path) -> None:
    (tmp_path / "a.json").write_text(dumps(good()))
    out, asp = tmp_path / "o.csv", tmp_path / "o.asp"
    out.write_text("keep me")
    args = [str(tmp_path / "a.json"), "-o", str(out), "--header", str(asp)]
    r = run(*args)
    assert r.exit_code == 2 and "exists; use --force" in r.output
    assert out.read_text() == "keep me" and not asp.exists()
    r = run(*args, "--force")
    assert r.exit_code == 0 and out.read_text().startswith("episode,start,next,")
    r = run(str(tmp_path / "a.json"), "-o", str(tmp_path / "a.json"), "--header", str(asp), "--force")
    assert r.exit_code == 2 and "one of the inputs" in r.output


def test_unreadable_files_exit_2(tmp_path: Path) -> None:
    out = ["-o", str(tmp_path / "o.csv"), "--header", str(tmp_path / "o.asp")]
    r = run(str(tmp_path / "missing.json"), *out)
    assert r.exit_code == 2 and "no such file" in r.stderr
    (tmp_path / "bin.json").write_bytes(b"\xff\xfe\x00[")
    r = run(str(tmp_path / "bin.json"), *out)
    assert r.exit_code == 2 and "not a UTF-8 text file" in r.stderr
    (tmp_path / "a.json").write_text(dumps(good()))
    r = run(str(tmp_path / "a.json"), "--library", str(tmp_path / "nolib.json"), *out)
    assert r.exit_code == 2 and not (tmp_path / "o.csv").exists()


def test_long_lines_are_not_echoed(tmp_path: Path) -> None:
    rows = json.loads(json.dumps(good() * 30))  # 90 separate elements
    rows[40]["d"]["value"] = "x"
    (tmp_path / "a.json").write_text(json.dumps(rows))  # one line
    r = run(str(tmp_path / "a.json"), "-o", str(tmp_path / "o.csv"), "--header", str(tmp_path / "o.asp"))
    assert r.exit_code == 1
    assert "element 40, key 'd'" in r.stderr and len(r.stderr) < 1000


def test_sqdist_is_the_plain_distance(tmp_path: Path) -> None:
    """pips's SqDist is ``(u - v).norm()`` (its library_functions.cpp; issue 22 item 11): a library
    declaring it a length gets no warning, one declaring an area is told it is a length, and
    nothing advises taking the square root of a pips threshold."""
    def library(out_dim: list[int]) -> SourceFile:
        lib = [{"op": "SqDist", "inputType": ["VEC", "VEC"], "inputDim": [[1, 0, 0], [1, 0, 0]],
                "outputType": "NUM", "outputDim": out_dim}]
        return SourceFile("lib.json", json.dumps(lib))

    diags = Diagnostics()
    imp = import_pips([SourceFile("a.json", dumps(good()))], library([1, 0, 0]), diags)
    assert imp is not None and imp.header.ops == ("dist",)
    assert [d.code for d in diags] == []
    diags = Diagnostics()
    assert import_pips([SourceFile("a.json", dumps(good()))], library([2, 0, 0]), diags) is not None
    [said] = [d for d in diags]
    assert said.code == "W614" and "declares the result of SqDist(VEC m, VEC m) as NUM area (m^2)" in said.message
    assert "but it is NUM length (m)" in said.message and "sqrt" not in said.message


def test_a_pips_threshold_on_sqdist_carries_over_unchanged() -> None:
    """A pips-style program ``if SqDist(p, q) < t: Stop`` is ``dist(p, q) < t`` in ldips: on rows
    labelled by the plain distance, t itself decides every row and sqrt(t) does not."""
    from ldips.lang.interp import decide_all
    from ldips.lang.parser import parse

    rng = np.random.default_rng(0)
    p, q = rng.uniform(-20, 20, (277, 2)), rng.uniform(-20, 20, (277, 2))
    t = 20.6022
    stop = np.linalg.norm(p - q, axis=1) < t  # what pips decides, computing SqDist as (u - v).norm()

    def decisions(threshold: float) -> np.ndarray:
        text = f"actions Go, Stop\ninput p : vec m\ninput q : vec m\nif dist(p, q) < {threshold}: Stop\nelse: Go\n"
        tree = parse(SourceFile("pips.asp", text), Diagnostics())
        assert tree is not None and tree.policy is not None
        return decide_all(tree.policy, ("Go", "Stop"), {"p": p, "q": q}, np.zeros(277, dtype=np.int64)) == 1

    assert (decisions(t) == stop).all()
    assert (decisions(float(np.sqrt(t))) != stop).sum() > 50
