"""The braking task (``--env braking``): its reference, its stochastic demonstrator, and the CLI."""

from __future__ import annotations

import numpy as np
from conftest import ROOT, run_cli

from ldips.api import policy_for_task, run_task
from ldips.envs.braking.task import BRAKE, BRAKE_RATIO, CRUISE, REFERENCE, BrakingTask, Demonstrator, draws
from ldips.lang.checker import check
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.parser import parse_text
from ldips.lang.interp import decide_all


def _states(k: int, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    vel = rng.uniform(5, 15, k)
    dec = rng.uniform(2, 5, k)
    target = rng.uniform(40, 150, k)
    ratio = rng.uniform(0.4, 0.7, k)  # (target - pos) decMax / vel^2 around the boundary
    return {"pos": target - ratio * vel**2 / dec, "vel": vel, "target": target, "decMax": dec,
            "vMax": np.full(k, 16.0), "clock": rng.integers(0, 1000, k) * 0.05, "lat": np.zeros(k)}


def test_the_bundled_reference_is_the_tasks_reference_text() -> None:
    assert (ROOT / "sketches" / "braking_ref.asp").read_text() == REFERENCE


def test_the_demonstrator_without_spread_is_the_reference_and_with_it_switches_near_the_boundary() -> None:
    diags = Diagnostics()
    ref = check(parse_text(REFERENCE), "<ref>", diags)
    assert ref is not None, diags.items
    s = _states(20_000, 1)
    start = np.zeros(20_000, dtype=np.int64)  # Accelerate
    ratio = (s["target"] - s["pos"]) * s["decMax"] / s["vel"] ** 2
    exact = Demonstrator(brake_spread=0.0, cruise_spread_mps=0.0)(start, s)
    assert np.array_equal(exact, decide_all(ref.file.policy, ref.header.actions, s, start))
    noisy = Demonstrator(brake_spread=0.02, seed=3)(start, s)
    braked = noisy == BRAKE
    # far from the boundary as the rule; within it, about the logistic's share either side
    assert braked[ratio < BRAKE_RATIO - 0.15].all() and not braked[ratio > BRAKE_RATIO + 0.15].any()
    just_below = (ratio > BRAKE_RATIO - 0.02) & (ratio < BRAKE_RATIO)
    just_above = (ratio > BRAKE_RATIO) & (ratio < BRAKE_RATIO + 0.02)
    assert 0.5 < braked[just_below].mean() < 0.8 and 0.2 < braked[just_above].mean() < 0.5
    # kept as the reference keeps them
    assert (Demonstrator(seed=3)(np.full(20_000, BRAKE), s) == BRAKE).all()
    assert set(np.unique(Demonstrator(seed=3)(np.full(20_000, CRUISE), s))) <= {CRUISE, BRAKE}


def test_the_demonstrators_draws_are_a_function_of_the_problem_and_step_alone() -> None:
    s = _states(500, 2)
    order = np.random.default_rng(0).permutation(500)
    shuffled = {k: v[order] for k, v in s.items()}
    assert np.array_equal(draws(s, 7, 1)[order], draws(shuffled, 7, 1))
    assert not np.array_equal(draws(s, 7, 1), draws(s, 8, 1))  # another seed, other draws
    assert not np.array_equal(draws(s, 7, 1), draws(s, 7, 2))  # streams apart
    later = {**s, "clock": s["clock"] + 0.05}
    assert np.mean(draws(s, 7, 1) == draws(later, 7, 1)) < 0.01


def test_the_reference_succeeds_and_the_demonstrator_nearly_as_often() -> None:
    task = BrakingTask()
    diags = Diagnostics()
    ref = check(parse_text(REFERENCE), "<ref>", diags)
    assert ref is not None
    reference = run_task(task, policy_for_task(ref, task), 300, 0).rate("success")
    person = run_task(task, Demonstrator(brake_spread=0.02, seed=1), 300, 0).rate("success")
    lazy = run_task(task, Demonstrator(brake_ratio=0.3, brake_spread=0.0), 300, 0).rate("success")
    assert reference > 0.95 and reference - 0.05 < person <= reference + 0.02
    assert lazy < reference - 0.3  # braking late overshoots: the threshold matters


def test_cli_runs_the_reference_and_records_demonstrations(tmp_path) -> None:
    res = run_cli("run", str(ROOT / "sketches" / "braking_ref.asp"), "--env", "braking", "--episodes", "100",
                  "--workers", "1", "--format", "json")
    assert res.exit_code == 0, res.output
    out = tmp_path / "b.csv"
    res = run_cli("demos", "--env", "braking", "--policy", str(ROOT / "sketches" / "braking_ref.asp"), "-n", "3",
                  "-o", str(out), "--workers", "1")
    assert res.exit_code == 0, res.output
    assert run_cli("check", str(ROOT / "sketches" / "braking_ref.asp"), str(out)).exit_code == 0
    assert out.read_text().count("\n") > 100
