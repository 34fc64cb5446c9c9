"""The observation model of a checked header: what each action's commands look like.

Takes: a :class:`ldips.lang.checker.Checked` file with ``observe``/``motor`` lines
(docs/language.md#observation-model) and the rows' input columns.
Returns: :class:`ObservationModel` (the commands, their units, one rule per
action and command) and, from it, the per-row expected commands and the log
emission densities log p(commands | action) as (n, A) arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ldips.lang import nodes as n
from ldips.lang.checker import Checked
from ldips.lang.dims import Dim
from ldips.lang.interp import Values, values
from ldips.lang.units import read_unit

_LOG_SQRT_2PI = 0.5 * np.log(2 * np.pi)


@dataclass(frozen=True)
class ObservationModel:
    actions: tuple[str, ...]
    #: (name, dimension) of each observed command, in declaration order.
    commands: tuple[tuple[str, Dim], ...]
    #: rules[a][c]: the motor rule of action a for command c (indices into the tuples above).
    rules: tuple[tuple[n.MotorDecl, ...], ...]
    #: SI per unit of each command's declared unit (1 for SI units; 1/3.6 for km/h): the
    #: columns are read into SI, so a rule's numbers written in the command's unit are scaled
    scales: tuple[float, ...]
    #: each command's unit as declared ("" for none), for pictures
    units: tuple[str, ...]

    @property
    def command_names(self) -> tuple[str, ...]:
        return tuple(c for c, _ in self.commands)

    def means(self, env: Values, rows: int) -> np.ndarray:
        """float64 (n, A, C): each action's expected commands on every row."""
        start = np.zeros(rows, dtype=np.int64)
        out = np.empty((rows, len(self.actions), len(self.commands)))
        for i, per in enumerate(self.rules):
            for j, rule in enumerate(per):
                with np.errstate(all="ignore"):
                    out[:, i, j] = np.broadcast_to(values(rule.mean, env, start, self.actions), (rows,))
                # the inputs are SI; a mean of numbers alone (`2.5`, `-1`) is in the command's unit
                if not any(isinstance(x, n.Name) for x in n.walk(rule.mean)):
                    out[:, i, j] *= self.scales[j]
        return out

    def sds(self) -> np.ndarray:
        """float64 (A, C): the standard deviations in SI (each written in its own unit, or
        the command's when it names none)."""
        return np.array([[r.sd * (read_unit(r.sd_unit).scale if r.sd_unit else self.scales[j])
                          for j, r in enumerate(per)] for per in self.rules], dtype=np.float64)

    def log_emission(self, env: Values, observed: np.ndarray) -> np.ndarray:
        """float64 (n, A): log p(the row's commands | action), a product of normal densities;
        -inf where an expected value is not finite on that row."""
        rows = observed.shape[0]
        mu = self.means(env, rows)
        sd = self.sds()[None]
        z = (observed[:, None, :] - mu) / sd
        with np.errstate(invalid="ignore"):
            logp = -0.5 * z * z - np.log(sd) - _LOG_SQRT_2PI
        logp = np.where(np.isfinite(logp), logp, -np.inf)
        return logp.sum(axis=2)


def observation_model(checked: Checked) -> ObservationModel | None:
    """The file's observation model; None when it declares no ``observe`` line.
    The checker has made sure every (action, command) pair has exactly one rule."""
    f = checked.file
    if not f.observed:
        return None
    observed = [(o.name, o.dim, o.unit) for o in f.observed if o.dim is not None]
    commands = tuple((name, dim) for name, dim, _ in observed)
    by_pair = {(m.action, m.command): m for m in f.motors}
    actions = checked.header.actions
    rules = tuple(tuple(by_pair[(a, c)] for c, _ in commands) for a in actions)
    scales = tuple(read_unit(unit).scale if unit else 1.0 for _, _, unit in observed)
    return ObservationModel(actions, commands, rules, scales, tuple(unit or "" for _, _, unit in observed))


def indistinguishable(model: ObservationModel, env: Values, rows: int) -> list[tuple[str, str]]:
    """Pairs of actions whose expected commands and noise are the same on every row
    (to 1e-9 of a standard deviation): no demonstration can tell them apart."""
    mu = model.means(env, rows)
    sd = model.sds()
    out = []
    for i in range(len(model.actions)):
        for j in range(i + 1, len(model.actions)):
            same_sd = np.allclose(sd[i], sd[j], rtol=1e-12, atol=0.0)
            gap = np.abs(mu[:, i] - mu[:, j]) / np.minimum(sd[i], sd[j])
            if same_sd and np.all(np.nan_to_num(gap, nan=0.0) <= 1e-9):
                out.append((model.actions[i], model.actions[j]))
    return out
