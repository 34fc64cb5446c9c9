"""A program's `actions` line may list the task's actions in any order (issue 19):
any permutation gives the same decisions on every state and the same
simulated outcomes. Codes are translated both ways (task -> program for
``start``, program -> task for the decision), so only a permutation that is
not its own inverse (a cycle of three) tells a swapped translation apart."""

from __future__ import annotations

import itertools
import json
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import ROOT, SKETCHES, run_cli
from ldips import api
from ldips.envs import get_task
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.source import SourceFile

#: (reference program, task, bundled demonstrations of that task)
PROGRAMS = [("attacker_ref.asp", "soccer-attacker", "attacker.csv"),
            ("deflector_ref.asp", "soccer-deflector", "deflector.csv"),
            ("passer_ref.asp", "highway", "passer.csv")]
_ACTIONS = re.compile(r"^actions (.+)$", re.M)


def reordered(text: str, order: tuple[str, ...]) -> str:
    """The program with its `actions` line listing ``order`` (nothing else changed)."""
    (line,) = _ACTIONS.findall(text)
    assert sorted(a.strip() for a in line.split(",")) == sorted(order)
    return _ACTIONS.sub("actions " + ", ".join(order), text, count=1)


def actions_of(text: str) -> tuple[str, ...]:
    (line,) = _ACTIONS.findall(text)
    return tuple(a.strip() for a in line.split(","))


_STATES: dict[str, object] = {}


def states(stem: str, csv: str):  # noqa: ANN201 - (start codes in the task's order, inputs)
    """Every row of a task's bundled demonstrations, read against its reference program."""
    if stem not in _STATES:
        diags = Diagnostics()
        checked = api.check_source(SourceFile(stem, (SKETCHES / stem).read_text()), diags)
        assert checked is not None, diags.items
        demos, _ = api.load_demos_for(checked.header, ROOT / "demos" / csv, diags)
        assert demos is not None and not diags.has_errors, [d.message for d in diags]
        _STATES[stem] = demos
    return _STATES[stem]


def task_policy(text: str, name: str, task):  # noqa: ANN001, ANN201
    diags = Diagnostics()
    policy = api.program_for_task(SourceFile(name, text), task, diags)
    assert policy is not None, [d.message for d in diags]
    return policy


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_any_order_of_the_actions_line_gives_the_same_decisions(data):
    stem, env, csv = data.draw(st.sampled_from(PROGRAMS))
    text = (SKETCHES / stem).read_text()
    order = data.draw(st.permutations(actions_of(text)))
    task = get_task(env)
    demos = states(stem, csv)
    assert tuple(demos.actions) == tuple(task.actions)  # the demonstrations' codes are the task's
    rows = data.draw(st.lists(st.integers(0, demos.n - 1), min_size=1, max_size=200, unique=True))
    idx = np.array(sorted(rows))
    start = demos.start[idx]
    inputs = {k: v[idx] for k, v in demos.inputs.items()}
    # every start action, not only the demonstrated ones
    start = np.concatenate([start, np.arange(len(task.actions), dtype=np.int64)])
    inputs = {k: np.concatenate([v, v[: len(task.actions)] if len(v) >= len(task.actions)
                                 else np.repeat(v[:1], len(task.actions), axis=0)]) for k, v in inputs.items()}
    original = task_policy(text, stem, task)(start, inputs)
    permuted = task_policy(reordered(text, tuple(order)), f"{stem} ({', '.join(order)})", task)(start, inputs)
    assert np.array_equal(original, permuted), order
    assert original.min() >= 0 and original.max() < len(task.actions)


@pytest.mark.parametrize("stem,env", [("attacker_ref.asp", "soccer-attacker"), ("deflector_ref.asp", "soccer-deflector")])
def test_any_order_of_the_actions_line_gives_the_same_simulated_outcomes(tmp_path, stem, env):
    """``ldips run`` of every ordering of the reference's actions: the same
    outcome of every episode (digest) and the same mean goal time."""
    text = (SKETCHES / stem).read_text()
    got = {}
    for order in itertools.permutations(actions_of(text)):
        path = tmp_path / f"{'_'.join(order)}.asp"
        path.write_text(reordered(text, order))
        res = run_cli("run", "--env", env, str(path), "--episodes", "40", "--format", "json")
        assert res.exit_code == 0, res.output
        obj = json.loads(res.stdout)
        got[order] = (obj["outcome_digest"], json.dumps(obj["outcomes"], sort_keys=True), obj["mean_goal_time_s"])
    assert len(got) == 6 and len(set(got.values())) == 1, got


def test_a_program_whose_actions_are_not_the_tasks_is_refused_by_name():
    from ldips.lang.interp import ProgramPolicy

    diags = Diagnostics()
    checked = api.check_source(SourceFile("p.asp", "actions A, B\ninput x : num m\n\nif x < 1: A\nelse: B\n"), diags)
    assert checked is not None and checked.file.policy is not None
    with pytest.raises(ValueError, match=r"program and task actions differ: \['B', 'C'\]"):
        ProgramPolicy(checked.file.policy, ("A", "B"), ("A", "C"))
    with pytest.raises(ValueError, match=r"differ: \['C'\]"):
        ProgramPolicy(checked.file.policy, ("A", "B"), ("A", "B", "C"))
    assert ProgramPolicy(checked.file.policy, ("A", "B"), ("B", "A"))(
        np.array([0, 1]), {"x": np.array([0.5, 2.0])}).tolist() == [1, 0]  # B is code 0 of the task
