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
