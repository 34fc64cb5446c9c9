"""The command-line edges of issue 22, each as it was reported: negative seeds, a closed
pipe, outputs probed before the work, interrupted runs, hints in CSV messages."""

from __future__ import annotations

import json

import pytest

from conftest import ROOT, run_cli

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
