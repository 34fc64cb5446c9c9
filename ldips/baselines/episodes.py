"""Running any task policy — a program, a tree, an LSTM — through the task's episode runner.

Stage: task runner adapter. Takes a task (:func:`ldips.envs.get_task`), a
policy (a :data:`~ldips.envs.base.BatchPolicy`, or a
:class:`~ldips.envs.base.StatefulPolicy` with per-episode memory), an
episode count and a seed.
Returns: what the task's own ``run`` / ``heatmap`` return — a
:class:`~ldips.envs.base.RunResult`, or the attacker's success rate per
ball start cell.

Every policy goes through ``task.run`` / ``task.heatmap``, the episode
runner programs use; the only thing added here is the check that a policy
naming its actions decides among the task's.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ldips.envs.base import EpisodesDone, RunResult, Task


def is_stateful(policy: object) -> bool:
    """Does ``policy`` keep per-episode memory (has ``reset``)?"""
    return callable(getattr(policy, "reset", None))


def check_actions(policy: object, task: Task) -> None:
    """ValueError unless a policy that names its actions names the task's, in order."""
    actions = getattr(policy, "actions", None)
    if actions is not None and tuple(actions) != tuple(task.actions):
        raise ValueError(f"the policy decides among {', '.join(actions)}; "
                         f"the {task.name} task's actions are {', '.join(task.actions)}")


def run(task: Task, policy: Any, episodes: int, seed: int, *, workers: int = 1, executor: Any = None,
        physics: str | None = None, progress: EpisodesDone | None = None) -> RunResult:
    """``task.run`` for any policy, after :func:`check_actions` (``executor``: who
    runs the episodes, else a local pool of ``workers``)."""
    check_actions(policy, task)
    return task.run(policy, episodes, seed, workers=workers, executor=executor, physics=physics, progress=progress)


def heatmap(task: Task, policy: Any, path: str, *, episodes: int, seed: int, workers: int = 1, executor: Any = None,
            physics: str | None = None, progress: EpisodesDone | None = None) -> np.ndarray:
    """``task.heatmap`` (attacker only) for any policy: success rate per ball start cell."""
    check_actions(policy, task)
    return task.heatmap(policy, path, episodes=episodes, seed=seed, workers=workers,
                        executor=executor, physics=physics, progress=progress)
