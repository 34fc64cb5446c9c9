"""`ldips run` and `ldips demos` end to end through the CLI."""

from __future__ import annotations

import json

from click.testing import CliRunner

from ldips.cli import main
from conftest import ROOT

SK = ROOT / "sketches"


def test_run_json_has_the_contract_keys():
    res = CliRunner().invoke(main, ["run", "--env", "soccer-attacker", str(SK / "attacker_ref.asp"),
                                    "--episodes", "30", "--seed", "3", "--format", "json"])
    assert res.exit_code == 0, res.output
    obj = json.loads(res.stdout)
    assert {"env", "episodes", "seed", "success_rate", "ci95", "timeout_rate"} <= set(obj)
    assert obj["episodes"] == 30 and obj["seed"] == 3
    low, high = obj["ci95"]
    assert 0 <= low <= obj["success_rate"] <= high <= 1
    total = sum(v for k, v in obj.items() if k.endswith("_rate") and k != "success_rate") + obj["success_rate"]
    assert abs(total - 1) < 1e-9


def test_run_highway_json(tmp_path):
    res = CliRunner().invoke(main, ["run", "--env", "highway", str(SK / "passer_ref.asp"), "--episodes", "3",
                                    "--format", "json"])
    assert res.exit_code == 0, res.output
    obj = json.loads(res.stdout)
    assert {"success_rate", "crash_rate", "timeout_rate", "ci95"} <= set(obj)
    # The first three standard-test-set problems: the reference passes all three.
    assert obj["outcomes"] == {"success": 3, "crash": 0, "timeout": 0} and obj["success_rate"] == 1.0


def test_demos_then_synth_then_check(tmp_path):
    runner = CliRunner()
    out = tmp_path / "d.csv"
    res = runner.invoke(main, ["demos", "--env", "soccer-deflector", "--policy", str(SK / "deflector_ref.asp"),
                               "-n", "3", "-o", str(out)])
    assert res.exit_code == 0, res.output
    head = out.read_text().splitlines()[0]
    assert head.startswith("episode,t[s],start,next,") and "p_b.x[m]" in head
    res = runner.invoke(main, ["synth", str(SK / "deflector.asp"), str(out), "-o", str(tmp_path / "p.asp")])
    # Three recorded trajectories of the reference are enough to agree with every row (not exit 3).
    assert res.exit_code == 0, res.output
    assert "training accuracy 1.0000" in res.stderr
    assert runner.invoke(main, ["check", str(tmp_path / "p.asp")]).exit_code == 0
    # an existing file is not replaced without --force
    again = runner.invoke(main, ["demos", "--env", "soccer-deflector", "--policy", str(SK / "deflector_ref.asp"),
                                 "-n", "1", "-o", str(out)])
    assert again.exit_code == 2


def test_a_program_for_another_task_is_a_located_error():
    res = CliRunner().invoke(main, ["run", "--env", "highway", str(SK / "attacker_ref.asp"), "--episodes", "1"])
    assert res.exit_code == 1
    assert "attacker_ref.asp:4:1: error[E600]" in res.output


def test_unknown_physics_profile_is_a_usage_error():
    res = CliRunner().invoke(main, ["run", "--env", "soccer-attacker", str(SK / "attacker_ref.asp"), "--physics", "moon"])
    assert res.exit_code == 2 and "Traceback" not in res.output


def test_sketches_are_not_run():
    res = CliRunner().invoke(main, ["run", "--env", "soccer-attacker", str(SK / "attacker.asp")])
    assert res.exit_code == 1 and "E304" in res.output
