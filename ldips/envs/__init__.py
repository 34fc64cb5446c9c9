"""Simulated tasks, looked up by their ``--env`` name.

Tasks are imported lazily: the soccer simulator needs only numpy, the
highway tasks pull in highway-env and gymnasium, and neither should slow
down ``ldips check``.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the registry is read without numpy (``ldips --help``, ``--env`` choices)
    from ldips.envs.base import Task

#: ``--env`` name -> "module:factory" (a zero-argument callable returning a Task).
REGISTRY: dict[str, str] = {
    "soccer-attacker": "ldips.envs.soccer.task:AttackerTask",
    "soccer-deflector": "ldips.envs.soccer.task:DeflectorTask",
    "highway": "ldips.envs.highway.task:PasserTask",
    "highway-twoway": "ldips.envs.highway.task:TwoWayPasserTask",
    "highway-merge": "ldips.envs.highway.merge:MergeTask",
}


def names() -> list[str]:
    return list(REGISTRY)


def get_task(name: str) -> Task:
    """The task registered under ``name``; KeyError if there is none."""
    module_name, _, attr = REGISTRY[name].partition(":")
    module = importlib.import_module(module_name)
    return getattr(module, attr)()
