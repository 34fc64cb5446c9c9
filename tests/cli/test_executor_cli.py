"""``ldips run`` / ``demos`` / ``synth`` with --workers/--executor/--address, in subprocesses.

* Ctrl-C (SIGINT) during a pooled or a Ray run, or a pooled synthesis: exit 130, every process the
  run started is gone, no output file (nor a temporary one) is left.
* A missing optional package (the ``sim`` extra's highway-env, gymnasium,
  matplotlib; ``ray``) is exit 2 and one line naming the extra, never a
  traceback. The package is made unimportable in the child process
  (``sys.modules[name] = None``), so the test does not depend on what is
  installed here.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from ldips.cli import main
from conftest import ROOT, reaped

SK = ROOT / "sketches"
ATTACKER = str(SK / "attacker_ref.asp")
PASSER = str(SK / "passer_ref.asp")


def _env(tag: str = "") -> dict[str, str]:
    env = dict(os.environ)
    env.pop("RAY_ADDRESS", None)  # a new local Ray, never someone's cluster
    if tag:
        # Inherited by every process the run starts, however it is reparented.
        env["LDIPS_TEST_TAG"] = tag
    return env


def _tagged(tag: str) -> set[int]:
    """Running processes whose environment carries ``LDIPS_TEST_TAG=tag``."""
    needle = f"LDIPS_TEST_TAG={tag}".encode()
    found = set()
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                if needle in Path(f"/proc/{d}/environ").read_bytes().split(b"\0") and _running(int(d)):
                    found.add(int(d))
            except OSError:
                continue
    return found


# -- helpers: processes -------------------------------------------------------------------


def _parents() -> dict[int, int]:
    out = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                stat = Path(f"/proc/{d}/stat").read_text()
            except OSError:
                continue
            out[int(d)] = int(stat.rsplit(")", 1)[1].split()[1])
    return out


def _descendants(pid: int) -> set[int]:
    parents = _parents()
    children: dict[int, list[int]] = {}
    for child, parent in parents.items():
        children.setdefault(parent, []).append(child)
    found, todo = set(), [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            found.add(c)
            todo.append(c)
    return found


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


def _running(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _interrupt(args: list[str], ready, cwd: Path, settle: float = 0.5,  # noqa: ANN001
               tag: str = "", tmpdir: Path | None = None) -> tuple[int, str, dict[int, str]]:
    """Start ``ldips ARGS``; ``settle`` seconds after ``ready(descendants)`` holds, SIGINT it.

    Returns the exit code, stderr and every descendant process seen (pid -> command line).
    ``tmpdir``: the run's TMPDIR (Ray's sockets need a short path: not for Ray runs).
    """
    env = _env(tag)
    if tmpdir is not None:
        tmpdir.mkdir()
        env["TMPDIR"] = str(tmpdir)
    # A shell without job control starts background commands with SIGINT
    # ignored, and Python keeps an ignored SIGINT ignored: a suite run as
    # `make test &` (or under setsid) would test nothing. A terminal's Ctrl-C
    # reaches a process whose SIGINT is at its default, so start it so.
    proc = subprocess.Popen([sys.executable, "-m", "ldips", *args], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    seen: dict[int, str] = {}

    def look() -> set[int]:
        now = _descendants(proc.pid)
        seen.update({p: _cmdline(p) or seen.get(p, "") for p in now})  # titles change as Ray starts
        return now

    with reaped(proc):
        # 240 s: the passer synthesis reaches its pool after L1 and the feature bank, which took
        # over 90 s on a machine loaded 6 deep (the suite on 2 xdist workers beside other jobs)
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and proc.poll() is None:
            if ready(look()):
                break
            time.sleep(0.05)
        assert proc.poll() is None, f"finished before it could be interrupted: {proc.communicate()}"
        time.sleep(settle)  # let the workers get going
        look()
        # The workloads are sized to run for minutes; on a starved machine the
        # settle above can still outlast a short one, and then no Ctrl-C was tested.
        assert proc.poll() is None, f"finished before it could be interrupted: {proc.communicate()}"
        proc.send_signal(signal.SIGINT)
        # generous: stopping is quick on an idle machine, but CI machines are shared
        _, err = proc.communicate(timeout=180)
    return proc.returncode, err, seen


def _assert_all_gone(seen: set[int] | dict[int, str]) -> None:
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        alive = {p for p in seen if _running(p)}
        if not alive:
            return
        time.sleep(0.1)
    pytest.fail(f"left running: {[(p, _cmdline(p)[:80]) for p in alive]}")


# -- Ctrl-C ---------------------------------------------------------------------------------


def _interrupt_pooled(args: list[str], tmp_path: Path) -> tuple[str, dict[int, str]]:
    """Ctrl-C ``ldips ARGS`` (run in an empty folder) once its two pool workers exist; check
    it exits 130 without a traceback, every process it started is gone, and it left no
    output, temporary file or pool shared-data file. Returns its stderr and the processes seen."""
    out, tmp = tmp_path / "out", tmp_path / "tmp"
    out.mkdir()
    rc, err, seen = _interrupt(args, lambda kids: len(kids) >= 2, out, tmpdir=tmp)
    assert rc == 130, err
    assert "Traceback" not in err
    _assert_all_gone(seen)
    assert list(out.iterdir()) == []  # no output, no temporary file
    assert list(tmp.glob("ldips-*")) == []  # nor the pool's shared-data file
    return err, seen


def test_ctrl_c_stops_a_pooled_run_and_writes_no_heatmap(tmp_path):
    err, seen = _interrupt_pooled(
        ["run", "--env", "soccer-attacker", ATTACKER, "--episodes", "60000", "--workers", "2",
         "--heatmap", "map.png"], tmp_path)
    assert "interrupted" in err
    assert len(seen) >= 2


def test_ctrl_c_stops_pooled_demos_and_writes_no_csv(tmp_path):
    pytest.importorskip("highway_env")
    _interrupt_pooled(
        ["demos", "--env", "highway", "--policy", PASSER, "-n", "4000", "--workers", "2", "-o", "out.csv"], tmp_path)


def test_ctrl_c_stops_a_pooled_synthesis_and_writes_no_program(tmp_path):
    # The passer's header alone: its Follow transitions' folds are grown by the pool
    # (the table is above PARALLEL_CELLS); ready once the two workers exist.
    err, seen = _interrupt_pooled(
        ["synth", str(SK / "passer.asp"), str(ROOT / "demos/passer.csv"), "--workers", "2", "-o", "p.asp",
         "--report", "r.json"], tmp_path)
    assert "interrupted" in err
    assert len(seen) >= 2


RAY_RUN = ["run", "--env", "soccer-attacker", ATTACKER, "--episodes", "60000", "--executor", "ray",
           "--workers", "2", "--heatmap", "map.png"]


def test_ctrl_c_stops_a_ray_run_and_its_ray_instance(tmp_path):
    pytest.importorskip("ray", reason="Ray is not installed here (pip install 'ldips[ray]')")
    tag = f"ray-run-{os.getpid()}-{time.monotonic_ns()}"
    # Ready once Ray's actors (process title ray::_Worker) are working.
    rc, err, seen = _interrupt(RAY_RUN, lambda kids: sum("_Worker" in _cmdline(p) for p in kids) >= 2, tmp_path,
                               tag=tag)
    assert rc == 130, err
    assert "Traceback" not in err
    assert any("raylet" in cmd for cmd in seen.values()), seen  # Ray's own processes were seen
    _assert_all_gone(set(seen) | _tagged(tag))
    _assert_all_gone(_tagged(tag))  # nothing the run started, reparented or not
    assert list(tmp_path.iterdir()) == []


def test_ctrl_c_while_ray_starts_stops_it_all(tmp_path):
    """Interrupted inside ray.init, as the raylet's agents start (left running with nobody to stop
    them when ray.init is cut short)."""
    pytest.importorskip("ray", reason="Ray is not installed here (pip install 'ldips[ray]')")
    tag = f"ray-start-{os.getpid()}-{time.monotonic_ns()}"
    rc, err, seen = _interrupt(RAY_RUN, lambda kids: any("Agent" in _cmdline(p) for p in kids), tmp_path,
                               settle=0.0, tag=tag)
    assert rc == 130, err
    assert "Traceback" not in err
    assert any("Agent" in cmd for cmd in seen.values()), seen
    _assert_all_gone(set(seen) | _tagged(tag))
    _assert_all_gone(_tagged(tag))
    assert list(tmp_path.iterdir()) == []


# -- missing extras ---------------------------------------------------------------------------

BLOCKED = """
import sys
for name in {blocked!r}:
    sys.modules[name] = None   # `import name` now raises ImportError
from ldips.cli import main
main({args!r})
"""


def _run_blocked(blocked: list[str], args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    code = BLOCKED.format(blocked=blocked, args=args)
    return subprocess.run([sys.executable, "-c", code], cwd=cwd, env=_env(), capture_output=True, text=True,
                          timeout=120)


@pytest.mark.parametrize(
    "blocked, args, extra",
    [
        (["highway_env"], ["run", "--env", "highway", PASSER, "--episodes", "2"], "sim"),
        (["gymnasium"], ["demos", "--env", "highway", "--policy", PASSER, "-n", "2", "-o", "out.csv"], "sim"),
        (["matplotlib"], ["run", "--env", "soccer-attacker", ATTACKER, "--episodes", "5", "--heatmap", "h.png"],
         "sim"),
        (["matplotlib"], ["run", "--env", "soccer-attacker", ATTACKER, "--episodes", "5", "--render", "r.gif"], "sim"),
        (["ray"], ["run", "--env", "soccer-attacker", ATTACKER, "--episodes", "5", "--executor", "ray"], "ray"),
        (["ray"], ["demos", "--env", "soccer-attacker", "--policy", ATTACKER, "-n", "2", "-o", "out.csv",
                   "--executor", "ray"], "ray"),
    ],
)
def test_a_missing_extra_is_one_line_and_exit_2(tmp_path, blocked, args, extra):
    proc = _run_blocked(blocked, args, tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("ldips: error:") and f"pip install 'ldips[{extra}]'" in lines[0]
    assert list(tmp_path.iterdir()) == []  # nothing written


# -- options ------------------------------------------------------------------------------------


def test_workers_default_to_every_usable_core():
    res = CliRunner().invoke(main, ["run", "--env", "soccer-deflector", str(SK / "deflector_ref.asp"),
                                    "--episodes", "20", "--format", "json"])
    assert res.exit_code == 0, res.output
    obj = json.loads(res.stdout)
    assert obj["workers"] == len(os.sched_getaffinity(0)) and obj["executor"] == "local"
    one = json.loads(CliRunner().invoke(main, ["run", "--env", "soccer-deflector", str(SK / "deflector_ref.asp"),
                                               "--episodes", "20", "--workers", "1", "--format", "json"]).stdout)
    assert one["workers"] == 1
    assert one["outcomes"] == obj["outcomes"] and one["outcome_digest"] == obj["outcome_digest"]


def test_address_without_ray_is_a_usage_error():
    res = CliRunner().invoke(main, ["run", "--env", "soccer-attacker", ATTACKER, "--episodes", "3",
                                    "--address", "127.0.0.1:6379"])
    assert res.exit_code == 2 and "--address is for --executor ray" in res.output


def test_an_address_where_no_cluster_runs_is_exit_2_at_once(tmp_path):
    pytest.importorskip("ray", reason="Ray is not installed here (pip install 'ldips[ray]')")
    with socket.socket() as s:  # a loopback port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    began = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "ldips", "run", "--env", "soccer-attacker", ATTACKER,
                           "--episodes", "3", "--executor", "ray", "--address", f"127.0.0.1:{port}"],
                          cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert f"cannot join the Ray cluster at 127.0.0.1:{port}" in proc.stderr and "Traceback" not in proc.stderr
    assert time.monotonic() - began < 30


def test_demos_physics_is_checked_like_run(tmp_path):
    res = CliRunner().invoke(main, ["demos", "--env", "soccer-attacker", "--policy", ATTACKER, "-n", "1",
                                    "-o", str(tmp_path / "d.csv"), "--physics", "moon"])
    assert res.exit_code == 2 and "Traceback" not in res.output
    assert not (tmp_path / "d.csv").exists()


def test_ray_is_imported_only_by_the_ray_executor():
    code = ("import sys; import ldips.cli, ldips.infra.executor, ldips.envs.soccer.task, ldips.envs.highway.task\n"
            "from ldips.infra.executor import LocalExecutor\n"
            "from ldips.envs.soccer.task import AttackerTask, AttackerRule\n"
            "with LocalExecutor(2) as ex:\n"
            "    AttackerTask().run(AttackerRule(), 4, 0, executor=ex, batch_size=2)\n"
            "print(sorted(m for m in ('ray', 'highway_env', 'matplotlib') if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=_env())
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


# -- SIGTERM (issue 22 item 7) ---------------------------------------------------------------


def test_sigterm_ends_the_pool_workers_with_the_parent(tmp_path):
    """``kill PID`` of a pooled ``ldips demos``: the parent unwinds (workers terminated, no
    output or temporary file left), then ends by SIGTERM as its sender expects; no worker
    outlives it by a second."""
    out = tmp_path / "out"
    out.mkdir()
    proc = subprocess.Popen([sys.executable, "-m", "ldips", "demos", "--env", "soccer-attacker", "--policy", ATTACKER,
                             "-n", "3000", "--workers", "2", "-o", "d.csv"], cwd=out, env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # 240 s: the passer synthesis reaches its pool after L1 and the feature bank, which took
        # over 90 s on a machine loaded 6 deep (the suite on 2 xdist workers beside other jobs)
        deadline = time.monotonic() + 240
        kids: set[int] = set()
        while time.monotonic() < deadline and proc.poll() is None and len(kids) < 2:
            kids = _descendants(proc.pid)
            time.sleep(0.05)
        time.sleep(0.5)
        kids |= _descendants(proc.pid)
        assert proc.poll() is None and len(kids) >= 2, "finished before it could be terminated"
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
        gone_by = time.monotonic() + 1.0
        while time.monotonic() < gone_by and any(_running(k) for k in kids):
            time.sleep(0.05)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == -signal.SIGTERM, err
    assert "Traceback" not in err, err
    assert [k for k in kids if _running(k)] == [], "a worker outlived the parent by a second"
    assert list(out.iterdir()) == []
