"""The command-line edges of issue 22, each as it was reported: negative seeds, a closed
pipe, outputs probed before the work, interrupted runs, hints in CSV messages."""

from __future__ import annotations

import json

import pytest

from conftest import ROOT, reaped, run_cli

KICK = ROOT / "sketches" / "kick.asp"
KICK_HEADER = ROOT / "sketches" / "kick_header.asp"
KICK_CSV = ROOT / "demos" / "kick.csv"
ATTACKER = ROOT / "sketches" / "attacker_ref.asp"


# -- item 1: seeds --------------------------------------------------------------------------
@pytest.mark.parametrize("args", [
    ["run", "--env", "soccer-attacker", str(ATTACKER), "--episodes", "5", "--seed", "-1"],
    ["demos", "--env", "soccer-attacker", "--policy", str(ATTACKER), "-n", "2", "-o", "-", "--seed", "-5"],
    ["synth", str(KICK_HEADER), str(KICK_CSV), "--seed", "-1"],
    ["synth", str(KICK), str(KICK_CSV), "--holdout", "0.2", "--seed", "-1"],
], ids=["run", "demos", "synth", "holdout"])
def test_negative_seed_is_a_usage_error_naming_seed(args: list[str]) -> None:
    result = run_cli(*args)
    assert result.exit_code == 2
    assert "'--seed'" in result.stderr and "Traceback" not in result.stderr
    obj = json.loads(run_cli(*args, "--format", "json").stdout)
    assert obj["ok"] is False and obj["exit_code"] == 2 and "--seed" in obj["error"]


def test_run_task_refuses_a_negative_seed() -> None:
    from ldips import api

    task = api.get_task("soccer-attacker")
    policy = api.policy_for_task(ATTACKER, task)
    with pytest.raises(api.UsageError, match="seed -1"):
        api.run_task(task, policy, 2, seed=-1)
    with pytest.raises(api.UsageError, match="seed -1"):
        api.record_demos(task, policy, 2, seed=-1)


# -- item 2: a closed pipe -------------------------------------------------------------------
@pytest.mark.parametrize("stream", ["stdout", "stderr"])
def test_a_closed_pipe_ends_quietly(stream: str) -> None:
    """``ldips synth … | head -1``: the reader is gone before ldips writes (its end of
    the pipe is closed at once), so every write fails: no message, exit 0."""
    import os
    import subprocess
    import sys

    read, write = os.pipe()
    os.close(read)
    other = subprocess.PIPE
    args = [sys.executable, "-m", "ldips", "synth", str(KICK), str(KICK_CSV)]
    proc = subprocess.run(args, stdout=write if stream == "stdout" else other,
                          stderr=write if stream == "stderr" else other, timeout=120)
    os.close(write)
    left = proc.stderr if stream == "stdout" else proc.stdout
    assert b"Broken pipe" not in left and b"Exception ignored" not in left and b"Traceback" not in left, left
    assert proc.returncode == 0


# -- item 5: an interrupted run is not "(done)" -------------------------------------------------
@pytest.mark.parametrize("error, ends", [(None, "(done)"), (KeyboardInterrupt, "(interrupted)"),
                                         (MemoryError, "(stopped)")])
def test_progress_says_how_the_work_ended(error: type[BaseException] | None, ends: str) -> None:
    import io

    from ldips.infra.progress import Progress

    stream = io.StringIO()
    try:
        with Progress("ldips synth", 10, stream=stream, tty=False, every_s=0.0) as progress:
            progress.advance(3)
            if error is not None:
                raise error
    except (KeyboardInterrupt, MemoryError):
        pass
    last = stream.getvalue().splitlines()[-1]
    assert last.endswith(ends) and "3" in last
    assert ("(done)" in stream.getvalue()) == (error is None)


# -- item 4: outputs probed before the work ------------------------------------------------------
@pytest.mark.skipif(not __import__("os").path.isdir("/proc/self"), reason="needs Linux's /proc")
def test_an_output_folder_that_refuses_files_is_found_before_synthesis(monkeypatch: pytest.MonkeyPatch) -> None:
    from ldips import api

    def never(*args: object, **kwargs: object) -> None:
        raise AssertionError("synthesis ran before the output was probed")

    monkeypatch.setattr(api, "synthesize", never)
    for option in ("-o", "--report"):
        result = run_cli("synth", str(KICK), str(KICK_CSV), option, "/proc/x.json" if option == "--report"
                         else "/proc/x.asp")
        assert result.exit_code == 2
        assert f"{option} /proc/x." in result.stderr and "cannot create a file in folder /proc" in result.stderr


def test_probe_leaves_nothing_behind(tmp_path) -> None:
    from ldips.infra.files import check_output

    check_output(str(tmp_path / "out.asp"), "-o")
    assert list(tmp_path.iterdir()) == []


# -- item 10: messages that say more ----------------------------------------------------------------
def test_demos_to_stdout_says_standard_output() -> None:
    result = run_cli("demos", "--env", "soccer-attacker", "--policy", str(ATTACKER), "-n", "1", "-o", "-",
                     "--workers", "1", "--quiet")
    assert result.exit_code == 0
    assert "wrote -" not in result.stderr and "to standard output" in result.stderr
    assert result.stdout.startswith("episode,")


SKETCH = "actions Go, Stop\ninput d : num m\nif start == Go && d < ?x: Stop\nelse: Go\n"


@pytest.mark.parametrize("csv_text, code, line, column, note", [
    ("start;next;d[m]\nGo;Stop;1.5\n", "E410", 1, 1, "holds semicolons and no comma"),
    ("start\tnext\td[m]\nGo\tStop\t1.5\n", "E410", 1, 1, "holds tabs and no comma"),
    ("start,next,d[m]\nGo,Stop,1,5\nStop,Stop,2.5\n", "E406", 2, 1, "a decimal comma?"),
    ("start,next,δ[m]\nGo,Stop,1.5\n", "E410", 1, 12, "names are ASCII"),
], ids=["semicolon", "tab", "decimal-comma", "non-ascii"])
def test_csv_hints_keep_code_and_place(tmp_path, csv_text: str, code: str, line: int, column: int,
                                       note: str) -> None:
    sketch, csv = tmp_path / "s.asp", tmp_path / "d.csv"
    sketch.write_text(SKETCH)
    csv.write_text(csv_text)
    obj = json.loads(run_cli("synth", "--format", "json", str(sketch), str(csv)).stdout)
    first = obj["diagnostics"][0]
    assert (first["code"], first["line"], first["column"]) == (code, line, column)
    assert any(note in n for n in first["notes"]), first
    text = run_cli("synth", str(sketch), str(csv)).stderr
    assert f"  note: " in text and note in text


def test_non_ascii_name_in_an_asp_file(tmp_path) -> None:
    sketch = tmp_path / "s.asp"
    sketch.write_text(SKETCH.replace("d ", "δ "))
    obj = json.loads(run_cli("check", "--format", "json", str(sketch)).stdout)
    first = obj["diagnostics"][0]
    assert (first["code"], first["line"], first["column"]) == ("E100", 2, 7)
    assert any("names are ASCII" in n for n in first["notes"])


def test_swapped_arguments_are_named() -> None:
    program = ROOT / "sketches" / "kick_program.asp"
    obj = json.loads(run_cli("eval", "--format", "json", str(KICK_CSV), str(program)).stdout)
    first = obj["diagnostics"][0]
    assert (first["code"], first["file"], first["line"], first["column"]) == ("E100", str(KICK_CSV), 1, 1)
    assert any("arguments swapped" in n for n in first["notes"])
    obj = json.loads(run_cli("eval", "--format", "json", str(program), str(program)).stdout)
    first = obj["diagnostics"][0]
    assert (first["code"], first["file"], first["line"]) == ("E410", str(program), 1)
    assert any("arguments swapped" in n for n in first["notes"])
    # a correct pair gets no such note
    ok = json.loads(run_cli("eval", "--format", "json", str(program), str(KICK_CSV)).stdout)
    assert all(not d["notes"] for d in ok["diagnostics"])


# -- item 8: "0 scalar" explained ----------------------------------------------------------------
def test_no_varying_feature_is_explained(tmp_path) -> None:
    header, csv = tmp_path / "h.asp", tmp_path / "d.csv"
    header.write_text("actions Go, Stop\ninput d : num m\ninput v : num m/s\n")
    csv.write_text("start,next,d[m],v[m/s]\nGo,Stop,1,2\nGo,Go,1,2\nStop,Stop,1,2\nGo,Stop,1,2\nGo,Go,1,2\n")
    err = run_cli("synth", "--min-accuracy", "0", str(header), str(csv)).stderr
    assert "0 scalar (no number feature varies on these rows)" in err
    err = run_cli("synth", "--quiet", str(KICK), str(KICK_CSV)).stderr
    assert "scalar (no number" not in err


# -- item 3: episodes stream ------------------------------------------------------------------
def test_an_absurd_episode_count_runs_in_little_memory_and_stops_on_ctrl_c() -> None:
    """``--episodes 10^12`` under a 1.5 GB address-space limit: progress lines come (the first
    after progress.EVERY_S) and Ctrl-C ends it with 130, never "out of memory" (before
    streaming: the batch list and every problem were built first, and that ran out)."""
    import resource
    import signal
    import subprocess
    import sys
    import time

    def limited() -> None:
        signal.signal(signal.SIGINT, signal.SIG_DFL)  # as a terminal's Ctrl-C finds it
        resource.setrlimit(resource.RLIMIT_AS, (1_500_000_000, 1_500_000_000))

    proc = subprocess.Popen([sys.executable, "-m", "ldips", "run", "--env", "soccer-attacker", str(ATTACKER),
                             "--episodes", str(10**12), "--workers", "1"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=limited)
    with reaped(proc):
        assert proc.stderr is not None
        first = proc.stderr.readline()  # blocks until the first progress line (or the end)
        assert "/1,000,000,000,000 episodes" in first, first
        time.sleep(0.5)
        assert proc.poll() is None
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "ldips: interrupted" in err and "memory" not in err and "Traceback" not in err


def test_out_of_memory_gives_synths_advice_only_to_synth(monkeypatch: pytest.MonkeyPatch) -> None:
    from ldips import api

    def exhausted(*args: object, **kwargs: object) -> None:
        raise MemoryError

    monkeypatch.setattr(api, "run_task", exhausted)
    result = run_cli("run", "--env", "soccer-attacker", str(ATTACKER), "--episodes", "5")
    assert result.exit_code == 1 and result.stderr.strip() == "ldips: error: out of memory"


# -- item 9: which episode --render draws --------------------------------------------------------
@pytest.mark.parametrize("choice", ["first-failure", "first-success", "7"])
def test_render_episode_draws_the_episode_chosen(tmp_path, monkeypatch: pytest.MonkeyPatch, choice: str) -> None:
    import numpy as np

    import ldips.envs.soccer.render as drawing
    from ldips import api
    from ldips.envs.soccer.task import SUCCESS

    titles: list[str] = []
    monkeypatch.setattr(drawing, "render_episode", lambda *a, title, **k: (titles.append(title),
                                                                          open(a[4], "wb").close()))
    png = tmp_path / "ep.png"
    result = run_cli("run", "--env", "soccer-attacker", str(ATTACKER), "--episodes", "40", "--seed", "3",
                     "--render", str(png), "--render-episode", choice, "--format", "json")
    assert result.exit_code == 0, result.output
    task = api.get_task("soccer-attacker")
    eps = task.run_episodes(api.policy_for_task(ATTACKER, task), 40, 3)
    want = {"first-failure": int(np.flatnonzero(eps.outcome != SUCCESS)[0]),
            "first-success": int(np.flatnonzero(eps.outcome == SUCCESS)[0]), "7": 7}[choice]
    assert json.loads(result.stdout)["render_episode"] == want and png.exists()
    # The picture is of that episode: its outcome and end time as the run had them.
    assert f"episode {want}  {task.outcomes[eps.outcome[want]]} at {eps.end_s[want]:.2f} s" in titles[0], titles


@pytest.mark.parametrize("args, says", [
    (["--render-episode", "40"], "episodes 0 to 39"),
    (["--render-episode", "last"], "first-failure, first-success"),
    (["--render-episode", "-1"], "episodes 0 to 39"),
])
def test_render_episode_that_cannot_be_is_refused_before_the_run(tmp_path, args: list[str], says: str) -> None:
    result = run_cli("run", "--env", "soccer-attacker", str(ATTACKER), "--episodes", "40",
                     "--render", str(tmp_path / "x.png"), *args)
    assert result.exit_code == 2 and says in result.stderr, result.stderr
    assert not (tmp_path / "x.png").exists()


def test_render_episode_needs_render() -> None:
    result = run_cli("run", "--env", "soccer-attacker", str(ATTACKER), "--episodes", "4", "--render-episode", "1")
    assert result.exit_code == 2 and "give --render too" in result.stderr


def test_no_failure_to_draw_keeps_the_results_and_says_so(tmp_path, monkeypatch: pytest.MonkeyPatch) -> None:
    from ldips import api
    from ldips.envs.base import RunResult

    won = RunResult("soccer-attacker", 6, 0, {"success": 6, "out": 0, "own_goal": 0, "timeout": 0, "no_touch": 0},
                    0.1, {}, {"success": 0})
    monkeypatch.setattr(api, "run_task", lambda *a, **k: won)
    png = tmp_path / "x.png"
    args = ["run", "--env", "soccer-attacker", str(ATTACKER), "--episodes", "6", "--render", str(png),
            "--render-episode", "first-failure"]
    text = run_cli(*args)
    assert text.exit_code == 2 and "success 1.0000" in text.stdout
    assert "none of the 6 episodes failed; nothing drawn" in text.stderr and not png.exists()
    obj = json.loads(run_cli(*args, "--format", "json").stdout)
    assert obj["ok"] is False and obj["exit_code"] == 2 and obj["success_rate"] == 1.0
    assert obj["render_episode"] is None and "none of the 6 episodes failed" in obj["error"]
