"""Outputs: checked before any work, one line and exit 2 when they
cannot be written; the umask honoured; `-` is stdout for programs and stdin
for demonstrations; symbolic links written through; never a traceback."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT, SKETCHES, run_cli as run

KICK = str(SKETCHES / "kick.asp")
KICK_PROGRAM = str(SKETCHES / "kick_program.asp")
KICK_CSV = str(ROOT / "demos" / "kick.csv")
KICK_TEST = str(ROOT / "demos" / "kick_test.csv")
ATTACKER = str(SKETCHES / "attacker_ref.asp")

# A small, quick sketch: one threshold.
RULE = "actions Wait, Go\ninput gap : num m\n\nif gap > ?x: Go\nelse: Wait\n"
RULE_CSV = "start,next,gap[m]\nWait,Go,5\nWait,Wait,1\nGo,Go,3\nGo,Wait,0.5\n"
PROGRAM = "actions Wait, Go\ninput gap : num m\n\nif gap > 2: Go\nelse: Wait\n"


@pytest.fixture
def rule(tmp_path: Path) -> tuple[str, str, str]:
    (tmp_path / "rule.asp").write_text(RULE)
    (tmp_path / "rule.csv").write_text(RULE_CSV)
    (tmp_path / "prog.asp").write_text(PROGRAM)
    return str(tmp_path / "rule.asp"), str(tmp_path / "rule.csv"), str(tmp_path / "prog.asp")


def _one_error_line(result) -> str:  # noqa: ANN001
    lines = [ln for ln in result.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("ldips: error: ")
    return lines[0]


# -- a missing folder, before any work ---------------------------------------------------------
def _commands(tmp: Path, rule: tuple[str, str, str], bad: str) -> dict[str, list[str]]:
    sketch, csv, prog = rule
    pips = str(ROOT / "demos" / "pips")
    example = sorted(Path(pips).glob("*.json"))[0] if Path(pips).is_dir() else Path(pips)
    return {
        "synth -o": ["synth", sketch, csv, "-o", bad],
        "synth --report": ["synth", sketch, csv, "--report", bad],
        "eval --predictions": ["eval", prog, csv, "--predictions", bad],
        "repair -o": ["repair", prog, csv, "-o", bad],
        "repair --report": ["repair", prog, csv, "--report", bad],
        "explain --plot": ["explain", prog, csv, "--plot", bad if bad.endswith(".png") else bad + ".png"],
        "demos -o": ["demos", "--env", "soccer-attacker", "--policy", ATTACKER, "-n", "1", "-o", bad],
        "run --render": ["run", "--env", "soccer-attacker", ATTACKER, "--episodes", "50000",
                         "--render", bad if bad.endswith(".png") else bad + ".png"],
        "run --heatmap": ["run", "--env", "soccer-attacker", ATTACKER, "--episodes", "50000",
                          "--heatmap", bad if bad.endswith(".png") else bad + ".png"],
        "import pips -o": ["import", "pips", str(example), "-o", bad, "--header", str(tmp / "h.asp")],
        "import pips --header": ["import", "pips", str(example), "-o", str(tmp / "o.csv"), "--header", bad],
    }


@pytest.mark.parametrize("case", ["synth -o", "synth --report", "eval --predictions", "repair -o", "repair --report",
                                  "explain --plot", "demos -o", "run --render", "run --heatmap", "import pips -o",
                                  "import pips --header"])
def test_missing_folder_is_exit_2_before_any_work(tmp_path: Path, rule: tuple[str, str, str], case: str) -> None:
    bad = str(tmp_path / "no" / "such" / "dir" / "out.x")
    args = _commands(tmp_path, rule, bad)[case]
    result = run(*args)
    assert result.exit_code == 2, result.output
    line = _one_error_line(result)
    assert "does not exist" in line and str(tmp_path / "no" / "such" / "dir") in line
    # No work was done: no summary, no success rate (50,000 episodes would take minutes).
    assert result.stdout == ""


@pytest.mark.parametrize("value, says", [("", "the file name is empty"), ("{tmp}", "is a directory"),
                                         ("{tmp}/new/", "names a folder"), ("{tmp}/rule.csv/p.asp", "is not a folder")])
def test_empty_name_and_directory(tmp_path: Path, rule: tuple[str, str, str], value: str, says: str) -> None:
    sketch, csv, _ = rule
    target = value.format(tmp=tmp_path)
    for option in ("-o", "--report"):
        result = run("synth", sketch, csv, option, target)
        assert result.exit_code == 2
        line = _one_error_line(result)
        assert says in line and option in line


def test_render_and_heatmap_suffixes_and_env(tmp_path: Path) -> None:
    r = run("run", "--env", "soccer-attacker", ATTACKER, "--episodes", "50000", "--render", str(tmp_path / "r.txt"))
    assert r.exit_code == 2 and "must end in .gif or .png" in _one_error_line(r)
    r = run("run", "--env", "soccer-attacker", ATTACKER, "--episodes", "50000", "--heatmap", str(tmp_path / "h.gif"))
    assert r.exit_code == 2 and "must end in .png" in _one_error_line(r)
    # --heatmap of a task that has none: refused before the (long) run.
    r = run("run", "--env", "soccer-deflector", str(SKETCHES / "deflector_ref.asp"), "--episodes", "50000",
            "--heatmap", str(tmp_path / "h.png"))
    assert r.exit_code == 2 and "--heatmap is for soccer-attacker" in _one_error_line(r)
    assert not (tmp_path / "h.png").exists()


def test_read_only_folder_and_file(tmp_path: Path, rule: tuple[str, str, str]) -> None:
    if os.geteuid() == 0:
        pytest.skip("root may write anywhere")
    sketch, csv, _ = rule
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        r = run("synth", sketch, csv, "-o", str(ro / "p.asp"))
        assert r.exit_code == 2 and "permission denied" in _one_error_line(r)
    finally:
        ro.chmod(0o700)


def test_two_options_one_file(tmp_path: Path, rule: tuple[str, str, str]) -> None:
    sketch, csv, _ = rule
    r = run("synth", sketch, csv, "-o", str(tmp_path / "x"), "--report", str(tmp_path / "x"))
    assert r.exit_code == 2 and "name the same file" in _one_error_line(r)


# -- permissions -------------------------------------------------------------------------------
@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_new_files_honour_the_umask(tmp_path: Path, rule: tuple[str, str, str], mask: int, mode: int) -> None:
    sketch, csv, prog = rule
    old = os.umask(mask)
    try:
        assert run("synth", sketch, csv, "-o", str(tmp_path / "p.asp"), "--report", str(tmp_path / "r.json")).exit_code == 0
        assert run("eval", prog, csv, "--predictions", str(tmp_path / "pred.csv")).exit_code == 0
    finally:
        os.umask(old)
    for name in ("p.asp", "r.json", "pred.csv"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == mode, name


def test_a_replaced_file_keeps_its_mode(tmp_path: Path, rule: tuple[str, str, str]) -> None:
    sketch, csv, _ = rule
    out = tmp_path / "p.asp"
    out.write_text("old")
    out.chmod(0o640)
    assert run("synth", sketch, csv, "-o", str(out)).exit_code == 0
    assert stat.S_IMODE(out.stat().st_mode) == 0o640 and "gap >" in out.read_text()


# -- symbolic links: written through ------------------------------------------------------------
def test_symlink_is_written_through(tmp_path: Path, rule: tuple[str, str, str]) -> None:
    sketch, csv, _ = rule
    (tmp_path / "real").mkdir()
    target = tmp_path / "real" / "p.asp"
    target.write_text("old")
    link = tmp_path / "link.asp"
    link.symlink_to(target)
    assert run("synth", sketch, csv, "-o", str(link)).exit_code == 0
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert "gap >" in target.read_text()
    # A dangling link: the file it names is created.
    dangling = tmp_path / "dangling.asp"
    dangling.symlink_to(tmp_path / "real" / "new.asp")
    assert run("synth", sketch, csv, "-o", str(dangling)).exit_code == 0
    assert dangling.is_symlink() and "gap >" in (tmp_path / "real" / "new.asp").read_text()
    # A link to one of the inputs is still one of the inputs.
    to_input = tmp_path / "to_input.asp"
    to_input.symlink_to(sketch)
    r = run("synth", sketch, csv, "-o", str(to_input))
    assert r.exit_code == 2 and "one of the inputs" in _one_error_line(r)
    assert Path(sketch).read_text() == RULE


# -- `-`: stdout for programs, stdin for demonstrations ------------------------------------------
def test_dash_output_is_stdout(tmp_path: Path, rule: tuple[str, str, str], monkeypatch: pytest.MonkeyPatch) -> None:
    sketch, csv, prog = rule
    monkeypatch.chdir(tmp_path)
    r = run("synth", sketch, csv, "-o", "-")
    assert r.exit_code == 0 and r.stdout.startswith("actions Wait, Go") and "if gap > " in r.stdout
    assert "wrote" not in r.stderr
    r = run("repair", prog, csv, "-o", "-")
    assert r.exit_code == 0 and "if gap > " in r.stdout
    assert not (tmp_path / "-").exists()
    # JSON also goes to stdout: the two cannot share it.
    r = run("synth", sketch, csv, "-o", "-", "--format", "json")
    assert r.exit_code == 2 and json.loads(r.stdout)["exit_code"] == 2


def test_dash_demonstrations_are_stdin(rule: tuple[str, str, str]) -> None:
    sketch, _, prog = rule
    r = run("synth", sketch, "-", input=RULE_CSV)
    assert r.exit_code == 0 and "if gap > " in r.stdout
    r = run("eval", prog, "-", "--format", "json", input=RULE_CSV)
    assert r.exit_code == 0 and json.loads(r.stdout)["rows"] == 4
    # Errors name the file as <stdin>.
    r = run("check", prog, "-", input="start,next,gap[m]\nWait,Go,oops\n")
    assert r.exit_code == 1 and r.stderr.startswith("<stdin>:2:9: error[E401]")
    # Standard input can be read once.
    r = run("eval", "-", "-", input=RULE_CSV)
    assert r.exit_code == 2 and "only one input" in _one_error_line(r)


def test_demos_to_stdout_pipes_into_synth() -> None:
    r = run("demos", "--env", "soccer-attacker", "--policy", ATTACKER, "-n", "2", "-o", "-", "--quiet")
    assert r.exit_code == 0 and r.stdout.startswith("episode,t[s],start,next,")
    s = run("synth", str(SKETCHES / "attacker.asp"), "-", "--min-accuracy", "0", input=r.stdout)
    assert s.exit_code == 0 and "if " in s.stdout


def test_demos_refuses_to_replace_without_force(tmp_path: Path) -> None:
    out = tmp_path / "d.csv"
    out.write_text("keep")
    r = run("demos", "--env", "soccer-attacker", "--policy", ATTACKER, "-n", "1", "-o", str(out))
    assert r.exit_code == 2 and "exists; use --force" in _one_error_line(r) and out.read_text() == "keep"


# -- failures while writing, and missing extras --------------------------------------------------
def test_a_failing_write_is_exit_2_and_leaves_the_old_file(tmp_path: Path, rule: tuple[str, str, str],
                                                            monkeypatch: pytest.MonkeyPatch) -> None:
    import errno

    sketch, csv, _ = rule
    out = tmp_path / "p.asp"
    out.write_text("old")

    def full(*_a: object, **_k: object) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "replace", full)
    r = run("synth", sketch, csv, "-o", str(out))
    assert r.exit_code == 2 and "No space left on device" in r.stderr.splitlines()[-1]
    assert out.read_text() == "old" and [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_plot_without_matplotlib_names_the_extra(tmp_path: Path, rule: tuple[str, str, str],
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    _, csv, prog = rule
    for mod in [m for m in sys.modules if m == "matplotlib" or m.startswith("matplotlib.")]:
        monkeypatch.delitem(sys.modules, mod)
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # `import matplotlib` now fails
    r = run("explain", prog, csv, "--plot", str(tmp_path / "e.png"))
    assert r.exit_code == 2
    line = _one_error_line(r)
    assert "matplotlib" in line and "pip install 'ldips[sim]'" in line
    assert not (tmp_path / "e.png").exists()


@pytest.mark.parametrize("args, extra_modules", [
    (["run", "--env", "highway", str(SKETCHES / "passer_ref.asp"), "--episodes", "1"], ("highway_env", "gymnasium")),
    # Refused before the run (50,000 episodes would take minutes), not after it.
    (["run", "--env", "soccer-attacker", ATTACKER, "--episodes", "50000", "--render", "r.png"], ("matplotlib", "PIL")),
    (["run", "--env", "soccer-attacker", ATTACKER, "--episodes", "50000", "--heatmap", "r.png"], ("matplotlib",)),
])
def test_missing_simulator_packages_name_the_extra(tmp_path: Path, args: list[str],
                                                   extra_modules: tuple[str, ...]) -> None:
    # A fresh interpreter in which the extra's packages cannot be imported.
    probe = (f"import sys\nfor m in {extra_modules!r}:\n    sys.modules[m] = None\n"
             f"from ldips.cli import main\nmain({args!r})\n")
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and proc.stdout == ""
    [line] = proc.stderr.strip().splitlines()
    assert line.startswith("ldips: error: ") and "pip install 'ldips[sim]'" in line
    assert any(m in line for m in extra_modules)
    assert not (tmp_path / "r.png").exists()


# -- --format json: exit-2 errors are JSON too ------------------------------------------------------
@pytest.mark.parametrize("args", [
    ["check", "/no/such.asp", "--format", "json"],
    ["synth", KICK, KICK_CSV, "-o", "/no/such/dir/p.asp", "--format", "json"],
    ["synth", KICK, KICK_CSV, "--depth", "99", "--format", "json"],  # a click usage error
    ["eval", "--format=json", KICK_PROGRAM],  # a missing argument
    ["demos", "--env", "soccer-attacker", "--policy", "/no/such.asp", "-o", "/tmp/x.csv", "--format", "json"],
    ["import", "pips", "/no/such.json", "-o", "/tmp/o.csv", "--header", "/tmp/o.asp", "--format", "json"],
    ["run", "--env", "soccer-attacker", ATTACKER, "--physics", "moon", "--format", "json"],
])
def test_usage_errors_are_json_with_format_json(args: list[str]) -> None:
    r = run(*args)
    assert r.exit_code == 2
    obj = json.loads(r.stdout)
    assert obj["ok"] is False and obj["exit_code"] == 2 and obj["error"]
    assert r.stderr == ""
