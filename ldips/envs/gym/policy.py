"""An ``.asp`` program as the policy of a gymnasium environment: observation in, action out.

Takes: a program (a path or its text) and, optionally, the environment's action
order (``env.unwrapped.metadata["actions"]``; default: the program's own).
Returns: :class:`Policy`, a callable from one observation of
:class:`ldips.envs.gym.env.TaskEnv` (a ``Dict`` of the inputs and ``start``) to
the action code the program decides, as ``ldips eval`` would.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ldips.lang import nodes as n
from ldips.lang.types import Bool, Type, Vec


@dataclass(frozen=True)
class Policy:
    """``policy(observation) -> action``: a program deciding on one observation."""

    policy: n.Policy
    program_actions: tuple[str, ...]
    inputs: tuple[tuple[str, Type], ...]
    env_actions: tuple[str, ...]

    @classmethod
    def load(cls, program: str | Path, actions: Sequence[str] | None = None) -> Policy:
        """The program at ``program`` (a path; ``.asp`` text also works) deciding in the
        action order ``actions`` (an environment's ``metadata["actions"]``; default the
        program's). ValueError naming the problems when it is not a valid program or
        its actions are not those."""
        from ldips import api
        from ldips.lang.diagnostics import Diagnostics

        diags = Diagnostics()
        text = str(program)
        if "\n" in text:
            checked = api.check_source(api.SourceFile("<program>", text), diags)
        else:
            checked = api.load_asp(program, diags)
        if checked is not None and not api.require_program(checked, text, diags):
            checked = None
        if checked is None or checked.file.policy is None:
            raise ValueError("; ".join(f"{d.file}:{d.span}: {d.message}" for d in diags.errors) or "not a program")
        own = checked.header.actions
        order = tuple(actions) if actions is not None else own
        if set(order) != set(own):
            raise ValueError(f"the program's actions are {', '.join(own)}; the environment's {', '.join(order)}")
        return cls(checked.file.policy, own, checked.header.inputs, order)

    def __call__(self, observation: Mapping[str, Any]) -> int:
        """The action code (in the environment's order) the program decides."""
        from ldips.lang.interp import decide_all

        env: dict[str, np.ndarray] = {}
        for name, typ in self.inputs:
            if name not in observation:
                raise KeyError(f"the observation has no input {name!r} (it has {', '.join(observation)})")
            v = observation[name]
            if isinstance(typ, Bool):
                env[name] = np.array([bool(np.asarray(v).reshape(-1)[0])])
            elif isinstance(typ, Vec):
                env[name] = np.asarray(v, dtype=np.float64).reshape(1, 2)
            else:
                env[name] = np.asarray(v, dtype=np.float64).reshape(1)
        start = self.program_actions.index(self.env_actions[int(observation["start"])])
        with np.errstate(all="ignore"):
            code = decide_all(self.policy, self.program_actions, env, np.array([start], dtype=np.int64))[0]
        return self.env_actions.index(self.program_actions[int(code)])
