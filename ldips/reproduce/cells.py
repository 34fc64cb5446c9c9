"""Cells: the cached units of work the tables are made of.

Stage: reproduction, computation.
Takes: a :class:`Context` (repository root, :class:`~ldips.reproduce.plan.Scale`,
:class:`~ldips.reproduce.cache.Cache`, progress log) and what a cell is
about: a task, a sketch layer and options, a policy, a training set.
Returns: JSON-able dicts. A cell's value carries its cache key under
``"cell"``, so later cells can name it in their own keys.

Kinds of cell (the cache fingerprints each kind's code separately):

* ``synth`` — one synthesis (:func:`synthesis`), in a child process under
  the scale's time and memory budget: the program, or why there is none.
* ``train`` — one baseline trained (:func:`trained`): the LSTM, or a tree
  on raw inputs or on the feature bank; the policy is pickled beside it.
* ``record`` — demonstrations recorded from the reference (:func:`recorded`).
* ``correct`` — corrections of a program recorded by the oracle in ``real`` physics
  (:func:`corrections`); ``repair`` — ``ldips repair`` of a program on corrections
  (:func:`repaired`).
* ``run`` — a policy's success rate on a task's problems (:func:`success`),
  or its success per ball start cell (:func:`heatmap_rates`).

Every public function returns a value, never raises for a cell that cannot
be computed: a ``{"type": "status", ...}`` dict says why (a library is
missing, a synthesis was over its budget, the sketch does not exist).
"""

from __future__ import annotations

import json
import math
import pickle
import sys
import time
import traceback
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from ldips.baselines.lstm import LSTMConfig
from ldips.baselines.tree import TreeConfig
from ldips.reproduce.cache import Cache, cell_key, sha256_file, sha256_text
from ldips.reproduce.plan import Scale, TaskSetup

Value = dict[str, Any]  # a JSON object

#: Baselines: kind -> title
BASELINES = {
    "lstm": "LSTM",
    "tree_raw": "Tree (raw inputs)",
    "tree_bank": "Tree (feature bank)",
}


# -- progress ------------------------------------------------------------------------------
class Log:
    """Progress lines on stderr: one per cell, and a line every ``every_s`` inside a long one."""

    def __init__(self, stream: TextIO | None = None, *, quiet: bool = False, every_s: float = 10.0) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.quiet = quiet
        self.every_s = every_s
        self.computed = 0
        self.cached = 0
        self.errors = 0  # cells that raised
        self.started = time.perf_counter()

    def line(self, text: str) -> None:
        if not self.quiet:
            elapsed = time.perf_counter() - self.started
            print(f"[reproduce {elapsed:7.1f} s] {text}", file=self.stream, flush=True)

    def episodes(self, label: str, total: int) -> Callable[[int], None]:
        """A task ``progress`` callback printing ``done/total`` now and then."""
        state = {"done": 0, "last": time.perf_counter()}

        def tick(k: int) -> None:
            state["done"] += k
            now = time.perf_counter()
            if now - state["last"] >= self.every_s:
                state["last"] = now
                self.line(f"  {label}: {state['done']}/{total} episodes")

        return tick


@dataclass
class Context:
    """What every cell needs: where the bundled files are, the scale, the cache, the log."""

    root: Path
    scale: Scale
    cache: Cache
    log: Log = field(default_factory=Log)
    command: str = "python -m ldips.reproduce"  # what regenerates the run, printed in every table
    #: who runs the cells' episodes (an :class:`ldips.infra.executor.Executor`, one for the whole run:
    #: a local pool or Ray); None: each simulation starts a local pool of ``scale.workers``
    executor: Any = None

    def path(self, name: str) -> Path:
        return self.root / name

    def runner(self) -> dict[str, Any]:
        """The ``workers``/``executor`` arguments of a simulation (the results do not depend on them)."""
        return {"workers": self.scale.workers, "executor": self.executor}


def status(kind: str, reason: str, **extra: object) -> Value:
    """A cell that has no number, and why (``skipped``, ``over_time``, ``over_memory``, ``failed``)."""
    return {"type": "status", "status": kind, "reason": reason, **extra}


def is_status(value: Mapping[str, object]) -> bool:
    return value.get("type") == "status"


def cell(ctx: Context, kind: str, label: str, params: Mapping[str, object],
         compute: Callable[[str], Value]) -> Value:
    """The cached value of a cell, computing (and storing) it on a miss.

    ``compute(key)`` returns the value. Values with ``"store": False`` (a
    missing library: installing it should change the answer) and cells that
    raised are not stored, so the next run tries again.
    """
    key = cell_key(kind, params)
    record = ctx.cache.get(key)
    if record is not None:
        ctx.log.cached += 1
        return {**record["value"], "cell": key}  # type: ignore[dict-item]
    ctx.log.line(f"{label} ...")
    t0 = time.perf_counter()
    try:
        value = compute(key)
    except KeyboardInterrupt:
        raise
    except Exception as e:  # noqa: BLE001 - a cell that breaks must not stop the run
        detail = traceback.format_exception_only(type(e), e)[-1].strip()
        ctx.log.errors += 1
        ctx.log.line(f"{label}: failed: {detail}")
        return {**status("failed", detail), "cell": key}
    seconds = time.perf_counter() - t0
    store = bool(value.pop("store", True))
    value = json.loads(dumps(value))  # what the cache would give back: a fresh cell reads the same
    ctx.log.computed += 1
    summary = value.get("status", "ok") if is_status(value) else "done"
    ctx.log.line(f"{label}: {summary} in {seconds:.1f} s")
    if store:
        ctx.cache.put(key, {"kind": kind, "label": label, "params": dict(params), "value": value,
                            "seconds": seconds})
    return {**value, "cell": key}


# -- sketches and programs -------------------------------------------------------------------
def sketch_text(ctx: Context, setup: TaskSetup, layer: str) -> tuple[str, str] | None:
    """(name, text) of the sketch a layer synthesizes from; None if the task has none.

    L1: the reference's structure with thresholds as holes; L2: the user
    sketch; L3: the header (actions, inputs, ops) of ``setup.header`` alone.
    """
    if layer == "L1":
        return setup.l1, ctx.path(setup.l1).read_text()
    if layer == "L2":
        return None if setup.l2 is None else (setup.l2, ctx.path(setup.l2).read_text())
    if layer == "L3":
        return f"{setup.header} (header only)", header_of(ctx.path(setup.header).read_text())
    raise ValueError(f"unknown layer {layer!r}")


def header_of(text: str) -> str:
    """The header of an ``.asp`` text: its lines before the policy's first ``if``
    (comments and blank lines included, so line numbers stay those of the file)."""
    lines = text.splitlines(keepends=True)
    for i, line in enumerate(lines):
        if line.lstrip().startswith("if ") or line.lstrip().startswith("if("):
            return "".join(lines[:i])
    return text


@dataclass(frozen=True)
class Synthesis:
    """What one synthesis cell is: a task, a layer and the options that matter."""

    task: str
    layer: str
    depth: int
    dim_pruning: bool = True
    sig_pruning: bool = True
    #: normal-form deduplication (ours; the paper's four pruning variants have none)
    nf_pruning: bool = True
    #: every depth enumerated whole, within the bank's memory (``bank_memory_mb``), to count it
    whole_depths: bool = False
    setting: str = "human"  # which bundled demonstrations: ``TaskSetup.demos_of``
    bank_memory_mb: int | None = None  # the feature search's memory (None: synthesis's default)

    @property
    def pruning(self) -> str:
        return {(True, True): "both", (True, False): "dimension", (False, True): "signature",
                (False, False): "none"}[(self.dim_pruning, self.sig_pruning)]

    @property
    def label(self) -> str:
        extra = "" if self.pruning == "both" else f", pruning: {self.pruning}"
        extra += "" if self.nf_pruning else ", no normal forms"
        extra += ", every depth whole" if self.whole_depths else ""
        extra += "" if self.setting == "human" else f", {self.setting} demonstrations"
        return f"{self.task} {self.layer} synthesis (depth {self.depth}{extra})"

    def options(self) -> dict[str, object]:
        """The synthesis options of this cell (only those that differ from the default are named,
        so the cells of Table 1 keep their keys)."""
        out: dict[str, object] = {"depth": self.depth, "dim_pruning": self.dim_pruning,
                                  "sig_pruning": self.sig_pruning}
        if not self.nf_pruning:
            out["nf_pruning"] = False
        if self.whole_depths:
            out["whole_depths"] = True
        if self.bank_memory_mb is not None:
            out["memory_mb"] = self.bank_memory_mb
        return out


def synthesis(ctx: Context, setup: TaskSetup, spec: Synthesis) -> Value:
    """Synthesize ``spec`` from the task's bundled demonstrations, within the scale's budget."""
    sketch = sketch_text(ctx, setup, spec.layer)
    if sketch is None:
        return status("skipped", f"no {spec.layer} sketch is bundled for the {setup.key} task")
    demos = setup.demos_of(spec.setting)
    if not ctx.path(demos).is_file():
        return status("skipped", f"no demonstrations {demos}")
    name, text = sketch
    options = spec.options()
    seconds, memory_mb = ctx.scale.synth_seconds, ctx.scale.synth_memory_mb
    budget = {"seconds": seconds, "memory_mb": memory_mb}
    params = {"env": setup.env, "layer": spec.layer, "sketch_sha256": sha256_text(text),
              "demos_sha256": sha256_file(ctx.path(demos)), "options": options, "budget": budget}

    def compute(_key: str) -> Value:
        from ldips.reproduce.synth_worker import SynthJob, run_synthesis

        job = SynthJob(name, text, str(ctx.path(demos)), options, workers=ctx.scale.workers)
        result = run_synthesis(job, seconds, memory_mb)
        result.update(spec=asdict(spec), sketch=name, budget=budget)
        if result["status"] != "ok":
            return {**status(str(result["status"]), str(result.get("reason", ""))), **result,
                    "type": "status"}
        return {"type": "synthesis", **result}

    return cell(ctx, "synth", spec.label, params, compute)


#: Diagnostics that are dimension mismatches only (what synthesis without dimension pruning may write).
DIMENSION_ERRORS = frozenset({"E201", "E202", "E203", "E212", "E213"})  # E203: dist() of two dimensions


@dataclass(frozen=True)
class Policy:
    """A policy a run cell plays: an ``.asp`` program's text, or a trained baseline's cell.

    ``dimensions=False`` marks a program synthesized without dimension
    pruning: it may combine quantities of different dimensions, which the
    checker refuses; it is then parsed and run by the same evaluator
    without the dimension check (every other error still refuses it).
    """

    label: str
    program: str | None = None
    baseline: str | None = None  # the cache key of a ``train`` cell
    dimensions: bool = True
    #: the program played by this demonstrator (``ldips.envs.demonstrators.parse``); None: itself
    demonstrator: str | None = None

    def params(self) -> dict[str, object]:
        if self.program is not None:
            unchecked = {} if self.dimensions else {"dimensions": False}
            played = {} if self.demonstrator is None else {"demonstrator": self.demonstrator}
            return {"program_sha256": sha256_text(self.program), **unchecked, **played}
        return {"baseline": self.baseline}

    def load(self, ctx: Context, task):  # noqa: ANN001, ANN201 - a task policy
        if self.program is not None:
            policy = program_policy(self.label, self.program, task, dimensions=self.dimensions)
            if self.demonstrator is not None:
                from ldips.envs.demonstrators import demonstrator

                return demonstrator(task, policy, self.demonstrator)
            return policy
        assert self.baseline is not None
        with open(ctx.cache.artifact(self.baseline, ".pkl"), "rb") as f:
            return pickle.load(f)


def program_policy(name: str, text: str, task, *, dimensions: bool = True):  # noqa: ANN001, ANN201
    """A program's text as a task policy (see :class:`Policy` for ``dimensions``)."""
    from ldips import api
    from ldips.lang.diagnostics import Diagnostics
    from ldips.lang.source import SourceFile

    diags = Diagnostics()
    checked = api.check_source(SourceFile(name, text), diags)
    if checked is not None:
        return api.policy_for_task(checked, task)
    errors = list(diags.errors)
    if dimensions or not errors or any(d.code not in DIMENSION_ERRORS for d in errors):
        raise ValueError("; ".join(f"{d.file}:{d.span}: {d.message}" for d in errors))
    from ldips.lang import nodes as n
    from ldips.lang.interp import ProgramPolicy
    from ldips.lang.parser import parse

    tree = parse(SourceFile(name, text), Diagnostics())
    assert tree is not None and tree.policy is not None
    actions = next(d.names for d in tree.decls if isinstance(d, n.ActionsDecl))
    return ProgramPolicy(tree.policy, tuple(actions), tuple(task.actions))


def reference(ctx: Context, setup: TaskSetup) -> Policy:
    return Policy(f"{setup.key} reference", program=ctx.path(setup.reference).read_text())


def demonstrator(ctx: Context, setup: TaskSetup, setting: str = "human") -> Policy:
    """What demonstrated a setting: the reference played by the human-like demonstrator, or itself."""
    if setting == "exact":
        return reference(ctx, setup)
    return Policy(f"{setup.key} reference, {setup.demonstrator} demonstrator",
                  program=ctx.path(setup.reference).read_text(), demonstrator=setup.demonstrator)


def synthesized(ctx: Context, setup: TaskSetup, spec: Synthesis) -> Policy | Value:
    """The synthesized program as a policy, or the status of a synthesis that gave none."""
    value = synthesis(ctx, setup, spec)
    if is_status(value):
        return value
    return Policy(f"{setup.key} {spec.layer} ({spec.pruning})", program=str(value["program"]),
                  dimensions=spec.dim_pruning)


# -- demonstrations and baselines ------------------------------------------------------------
@dataclass(frozen=True)
class TrainingSet:
    """What a baseline learns from: the task's bundled demonstrations (the default), another
    demonstration CSV (``csv``, e.g. corrections recorded in another physics), or a recorded
    set (``recorded``: a ``record`` cell's key)."""

    recorded: str | None = None
    episodes: int | None = None
    csv: str | None = None  # relative to the repository root, or absolute
    rows: int | None = None  # only the first this many decisions of the recording (examples)
    setting: str = "human"  # the bundled demonstrations of this setting (without ``csv`` or ``recorded``)

    def params(self, ctx: Context, setup: TaskSetup) -> dict[str, object]:
        if self.recorded is not None:
            return {"recorded": self.recorded, **({} if self.rows is None else {"rows": self.rows})}
        return {"csv_sha256": sha256_file(ctx.path(self.path(setup)))}

    def path(self, setup: TaskSetup) -> str:
        return self.csv or setup.demos_of(self.setting)

    def describe(self, setup: TaskSetup) -> str:
        if self.recorded is not None:
            cut = "" if self.rows is None else f", first {self.rows:,} decisions"
            return f"{self.episodes} recorded trajectories{cut}"
        if self.csv is not None:
            return self.csv
        return "bundled demonstrations" + ("" if self.setting == "human" else f" ({self.setting})")


def header(ctx: Context, setup: TaskSetup):  # noqa: ANN201 - ldips.lang.checker.Header
    """The checked L3 header of the task (the inputs and operators LDIPS searches)."""
    from ldips import api
    from ldips.lang.diagnostics import Diagnostics
    from ldips.lang.source import SourceFile

    diags = Diagnostics()
    checked = api.check_source(SourceFile(setup.header, header_of(ctx.path(setup.header).read_text())), diags)
    if checked is None:
        raise ValueError("; ".join(d.message for d in diags.errors))
    return checked.header


def load_training_set(ctx: Context, setup: TaskSetup, data: TrainingSet):  # noqa: ANN201 - Demos
    from ldips import api
    from ldips.lang.diagnostics import Diagnostics

    h = header(ctx, setup)
    if data.recorded is None:
        diags = Diagnostics()
        demos, _ = api.load_demos_for(h, ctx.path(data.path(setup)), diags)
        if demos is None:
            raise ValueError("; ".join(f"{d.file}:{d.span}: {d.message}" for d in diags.errors))
        return demos
    return _demos_from_npz(ctx.cache.artifact(data.recorded, ".npz"), setup, h, data.rows)


def trained(ctx: Context, setup: TaskSetup, kind: str, data: TrainingSet = TrainingSet(), seed: int = 0) -> Value:
    """Train baseline ``kind`` (``lstm``, ``tree_raw``, ``tree_bank``) on ``data`` with training seed ``seed``."""
    from dataclasses import replace

    from ldips.baselines import unavailable

    reason = unavailable("lstm" if kind == "lstm" else "tree")
    if reason is not None:
        return status("skipped", reason)
    depth = ctx.scale.depth[setup.key] if kind == "tree_bank" else None
    first = ctx.scale.seeds[0] if ctx.scale.seeds else 0
    lstm = replace(ctx.scale.lstm, seed=seed)
    if kind == "lstm" and lstm.search and seed != first:
        # The hyper-parameters are searched once, with the first seed; the other seeds train those.
        chosen = trained(ctx, setup, kind, data, first)
        if is_status(chosen):
            return chosen
        rep = chosen["report"]
        lstm = replace(lstm, hidden=int(rep["hidden"]), learning_rate=float(rep["learning_rate"]), search=())
    config: LSTMConfig | TreeConfig = lstm if kind == "lstm" else replace(ctx.scale.tree, seed=seed)
    params = {"env": setup.env, "kind": kind, "data": data.params(ctx, setup), "config": asdict(config),
              "bank_depth": depth, "header_sha256": sha256_file(ctx.path(setup.header))}
    label = f"{setup.key} {BASELINES[kind]} training ({data.describe(setup)}, seed {seed})"
    key = cell_key("train", params)
    if ctx.cache.get(key) is not None and not ctx.cache.artifact(key, ".pkl").exists():
        ctx.cache.forget(key)  # the policy file is gone: train again

    def compute(key: str) -> Value:
        demos = load_training_set(ctx, setup, data)
        h = header(ctx, setup)
        value: Value = {"type": "baseline", "kind": kind, "rows": demos.n}
        policy: object
        if kind == "lstm":
            from ldips.baselines.lstm import train_lstm

            assert isinstance(config, LSTMConfig)
            policy, report = train_lstm(demos, h, config)
            value["report"] = report.as_json()
        else:
            from ldips.baselines.tree import train_tree

            assert isinstance(config, TreeConfig)
            tree, tree_report = train_tree(demos, h, depth, config)
            policy = tree
            value["report"], value["tree"] = tree_report.as_json(), tree.describe()
        path = ctx.cache.artifact(key, ".pkl")
        tmp = path.with_suffix(".pkl.tmp")
        with open(tmp, "wb") as f:
            pickle.dump(policy, f, protocol=pickle.HIGHEST_PROTOCOL)
        tmp.replace(path)
        return value

    return cell(ctx, "train", label, params, compute)


def baseline(ctx: Context, setup: TaskSetup, kind: str, data: TrainingSet = TrainingSet(),
             seed: int = 0) -> Policy | Value:
    value = trained(ctx, setup, kind, data, seed)
    if is_status(value):
        return value
    return Policy(f"{setup.key} {BASELINES[kind]} (seed {seed})", baseline=str(value["cell"]))


def recorded(ctx: Context, setup: TaskSetup, episodes: int, setting: str = "human") -> Value:
    """The first ``episodes`` training problems (the task's ``train_seed``) played by the
    setting's demonstrator (:func:`demonstrator`)."""
    from ldips.envs import get_task

    task = get_task(setup.env)
    ref = demonstrator(ctx, setup, setting)
    params = {"env": setup.env, "reference": ref.params(), "episodes": episodes, "seed": task.train_seed}
    key = cell_key("record", params)
    if ctx.cache.get(key) is not None and not ctx.cache.artifact(key, ".npz").exists():
        ctx.cache.forget(key)  # the recording is gone: record again

    def compute(key: str) -> Value:
        traj = task.record(ref.load(ctx, task), episodes, task.train_seed, **ctx.runner())
        arrays: dict[str, Any] = {"episode": traj.episode, "t": traj.t, "start": traj.start, "next": traj.next}
        arrays.update({f"input:{k}": v for k, v in traj.inputs.items()})
        path = ctx.cache.artifact(key, ".npz")
        with open(path.with_suffix(".npz.tmp"), "wb") as f:
            np.savez(f, **arrays)
        path.with_suffix(".npz.tmp").replace(path)
        return {"type": "recorded", "episodes": episodes, "rows": int(traj.start.shape[0]),
                "seed": task.train_seed}

    return cell(ctx, "record", f"{setup.key}: record {episodes} trajectories ({ref.label})", params, compute)


def recorded_examples(ctx: Context, setup: TaskSetup, rows: int, setting: str = "human") -> TrainingSet | Value:
    """The first ``rows`` decisions (examples) the setting's demonstrator records on the training
    problems: as many trajectories as that takes (the last one cut), a prefix of any larger set."""
    with open(ctx.path(setup.demos_of(setting)), encoding="utf-8") as f:
        bundled = sum(1 for line in f if line.strip()) - 1
    per_episode = max(1.0, bundled / setup.trajectories)
    episodes = max(2, int(math.ceil(rows / per_episode * 1.15)) + 1)
    while True:
        rec = recorded(ctx, setup, episodes, setting)
        if is_status(rec) or int(rec["rows"]) >= rows:
            break
        episodes *= 2
    if is_status(rec):
        return rec
    return TrainingSet(recorded=str(rec["cell"]), episodes=episodes, rows=rows)


# -- several training seeds ---------------------------------------------------------------------
#: Student's t quantiles (two-sided 95%) by degrees of freedom.
_T95 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306, 9: 2.262}


def over_seeds(runs: list[Value]) -> Value:
    """One cell of the success of a baseline trained with several seeds: the mean, the sample
    standard deviation across seeds, and a 95% interval of the mean — Student's t over the
    seeds' rates, never narrower than the Wilson interval of all their episodes pooled."""
    done = [r for r in runs if r.get("type") == "success"]
    if len(done) < len(runs) or not runs:
        first = next((r for r in runs if r.get("type") != "success"), None)
        return dict(first) if first is not None else status("skipped", "no seeds")
    from ldips.envs.base import wilson_interval

    rates = np.array([float(r["success_rate"]) for r in done])
    mean = float(rates.mean())
    sd = float(rates.std(ddof=1)) if len(rates) > 1 else 0.0
    n = int(sum(int(r["episodes"]) for r in done))
    wins = int(round(sum(float(r["success_rate"]) * int(r["episodes"]) for r in done)))
    lo, hi = wilson_interval(wins, n)
    if len(rates) > 1:
        half = _T95.get(len(rates) - 1, 1.96) * sd / math.sqrt(len(rates))
        lo, hi = min(lo, mean - half), max(hi, mean + half)
    outcomes: dict[str, int] = {}
    for r in done:
        for k, v in r.get("outcomes", {}).items():
            outcomes[k] = outcomes.get(k, 0) + int(v)
    return {"type": "success", "success_rate": mean, "ci95": [max(0.0, lo), min(1.0, hi)],
            "episodes": int(done[0]["episodes"]), "seed": done[0]["seed"], "physics": done[0]["physics"],
            "sd": sd, "per_seed": [float(r) for r in rates], "runs": len(done),
            "outcomes": outcomes}  # summed over the seeds' runs


def _demos_from_npz(path: Path, setup: TaskSetup, h, rows: int | None = None):  # noqa: ANN001, ANN202
    """A recording's rows (grouped by episode, in time order), the first ``rows`` of them if given."""
    from ldips.data.demos import Demos

    cut = slice(None) if rows is None else slice(0, rows)
    with np.load(path) as z:
        if rows is not None and z["start"].shape[0] < rows:
            raise ValueError(f"the recording has {z['start'].shape[0]} decisions, fewer than {rows}")
        inputs = {k.split(":", 1)[1]: z[k][cut] for k in z.files if k.startswith("input:")}
        return Demos(f"{setup.key}-recorded", tuple(h.actions), inputs, z["start"][cut], z["next"][cut],
                     z["episode"][cut], z["t"][cut])


# -- sim to real: corrections and repair ---------------------------------------------------------
def corrections(ctx: Context, setup: TaskSetup, policy: Policy | Value) -> Value:
    """Corrections of ``policy`` recorded in ``real`` physics by the look-ahead oracle
    (``ldips demos --physics real --oracle``): the scale's number of training problems, its
    oracle settings. The CSV is kept beside the cell (``path``)."""
    if not isinstance(policy, Policy):
        return dict(policy)
    if policy.program is None:
        return status("skipped", "the oracle corrects programs (a baseline has no thresholds to repair)")
    from ldips import api
    from ldips.envs import get_task
    from ldips.envs.soccer.oracle import Oracle

    task = get_task(setup.env)
    if not api.supports_oracle(task):
        return status("skipped", f"{setup.env} has no corrections oracle")
    n, options = ctx.scale.corrections_episodes, dict(ctx.scale.oracle)
    params = {"env": setup.env, "policy": policy.params(), "episodes": n, "seed": task.train_seed,
              "physics": "real", "oracle": options}
    key = cell_key("correct", params)
    if ctx.cache.get(key) is not None and not ctx.cache.artifact(key, ".csv").exists():
        ctx.cache.forget(key)  # the recording is gone: record again

    def compute(key: str) -> Value:
        from ldips.data.demos import to_csv

        traj = task.record_corrections(policy.load(ctx, task), n, task.train_seed, physics="real",
                                       oracle=Oracle(**options),  # type: ignore[arg-type]
                                       progress=ctx.log.episodes(f"{policy.label} corrections", n),
                                       **ctx.runner())
        path = ctx.cache.artifact(key, ".csv")
        tmp = path.with_suffix(".csv.tmp")
        tmp.write_text(to_csv(api.task_header(task), traj.start, traj.next, traj.inputs, traj.episode, traj.t))
        tmp.replace(path)
        return {"type": "corrections", "episodes": n, "rows": int(traj.start.shape[0]), "seed": task.train_seed,
                "physics": "real", "oracle": options}

    value = cell(ctx, "correct", f"{policy.label}: {n} corrected {setup.key} trajectories (real)", params, compute)
    if not is_status(value):
        value = {**value, "path": str(ctx.cache.artifact(str(value["cell"]), ".csv"))}
    return value


def repaired(ctx: Context, setup: TaskSetup, policy: Policy | Value, csv: str | Path) -> Value:
    """``ldips repair --validate-env ENV --physics real`` of ``policy``'s program on the corrections
    in ``csv``: the candidate repairs, each played on the scale's ``validate_episodes`` training
    problems in ``real``, the chosen program's text, its agreement with the corrections before and
    after (accuracy and balanced accuracy), and every threshold it moved."""
    if not isinstance(policy, Policy):
        return dict(policy)
    if policy.program is None:
        return status("skipped", "a baseline has no thresholds to repair")
    program = policy.program
    path = ctx.path(str(csv))
    if not path.is_file():
        return status("skipped", f"no corrections file {csv} (ldips demos --physics real --oracle writes one)")
    from ldips.envs import get_task

    task = get_task(setup.env)
    validation = {"env": setup.env, "physics": "real", "episodes": ctx.scale.validate_episodes,
                  "seed": task.train_seed, "max_changes": list(ctx.scale.validate_max_changes)}
    params = {"env": setup.env, "policy": policy.params(), "corrections_sha256": sha256_file(path),
              "validate": validation}

    def compute(_key: str) -> Value:
        from ldips import api
        from ldips.lang.diagnostics import Diagnostics
        from ldips.lang.source import SourceFile

        diags = Diagnostics()
        checked = api.check_source(SourceFile(policy.label, program), diags)
        demos = None if checked is None else api.load_demos_for(checked.header, path, diags)[0]
        if checked is None or demos is None:
            raise ValueError("; ".join(f"{d.file}:{d.span}: {d.message}" for d in diags.errors))
        t0 = time.perf_counter()
        chosen = api.repair_validated(checked, demos, task, physics="real", episodes=ctx.scale.validate_episodes,
                                      max_changes=ctx.scale.validate_max_changes, program_name=policy.label,
                                      executor=ctx.executor, workers=ctx.scale.workers)
        units = {c.comparison: c.unit for c in chosen.minimal.changes}
        best = chosen.best
        changes = [{"comparison": comparison, "old": old, "new": new, "unit": units.get(comparison, "?")}
                   for comparison, old, new in best.moved]
        first = chosen.candidates[0].agreement
        return {"type": "repair", "program": best.text, "rows": demos.n, "chosen": best.label,
                "before": {"accuracy": first.accuracy, "balanced_accuracy": first.balanced_accuracy},
                "after": {"accuracy": best.agreement.accuracy, "balanced_accuracy": best.agreement.balanced_accuracy},
                "candidates": [c.as_json() for c in chosen.candidates], "changes": changes,
                "validate": validation, "seconds": time.perf_counter() - t0}

    return cell(ctx, "repair", f"{policy.label}: repair on {Path(str(csv)).name}", params, compute)


# -- runs ---------------------------------------------------------------------------------------
def success(ctx: Context, setup: TaskSetup, policy: Policy | Value, *, episodes: int | None = None,
            seed: int | None = None, physics: str | None = None) -> Value:
    """The success rate of ``policy`` on problems 0..episodes-1 of ``seed`` (default: the
    task's standard test set, cut to the scale's episode count), through the task's runner."""
    if not isinstance(policy, Policy):
        return dict(policy)  # a status: nothing to run
    from ldips.envs import get_task

    task = get_task(setup.env)
    n = ctx.scale.episodes_for(setup.key, task.standard_episodes) if episodes is None else episodes
    seed = task.standard_seed if seed is None else seed
    params = {"env": setup.env, "policy": policy.params(), "episodes": n, "seed": seed, "physics": physics}

    def compute(_key: str) -> Value:
        from ldips.baselines.episodes import run

        label = f"{policy.label} on {n} {setup.key} problems"
        result = run(task, policy.load(ctx, task), n, seed, **ctx.runner(), physics=physics,
                     progress=ctx.log.episodes(label, n))
        lo, hi = result.ci95("success")
        return {"type": "success", "success_rate": result.rate("success"), "ci95": [lo, hi], "episodes": n,
                "seed": seed, "physics": physics or "default", "outcomes": dict(result.outcomes),
                "seconds": result.seconds}

    physics_note = "" if physics is None else f", {physics} physics"
    return cell(ctx, "run", f"{policy.label}: {n} {setup.key} episodes{physics_note}", params, compute)


def heatmap_rates(ctx: Context, setup: TaskSetup, policy: Policy | Value, *, episodes: int | None) -> Value:
    """Success rate per ball start cell of the attacker (``AttackerTask.heatmap``)."""
    if not isinstance(policy, Policy):
        return dict(policy)
    from ldips.envs import get_task
    from ldips.envs.soccer.task import AttackerTask

    task = get_task(setup.env)
    if not isinstance(task, AttackerTask):
        return status("skipped", f"the heatmap is drawn for the attacker, not {setup.env}")
    n = task.standard_episodes if episodes is None else episodes
    seed = task.standard_seed
    params = {"env": setup.env, "policy": policy.params(), "episodes": n, "seed": seed, "heatmap": True}

    def compute(key: str) -> Value:
        from ldips.baselines.episodes import heatmap
        from ldips.envs.base import wilson_interval

        label = f"{policy.label} heatmap"
        rate = heatmap(task, policy.load(ctx, task), str(ctx.cache.artifact(key, ".png")), episodes=n, seed=seed,
                       **ctx.runner(), progress=ctx.log.episodes(label, n))
        tries = np.bincount(task.problems(n, seed).cell, minlength=rate.size).reshape(rate.shape)
        wins = int(round(float(np.nansum(np.where(tries > 0, rate, 0.0) * tries))))
        lo, hi = wilson_interval(wins, n)
        return {"type": "heatmap", "rates": _nan_to_none(rate), "tries": tries.tolist(),
                "overall": {"type": "success", "success_rate": wins / n if n else 0.0, "ci95": [lo, hi],
                            "episodes": n, "seed": seed, "physics": "default"}}

    return cell(ctx, "run", f"{policy.label}: heatmap over {n} {setup.key} episodes", params, compute)


def _nan_to_none(a: np.ndarray) -> list:
    return [[None if not np.isfinite(x) else float(x) for x in row] for row in np.asarray(a, dtype=float)]


def dumps(value: object) -> str:
    """JSON text of a value (strict: NaN is an error, not ``NaN``)."""
    return json.dumps(value, indent=1, allow_nan=False)
