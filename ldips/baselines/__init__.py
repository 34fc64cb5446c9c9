"""Learned baselines that play the same tasks as programs: an LSTM and decision trees.

Stage: baselines. Takes demonstrations (:class:`ldips.data.demos.Demos`, the
same CSVs LDIPS synthesizes from) and the header they were read against
(:class:`ldips.lang.checker.Header`). Returns task policies — callables with the
:data:`~ldips.envs.base.BatchPolicy` signature (trees) or the per-episode
``StatefulPolicy`` protocol (the LSTM) — and a training report each.

* :mod:`ldips.baselines.data` — inputs flattened to columns, episodes, the
  held-out split (numpy only).
* :mod:`ldips.baselines.lstm` — :func:`train_lstm`, :class:`LSTMPolicy`
  (PyTorch to train; numpy to run, so workers need no torch).
* :mod:`ldips.baselines.tree` — :func:`train_tree`, :class:`TreePolicy`
  (scikit-learn to train, on raw inputs or on LDIPS's feature bank; numpy
  to run).
* :mod:`ldips.baselines.episodes` — running a policy through the task's
  episode runner, stateful or not.

torch and scikit-learn are optional (``pip install 'ldips[baselines]'``)
and imported only when a baseline is trained; :func:`unavailable` says
why one cannot be.
"""

from __future__ import annotations

import importlib.util

from ldips.errors import LdipsError

#: The extra that installs what the baselines need.
EXTRA = "ldips[baselines]"

_NEEDS = {"lstm": ("torch",), "tree": ("sklearn",)}
_PIP_NAME = {"torch": "torch==2.13.0", "sklearn": "scikit-learn"}


class BaselineUnavailable(LdipsError):
    """A baseline's library is not installed; the message says which and how to get it."""


def unavailable(kind: str) -> str | None:
    """Why baseline ``kind`` ("lstm" or "tree") cannot be trained here, or None if it can."""
    missing = [m for m in _NEEDS[kind] if importlib.util.find_spec(m) is None]
    if not missing:
        return None
    names = ", ".join(_PIP_NAME[m] for m in missing)
    return f"{names} not installed (pip install '{EXTRA}')"


def require(kind: str) -> None:
    reason = unavailable(kind)
    if reason is not None:
        raise BaselineUnavailable(f"the {kind} baseline needs {reason}")


__all__ = ["EXTRA", "BaselineUnavailable", "require", "unavailable"]
