"""The CLI's shape: `api` is its only door, `--env`
comes from the task registry, every `--help` gives the exit codes, `ldips
envs` describes the tasks without importing a simulator, progress off a
terminal, and `make conformance` without `../shared`."""

from __future__ import annotations

import ast
import io
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import click
import pytest

from conftest import ROOT, SKETCHES, run_cli as run
from ldips import cli
from ldips.cli import main
from ldips.envs import REGISTRY


# -- api is the only door --------------------------------------------------------------------------
def test_cli_imports_only_the_api_and_diagnostics() -> None:
    imported = set()
    for node in ast.walk(ast.parse(Path(cli.__file__).read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("ldips"):
            imported |= {f"{node.module}.{a.name}" if node.module == "ldips" else node.module for a in node.names}
        elif isinstance(node, ast.Import):
            imported |= {a.name for a in node.names if a.name.startswith("ldips")}
    assert imported == {"ldips.api", "ldips.lang.diagnostics"}


def test_import_is_the_clis_own_group() -> None:
    assert cli.main.commands["import"] is cli.import_group


def _commands(group: click.Group, prefix: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    out = []
    for name, cmd in group.commands.items():
        out.append(prefix + (name,))
        if isinstance(cmd, click.Group):
            out += _commands(cmd, prefix + (name,))
    return out


@pytest.mark.parametrize("path", [()] + _commands(main), ids=lambda p: " ".join(p) or "ldips")
def test_every_help_gives_the_exit_codes(path: tuple[str, ...]) -> None:
    r = run(*path, "--help")
    assert r.exit_code == 0
    text = " ".join(r.stdout.split())
    assert "Exit status: 0 success; 1 the input has errors" in text and "2 usage error" in text
    assert "3 below --min-accuracy" in text


# -- tasks: the registry, envs, --describe -----------------------------------------------------------
def test_env_choices_are_the_registry() -> None:
    for name in ("run", "demos"):
        opt = next(p for p in main.commands[name].params if p.name == "env")
        assert isinstance(opt.type, click.Choice) and list(opt.type.choices) == list(REGISTRY)
    # Not typed by hand: a task added to the registry is a choice at once.
    probe = ("import ldips.envs as e\ne.REGISTRY['toy-task'] = 'ldips.envs.soccer.task:AttackerTask'\n"
             "from ldips import cli\n"
             "print(','.join(next(p for p in cli.main.commands['run'].params if p.name == 'env').type.choices))\n")
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().split(",") == [*REGISTRY, "toy-task"]
    r = run("run", "--env", "moon", str(SKETCHES / "attacker_ref.asp"))
    assert r.exit_code == 2 and "soccer-attacker" in r.stderr


def test_envs_lists_every_task_with_units_and_outcomes() -> None:
    r = run("envs", "--format", "json")
    assert r.exit_code == 0
    tasks = {t["name"]: t for t in json.loads(r.stdout)["tasks"]}
    assert list(tasks) == list(REGISTRY)
    att = tasks["soccer-attacker"]
    assert att["actions"] == ["Goto", "Inter", "Kick"]
    assert {"name": "v_b", "kind": "vec", "unit": "m/s", "doc": "ball velocity"} in att["inputs"]
    assert att["standard_test_set"] == {"episodes": 12000, "seed": 0}
    assert att["physics_profiles"][0] == "default" and "real" in att["physics_profiles"]
    meanings = {o["name"]: o["meaning"] for o in att["outcomes"]}
    assert set(meanings) == {"success", "out", "own_goal", "timeout", "no_touch"}
    assert "own goal" in meanings["own_goal"] and "without the robot touching it" in meanings["no_touch"]
    hw = {o["name"]: o["meaning"] for o in tasks["highway"]["outcomes"]}
    assert set(hw) == {"success", "crash", "timeout"} and all(hw.values())
    assert {"name": "gap_front", "kind": "num", "unit": "m"} .items() <= next(
        i for i in tasks["highway"]["inputs"] if i["name"] == "gap_front").items()
    text = run("envs").stdout
    assert "soccer-attacker: The attacker: get to a rolling ball and score." in text
    assert "    own_goal  the ball entered the robot's own goal" in text
    assert "  standard test set: 12,000 episodes, seed 0" in text


def test_run_describe_is_envs_of_one_task() -> None:
    r = run("run", "--env", "soccer-deflector", "--describe")
    assert r.exit_code == 0 and r.stdout == run("envs", "soccer-deflector").stdout
    r = run("run", "--env", "soccer-deflector")
    assert r.exit_code == 2 and "PROGRAM" in r.stderr


def test_envs_imports_no_simulator() -> None:
    probe = ("import sys, json\nfrom ldips import cli\n"
             "try:\n    cli.main(['envs', '--format', 'json'], standalone_mode=False)\nexcept SystemExit:\n    pass\n"
             "print(json.dumps(sorted(m for m in ('highway_env', 'gymnasium', 'matplotlib', 'pygame', 'z3') "
             "if m in sys.modules)))\n")
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout.strip().splitlines()[-1]) == []
    assert '"soccer-attacker"' in proc.stdout


# -- progress -----------------------------------------------------------------------------------------
class _Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_progress_off_a_terminal_writes_plain_lines_with_eta() -> None:
    from ldips.infra.progress import Progress, duration

    clock, out = _Clock(), io.StringIO()
    with Progress("ldips run soccer-attacker", 1000, stream=out, tty=False, clock=clock) as p:
        for _ in range(10):
            clock.t += 4.0
            p.advance(100)
    lines = out.getvalue().splitlines()
    # One line each 10 s of work (after 12 s, 24 s, 36 s), then a last one.
    assert lines == [
        "ldips run soccer-attacker: 300/1,000 episodes (30%), 12 s, about 28 s left",
        "ldips run soccer-attacker: 600/1,000 episodes (60%), 24 s, about 16 s left",
        "ldips run soccer-attacker: 900/1,000 episodes (90%), 36 s, about 4 s left",
        "ldips run soccer-attacker: 1,000/1,000 episodes (100%), 40 s (done)",
    ]
    assert "\r" not in out.getvalue()


def test_progress_quick_quiet_and_terminal() -> None:
    from ldips.infra.progress import Progress, duration

    out = io.StringIO()
    with Progress("x", 10, stream=out, tty=False, clock=_Clock()) as p:
        p.advance(10)
    assert out.getvalue() == ""  # a quick run says nothing
    clock, out = _Clock(), io.StringIO()
    with Progress("x", 10, stream=out, tty=False, quiet=True, clock=clock) as p:
        clock.t = 100.0
        p.advance(5)
    assert out.getvalue() == ""
    clock, out = _Clock(), io.StringIO()
    with Progress("x", 10, stream=out, tty=True, clock=clock) as p:
        clock.t = 1.0
        p.advance(5)
        p.note("branch 2")
    assert out.getvalue().startswith("\r\033[Kx: 5/10 episodes (50%), 1 s, about 1 s left")
    assert out.getvalue().endswith("\r\033[K")
    assert duration(3725) == "1 h 02 min" and duration(185) == "3 min 05 s"


def test_run_and_demos_report_progress_unless_quiet(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import ldips.infra.progress

    monkeypatch.setattr(ldips.infra.progress, "EVERY_S", 0.0)  # a line at every report
    prog = str(SKETCHES / "attacker_ref.asp")
    r = run("run", "--env", "soccer-attacker", prog, "--episodes", "8")
    assert r.exit_code == 0
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("ldips run soccer-attacker: ")]
    assert lines and lines[-1].startswith("ldips run soccer-attacker: 8/8 episodes (100%)")
    assert r.stdout.startswith("soccer-attacker: success")  # progress never goes to stdout
    r = run("run", "--env", "soccer-attacker", prog, "--episodes", "8", "--quiet")
    assert r.exit_code == 0 and r.stderr == ""


def test_demos_reports_progress(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import ldips.infra.progress

    monkeypatch.setattr(ldips.infra.progress, "EVERY_S", 0.0)
    prog = str(SKETCHES / "attacker_ref.asp")
    r = run("demos", "--env", "soccer-attacker", "--policy", prog, "-n", "2", "-o", str(tmp_path / "d.csv"))
    assert r.exit_code == 0 and "ldips demos soccer-attacker: 2/2 episodes (100%)" in r.stderr
    r = run("demos", "--env", "soccer-attacker", "--policy", prog, "-n", "2", "-o", str(tmp_path / "e.csv"), "-q")
    assert r.exit_code == 0 and "ldips demos" not in r.stderr


# -- make conformance without ../shared ----------------------------------------------------------------------
@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
def test_conformance_is_skipped_without_shared(tmp_path: Path) -> None:
    # CI runs the suite inside `make test REQUIRE_CONFORMANCE=1`: make exports
    # command-line variables to its recipes, so the test must drop it to see
    # the clone-without-../shared behaviour.
    env = {k: v for k, v in os.environ.items()
           if k not in ("REQUIRE_CONFORMANCE", "MAKEFLAGS", "MFLAGS", "MAKEOVERRIDES", "MAKELEVEL")}
    base = ["make", "--no-print-directory", "-C", str(ROOT), "-o", "install", "-o", ".venv/.installed",
            f"SHARED={tmp_path / 'none'}"]
    proc = subprocess.run([*base, "REQUIRE_CONFORMANCE=", "conformance"], capture_output=True, text=True, timeout=60, env=env)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "conformance: skipped" in proc.stdout
    proc = subprocess.run([*base, "REQUIRE_CONFORMANCE=1", "conformance"], capture_output=True, text=True,
                          timeout=60, env=env)
    assert proc.returncode != 0 and "not found" in proc.stdout + proc.stderr
