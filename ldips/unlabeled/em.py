"""The EM loop: unlabeled demonstrations -> inferred actions -> a program, until the likelihood stops improving.

Takes: a checked header or sketch with an observation model, a CSV of states
and recorded commands without ``next`` (and optionally without ``start``), and
a synthesis function (the M-step: ldips synthesis on labelled demonstrations).
Returns: :class:`Learned`: the final synthesis, every row's inferred action and
posterior, and the per-iteration log-likelihood and label changes.

Initial labels come from the observation model alone (each row's most likely
action, or those of a sticky HMM over them, ``smoothed``). Each iteration then
synthesizes a program from the labels (M-step), makes it probabilistic
(:mod:`ldips.unlabeled.soft`, slopes fitted by coordinate ascent on the
likelihood), and infers each episode's actions exactly (E-step,
:mod:`ldips.unlabeled.hmm`), taking the most likely sequence (Viterbi) or each
row's most likely action (``posterior``) as the next labels. It stops when the
log-likelihood improves by less than ``TOLERANCE`` (relative), when the labels
no longer change, or after ``iterations``; the best iteration's program is kept.
Everything is deterministic.
"""

from __future__ import annotations

import csv
import io
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Generic, TypeVar

import numpy as np

from ldips.data.demos import Demos, action_column_name, load_demos
from ldips.lang import nodes as n
from ldips.lang import pretty
from ldips.lang.checker import Checked
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.header import Header
from ldips.lang.source import SourceFile, Span
from ldips.lang.types import Num
from ldips.unlabeled.hmm import Posterior, forward_backward, log_likelihood, viterbi
from ldips.unlabeled.model import ObservationModel, indistinguishable, observation_model
from ldips.unlabeled.soft import Comparison, comparisons, log_transitions

#: The slopes tried for each comparison (unitless: per spread of the comparison's margin).
SLOPES = (1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0, 2000.0, 5000.0)
INITIAL_SLOPE = 20.0
#: Relative log-likelihood gain below which the loop stops.
TOLERANCE = 1e-6
#: The smoothed initialisation's probability of keeping the running action from one row to the next.
STAY = 0.9
INITS = ("smoothed", "argmax")
DECODES = ("posterior", "viterbi")

_NAME = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)")


@dataclass(frozen=True)
class Unlabeled:
    """Demonstrations without action labels: the states (as :class:`Demos` whose
    ``start``/``next`` are placeholders: the CSV's ``start`` twice, else the first
    action), the commands, the episodes' rows."""

    demos: Demos
    model: ObservationModel
    commands: np.ndarray  # float64 (n, C), in the model's command order
    episodes: tuple[np.ndarray, ...]  # row indices of each episode, in file order
    #: the CSV's ``start`` column (action codes) when it has one, else None
    known_start: np.ndarray | None = None

    def log_emission(self) -> np.ndarray:
        return self.model.log_emission(self.demos.inputs, self.commands)

    def episode_ids(self) -> list[int]:
        """Each episode's value in the CSV's episode column, in file order ([0]: no such column)."""
        if self.demos.episode is None:
            return [0]
        return [int(self.demos.episode[rows[0]]) for rows in self.episodes]


def _column_names(text: str) -> list[str]:
    for row in csv.reader(io.StringIO(text, newline="")):
        if row and any(c.strip() for c in row):
            return [m.group(1) if (m := _NAME.match(c)) else c for c in row]
    return []


def is_unlabeled(checked: Checked, csv_source: SourceFile) -> bool:
    """The header has an observation model and the CSV has no ``next`` column: learn with EM."""
    return bool(checked.file.observed) and "next" not in _column_names(csv_source.text)


def read_unlabeled(checked: Checked, source: SourceFile, diags: Diagnostics, sketch_name: str) -> Unlabeled | None:
    """Read demonstrations without ``next`` against a header with an observation model.
    None (with located errors: E404 for a missing command column, E405 for its unit,
    the reader's for the rest, E510 for a model that cannot tell two actions apart) on errors."""
    model = observation_model(checked)
    assert model is not None, "is_unlabeled() decides when to learn without labels"
    names = _column_names(source.text)
    header = checked.header
    ok = True
    for c, _ in model.commands:
        if names and c not in names:
            diags.add("E404", source.name, Span(1, 1, 1, 2), column=c,
                      what=f"the observed command {c!r} (the motor rules need it; no `next` column, "
                           "so the actions are inferred from the commands)")
            ok = False
    if not header.inputs:
        diags.add("E510", sketch_name, checked.file.observed[0].span,
                  message="learning from unlabeled demonstrations needs the inputs declared in the header")
        ok = False
    if not ok:
        return None
    widened = Header(header.actions, (*header.inputs, *((c, Num(d)) for c, d in model.commands)), header.ops)
    demos, _ = load_demos(source, widened, diags, labels="optional")
    if demos is None:
        return None
    # The reader's notion of a `start` column (not `start.x`), so known_start is what it read.
    has_start = any(action_column_name(c) == "start" for c in demos.raw_header)
    inputs = {k: v for k, v in demos.inputs.items() if k not in model.command_names}
    commands = np.stack([demos.inputs[c] for c in model.command_names], axis=1).astype(np.float64)
    demos = replace(demos, inputs=inputs)
    if demos.episode is None:
        episodes: tuple[np.ndarray, ...] = (np.arange(demos.n),)
    else:
        _, first = np.unique(demos.episode, return_index=True)
        episodes = tuple(np.flatnonzero(demos.episode == demos.episode[i]) for i in np.sort(first))
    same = indistinguishable(model, demos.inputs, demos.n)
    for a, b in same:
        rule = next(m for m in checked.file.motors if m.action == b)
        diags.add("E510", sketch_name, rule.span,
                  message=f"actions {a!r} and {b!r} have the same expected commands and noise on every row of "
                          f"{source.name}: they cannot be told apart from the commands; give them different "
                          "motor rules, or merge them")
    if same:
        return None
    return Unlabeled(demos, model, commands, episodes, demos.start.copy() if has_start else None)


def fits_sketch(program: Checked, sketch: Checked, filename: str, diags: Diagnostics) -> bool:
    """Can ``program`` (an initial program for EM) be read against ``sketch``'s header? The
    same actions; each input it declares one of the sketch's, of the same type. E510 at the
    program's actions line or input otherwise."""
    ok = True
    f = program.file
    actions_decl = next((d for d in f.decls if isinstance(d, n.ActionsDecl)), None)
    if set(program.header.actions) != set(sketch.header.actions):
        diags.add("E510", filename, actions_decl.span if actions_decl else Span(1, 1, 1, 2),
                  message=f"the initial program's actions are {', '.join(program.header.actions)}; the sketch's "
                          f"are {', '.join(sketch.header.actions)} (an initial program decides among the same actions)")
        ok = False
    want = sketch.header.input_types
    for d in f.inputs:
        have = program.header.input_types[d.name]
        if d.name not in want:
            diags.add("E510", filename, d.name_span,
                      message=f"the sketch declares no input {d.name!r}; the initial program reads the sketch's "
                              f"inputs ({', '.join(want)})")
            ok = False
        elif want[d.name] != have:
            diags.add("E510", filename, d.span,
                      message=f"input {d.name!r} is {have.describe()} here and {want[d.name].describe()} in the sketch")
            ok = False
    return ok


# -- labels --------------------------------------------------------------------------------
def labelled(data: Unlabeled, labels: np.ndarray) -> Demos:
    """The demonstrations with ``next`` = the labels and ``start`` = the previous row's label
    (an episode's first row: the CSV's ``start``, else its own label)."""
    start = np.empty_like(labels)
    for rows in data.episodes:
        start[rows[1:]] = labels[rows[:-1]]
        start[rows[0]] = data.known_start[rows[0]] if data.known_start is not None else labels[rows[0]]
    return replace(data.demos, start=start, next=labels.astype(np.int64))


def _evidence(data: Unlabeled) -> tuple[np.ndarray, np.ndarray]:
    """Log emissions with the CSV's ``start`` column as evidence (the previous row's action
    is known), and each episode's log prior over the action before its first row."""
    emit = data.log_emission()
    a = len(data.model.actions)
    prior = np.full((len(data.episodes), a), -np.log(a))
    if data.known_start is not None:
        for k, rows in enumerate(data.episodes):
            mask = np.full((len(rows) - 1, a), -np.inf)
            mask[np.arange(len(rows) - 1), data.known_start[rows[1:]]] = 0.0
            emit[rows[:-1]] += mask
            prior[k] = -np.inf
            prior[k, data.known_start[rows[0]]] = 0.0
    return emit, prior


def initial_labels(data: Unlabeled, init: str = "smoothed") -> np.ndarray:
    """Labels from the observation model alone: each row's most likely action (``argmax``),
    or the most likely sequence of a sticky HMM over them (``smoothed``)."""
    emit, prior = _evidence(data)
    if init == "argmax":
        return np.argmax(emit, axis=1).astype(np.int64)
    a = emit.shape[1]
    stay = np.full((a, a), np.log((1.0 - STAY) / max(a - 1, 1)))
    np.fill_diagonal(stay, np.log(STAY))
    return viterbi(emit, np.broadcast_to(stay, (emit.shape[0], a, a)), prior, data.episodes)


# -- the E-step ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Slope:
    """A comparison of the program made probabilistic: ``k`` per spread ``spread`` of its margin."""

    comparison: str
    k: float
    spread: float

    @property
    def per_unit(self) -> float:
        return self.k / self.spread


def fit_slopes(data: Unlabeled, program_policy: n.Policy, emit: np.ndarray, prior: np.ndarray
               ) -> tuple[list[Comparison], list[float], float]:
    """Each comparison's slope, by coordinate ascent over :data:`SLOPES` on the log-likelihood
    (two sweeps; a slope moves only for a strictly better likelihood), and the likelihood reached."""
    actions = data.model.actions
    env, rows = data.demos.inputs, data.demos.n
    comps = comparisons(program_policy, env, rows, actions)
    slopes = [INITIAL_SLOPE] * len(comps)

    def ll(ks: Sequence[float]) -> float:
        trans = log_transitions(program_policy, actions, env, rows, comps, ks)
        return log_likelihood(emit, trans, prior, data.episodes)

    best = ll(slopes)
    for _ in range(2):
        moved = False
        for i in range(len(comps)):
            for k in SLOPES:
                trial = [*slopes[:i], k, *slopes[i + 1:]]
                got = ll(trial)
                if got > best + 1e-9:
                    best, slopes, moved = got, trial, True
        if not moved:
            break
    return comps, slopes, best


def e_step(data: Unlabeled, policy: n.Policy, emit: np.ndarray, prior: np.ndarray, decode: str
           ) -> tuple[Posterior, np.ndarray, tuple[Slope, ...]]:
    """The program made probabilistic (its slopes fitted), each episode's exact posteriors
    under it, and the labels they give (``decode``: each row's most likely action, or each
    episode's most likely sequence)."""
    comps, ks, _ = fit_slopes(data, policy, emit, prior)
    trans = log_transitions(policy, data.model.actions, data.demos.inputs, data.demos.n, comps, ks)
    post = forward_backward(emit, trans, prior, data.episodes)
    labels = viterbi(emit, trans, prior, data.episodes) if decode == "viterbi" else \
        np.argmax(post.gamma, axis=1).astype(np.int64)
    return post, labels, tuple(Slope(pretty.expr(c.node), k, c.spread) for c, k in zip(comps, ks))


@dataclass(frozen=True)
class Iteration:
    number: int
    loglik: float  # log p(commands | program made probabilistic), summed over the episodes
    changed: int  # rows the E-step relabelled (its labels against the ones the M-step was given)
    program: str  # the M-step's program (the policy only)
    slopes: tuple[Slope, ...]
    seconds: float

    def as_json(self) -> dict[str, object]:
        return {"iteration": self.number, "loglik": self.loglik, "labels_changed": self.changed,
                "policy": self.program, "seconds": self.seconds,
                "slopes": [{"comparison": s.comparison, "slope": s.k, "per_unit": s.per_unit} for s in self.slopes]}


S = TypeVar("S")


@dataclass(frozen=True)
class Learned(Generic[S]):
    """What EM found: the best iteration's synthesis, its labels and posteriors."""

    synthesis: S  # the M-step's result of the best iteration
    labels: np.ndarray  # int64 (n,): the inferred actions: the E-step's labels under that synthesis's program
    posterior: np.ndarray  # float64 (n, A): the E-step's posteriors under that program
    initial: np.ndarray  # int64 (n,): the observation model's labels
    iterations: tuple[Iteration, ...]
    best: int  # index into iterations
    stopped: str  # why the loop stopped
    init: str
    decode: str

    def as_json(self) -> dict[str, object]:
        return {"init": self.init, "decode": self.decode, "stopped": self.stopped,
                "best_iteration": self.iterations[self.best].number,
                "iterations": [it.as_json() for it in self.iterations]}

    def summary(self) -> str:
        first = "initial labels from the initial program's E-step" if self.init == "program" else \
            f"{self.init} initial labels"
        lines = [f"EM ({first}, {self.decode} labels): {self.stopped}; "
                 f"kept iteration {self.iterations[self.best].number}"]
        for it in self.iterations:
            mark = "  <- kept" if it.number == self.iterations[self.best].number else ""
            lines.append(f"  iteration {it.number}: log-likelihood {it.loglik:.2f}, {it.changed} labels changed, "
                         f"{it.seconds:.1f} s: {it.program}{mark}")
        return "\n".join(lines)


def learn(data: Unlabeled, synthesize: Callable[[Demos, Diagnostics], tuple[n.AspFile, S] | None],
          diags: Diagnostics, *, iterations: int = 10, init: str = "smoothed",
          decode: str = "posterior", initial: n.Policy | None = None) -> Learned[S] | None:
    """Run EM; None when an M-step fails (its errors in ``diags``). ``synthesize`` is the
    M-step: labelled demonstrations -> (the program, what to keep of the run), or None
    with its errors in the diagnostics it is given. ``initial`` (a complete policy over the
    header's actions and inputs, :func:`fits_sketch`): the first labels are the E-step's
    under it instead of the observation model's alone (``init`` is then ``program``)."""
    assert init in INITS and decode in DECODES and iterations >= 1
    emit, prior = _evidence(data)
    if not np.all(np.isfinite(emit.max(axis=1))):
        bad = int(np.flatnonzero(~np.isfinite(emit.max(axis=1)))[0])
        diags.add("E510", data.demos.name, Span(data.demos.row_number(bad), 1, data.demos.row_number(bad), 2),
                  message="no action can produce this row's commands: every motor rule's expected value is not "
                          "finite here, or the `start` column names an action the commands rule out")
        return None
    if initial is not None:
        init, first = "program", e_step(data, initial, emit, prior, decode)[1]
    else:
        first = initial_labels(data, init)
    labels = first
    history: list[Iteration] = []
    kept: list[tuple[S, np.ndarray, np.ndarray]] = []
    stopped = f"stopped after --iterations {iterations}"
    last_diags = Diagnostics()
    for number in range(1, iterations + 1):
        t0 = time.monotonic()
        step_diags = Diagnostics()
        step = synthesize(labelled(data, labels), step_diags)
        if step is None:
            diags.extend(step_diags)
            return None
        program, done = step
        assert program.policy is not None
        post, new, slopes = e_step(data, program.policy, emit, prior, decode)
        history.append(Iteration(number, post.total, int(np.sum(new != labels)),
                                 pretty.policy(program.policy).strip().replace("\n", "; "), slopes,
                                 time.monotonic() - t0))
        kept.append((done, new, post.gamma))
        last_diags = step_diags
        if number > 1:
            gain = history[-1].loglik - history[-2].loglik
            if gain < 0:
                diags.add("W511", data.demos.name, Span(1, 1, 1, 2), number=number,
                          before=history[-2].loglik, after=history[-1].loglik, kept=number - 1)
                stopped = f"the log-likelihood got worse at iteration {number}"
                break
            if gain <= TOLERANCE * abs(history[-2].loglik):
                stopped = f"the log-likelihood stopped improving (gain {gain:.3g} at iteration {number})"
                break
        if np.array_equal(new, labels):
            stopped = f"the labels did not change at iteration {number} (a fixed point)"
            break
        labels = new
    best = int(np.argmax([it.loglik for it in history]))
    if best == len(history) - 1:
        diags.extend(last_diags)
    synthesis, best_labels, gamma = kept[best]
    return Learned(synthesis, best_labels, gamma, first, tuple(history), best, stopped, init, decode)


def labels_csv(learned: Learned, data: Unlabeled) -> str:
    """The inferred labels: the CSV line and episode of every row, the action before it
    (``start``) and the one decided (``next``), and the posterior of each action."""
    actions = data.model.actions
    demos = labelled(data, learned.labels)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["line", *(["episode"] if data.demos.episode is not None else []), "start", "next",
                *(f"p_{a}" for a in actions)])
    for i in range(demos.n):
        w.writerow([demos.row_number(i), *([int(demos.episode[i])] if demos.episode is not None else []),
                    actions[int(demos.start[i])], actions[int(demos.next[i])],
                    *(f"{p:.6g}" for p in learned.posterior[i])])
    return buf.getvalue()
