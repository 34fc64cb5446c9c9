"""A task declares what it can do (Task.capabilities) and what it draws with; the API
reads the declarations (it probes no attribute and decides nothing by a task's name)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from conftest import ROOT
from ldips import api
from ldips.envs import REGISTRY, get_task
from ldips.envs.base import Capability, Task

METHOD = {Capability.HEATMAP: "heatmap", Capability.CORRECTIONS: "record_corrections"}


@pytest.mark.parametrize("name", list(REGISTRY))
def test_a_declared_capability_is_a_method_the_task_overrides(name: str) -> None:
    task = get_task(name)
    for cap, method in METHOD.items():
        overrides = getattr(type(task), method) is not getattr(Task, method)
        assert overrides == (cap in task.capabilities), (name, cap)


def test_the_api_and_cli_probe_no_task_attribute() -> None:
    for module in ("api.py", "cli.py"):
        tree = ast.parse((ROOT / "ldips" / module).read_text(encoding="utf-8"))
        calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)]
        assert not [c for c in calls if c.func.id == "hasattr"], module  # type: ignore[attr-defined]
        names = [n for n in ast.walk(tree) if isinstance(n, ast.Constant) and n.value == "soccer"]
        assert not names, module


def test_heatmap_and_oracle_are_refused_by_capability(tmp_path: Path) -> None:
    highway = get_task("highway")
    with pytest.raises(api.UsageError, match="--heatmap is for soccer-attacker, not highway"):
        api.check_heatmap(highway)
    api.check_heatmap(get_task("soccer-attacker"))
    assert api.supports_oracle(get_task("soccer-deflector")) and not api.supports_oracle(highway)
