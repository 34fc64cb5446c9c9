"""The tables and the figure of the reproduction: one function each, from cells to a document.

Stage: reproduction, assembly.
Takes: a :class:`~ldips.reproduce.cells.Context`.
Returns: a *document* per table — a JSON-able dict holding every number
(see :func:`document` and ``docs/reproduce.md``) from which
:mod:`ldips.reproduce.render` writes the Markdown and the plots.

Adding a table is one function registered with ``@table("name")`` (its
output files are ``results/name.md`` / ``.json``); a plot, one function
registered in :data:`ldips.reproduce.render.PLOTS`. Table 4 of the paper
(``sim_to_real``, issue 14) is added this way: its cells are
:func:`ldips.reproduce.cells.success` with ``physics="real"`` before and
after :func:`ldips.reproduce.cells.repaired`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

from ldips.reproduce import paper
from ldips.reproduce.cells import (
    BASELINES,
    Context,
    Policy,
    Synthesis,
    TrainingSet,
    Value,
    baseline,
    corrections,
    heatmap_rates,
    is_status,
    recorded,
    reference,
    repaired,
    status,
    success,
    synthesis,
    synthesized,
    trained,
)
from ldips.reproduce.plan import TASKS, TaskSetup, task_setup

Doc = dict[str, Any]  # a JSON object

#: name -> the function computing its document, in the order a run computes them.
TABLES: dict[str, Callable[[Context], Doc]] = {}


def table(name: str) -> Callable[[Callable[[Context], Doc]], Callable[[Context], Doc]]:
    def register(fn: Callable[[Context], Doc]) -> Callable[[Context], Doc]:
        TABLES[name] = fn
        return fn

    return register


# -- document pieces -----------------------------------------------------------------------------
def text(s: str) -> Value:
    return {"type": "text", "value": s}


def count(n: int, *, truncated: bool = False) -> Value:
    return {"type": "count", "value": int(n), "truncated": bool(truncated)}


def number(x: float, unit: str, digits: int = 2) -> Value:
    return {"type": "number", "value": float(x), "unit": unit, "digits": digits}


def paper_value(x: float | int | None, kind: str = "rate") -> Value:
    return {"type": "paper", "value": x, "kind": kind}


def column(key: str, title: str) -> dict[str, str]:
    return {"key": key, "title": title}


def row(key: str, cells: Mapping[str, Value]) -> dict[str, object]:
    return {"key": key, "cells": dict(cells)}


def document(ctx: Context, name: str, title: str, description: str, columns: Sequence[Mapping[str, str]],
             rows: Sequence[Mapping[str, object]], *, notes: Iterable[str] = (), plots: Iterable[str] = (),
             data: Mapping[str, object] | None = None, extra: Iterable[Mapping[str, object]] = (),
             code: Iterable[Mapping[str, str]] = ()) -> Doc:
    """A table document: the main table, optional extra tables and code blocks, notes, plots, data."""
    return {
        "table": name, "title": title, "description": description, "scale": ctx.scale.name,
        "command": ctx.command, "columns": [dict(c) for c in columns], "rows": [dict(r) for r in rows],
        "extra_tables": [dict(e) for e in extra], "code": [dict(c) for c in code], "notes": list(notes),
        "plots": list(plots), "data": dict(data or {}),
    }


def tasks(ctx: Context) -> list[TaskSetup]:
    return [t for t in TASKS if t.key in ctx.scale.tasks]


def _with_paper(cell: Value, value: float | None) -> Value:
    return {**cell, "paper": value}


# -- Table 1 ---------------------------------------------------------------------------------------
METHODS: tuple[tuple[str, str], ...] = (
    ("reference", "Reference (hand-written)"),
    ("L1", "LDIPS-L1 (thresholds)"),
    ("L2", "LDIPS-L2 (sketch)"),
    ("L3", "LDIPS-L3 (header only)"),
    ("nodim", "NoDim (L3, no dimension pruning)"),
    ("lstm", "LSTM"),
    ("tree_raw", "Tree, raw inputs"),
    ("tree_bank", "Tree, LDIPS feature bank"),
)


def method_synthesis(ctx: Context, setup: TaskSetup, method: str) -> Synthesis | None:
    depth = ctx.scale.depth[setup.key]
    return {
        "L1": Synthesis(setup.key, "L1", depth),
        "L2": Synthesis(setup.key, "L2", depth),
        "L3": Synthesis(setup.key, "L3", depth),
        "nodim": Synthesis(setup.key, "L3", depth, dim_pruning=False),
    }.get(method)


def method_policy(ctx: Context, setup: TaskSetup, method: str) -> Policy | Value:
    """The policy a Table 1 row plays on a task (or the status of why there is none)."""
    if method == "reference":
        return reference(ctx, setup)
    spec = method_synthesis(ctx, setup, method)
    if spec is not None:
        return synthesized(ctx, setup, spec)
    return baseline(ctx, setup, method)


@table("success_rates")
def success_rates(ctx: Context) -> Doc:
    from ldips.envs import get_task

    columns = [column("method", "method")]
    for t in tasks(ctx):
        n = ctx.scale.episodes_for(t.key, get_task(t.env).standard_episodes)
        columns += [column(t.key, f"{t.title} (n={n})"), column(f"{t.key}_paper", "paper")]
    rows, programs, validation = [], [], []
    for method, title in METHODS:
        cells: dict[str, Value] = {"method": text(title)}
        for t in tasks(ctx):
            policy = method_policy(ctx, t, method)
            cells[t.key] = _with_paper(success(ctx, t, policy), paper.success(method, t.key))
            cells[f"{t.key}_paper"] = paper_value(paper.success(method, t.key))
            spec = method_synthesis(ctx, t, method)
            if spec is not None and isinstance(policy, Policy) and policy.program is not None:
                programs.append({"title": f"{t.title}, {title}", "text": _policy_part(policy.program)})
            if method in BASELINES:
                validation.append(_validation_row(ctx, t, method))
        rows.append(row(method, cells))
    extra = [{
        "title": "Baselines: validation on held-out demonstration episodes",
        "columns": [column("task", "task"), column("baseline", "baseline"), column("accuracy", "held-out accuracy"),
                    column("balanced", "balanced accuracy"), column("changes", "action changes found"),
                    column("model", "model chosen"), column("seconds", "training")],
        "rows": validation,
    }]
    notes = [
        "Success: share of episodes that succeed (a goal; a completed pass), with its 95% Wilson interval, "
        "on the first n problems of the task's standard test set (seed as `ldips run`).",
        "LDIPS rows are synthesized from the bundled demonstrations "
        + ", ".join(f"{t.demos} ({t.trajectories} trajectories)" for t in tasks(ctx))
        + "; the baselines are trained on the same files.",
        "Feature depth: " + ", ".join(f"{t.key} {ctx.scale.depth[t.key]}" for t in tasks(ctx))
        + " (the paper: 3).",
        "NoDim programs may combine quantities of different dimensions (that is what dimension pruning "
        "prevents); the checker refuses them, so they are parsed and run by the same evaluator without it.",
        "Held-out accuracy: the LSTM's on the episodes held out for early stopping; a tree's pooled over "
        "the folds of its episode-wise cross-validation. \"Action changes found\": of the demonstrated rows "
        "where the demonstrator switched action, the share predicted.",
        "Paper numbers: " + "; ".join(paper.SOURCES[k] for k in ("reference", "passer_L3"))
        + ". A dash: not transcribed.",
    ]
    return document(ctx, "success_rates", "Table 1 — success rates",
                    "Every method on every task's test problems, run through the same episode runner.",
                    columns, rows, notes=notes, plots=["success_rates.png"], extra=extra, code=programs)


def _policy_part(program: str) -> str:
    """The policy of a synthesized program (its header is the sketch's)."""
    lines = program.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("if ") or line.startswith("if("):
            return "\n".join(lines[i:])
    return program


def _validation_row(ctx: Context, setup: TaskSetup, kind: str) -> dict[str, object]:
    value = trained(ctx, setup, kind)
    cells: dict[str, Value] = {"task": text(setup.title), "baseline": text(BASELINES[kind])}
    if is_status(value):
        for k in ("accuracy", "balanced", "changes", "model", "seconds"):
            cells[k] = value
        return row(f"{setup.key}_{kind}", cells)
    rep = value["report"]
    assert isinstance(rep, dict)
    held = rep["heldout"]
    cells["accuracy"] = number(held["accuracy"], "", 3)
    cells["balanced"] = number(held["balanced_accuracy"], "", 3)
    cells["changes"] = text(f"{held['change_recall']:.0%} of {held['changes']}")
    if kind == "lstm":
        cells["model"] = text(f"hidden {rep['config']['hidden']}, best epoch {rep['best_epoch']} of "
                              f"{rep['epochs_run']}, {len(rep['heldout_episodes'])} of {rep['episodes']} "
                              f"episodes held out")
    else:
        bank = "" if rep["bank_depth"] is None else f" of depth {rep['bank_depth']}"
        cells["model"] = text(f"{rep['columns']} columns{bank}; max depth {rep['max_depth']}, min leaf "
                              f"{rep['min_leaf']} -> {rep['leaves']} leaves, depth {rep['depth']}")
    cells["seconds"] = number(rep["seconds"], "s", 1)
    return row(f"{setup.key}_{kind}", cells)


# -- Table 2 ---------------------------------------------------------------------------------------
PRUNINGS: tuple[tuple[str, str, bool, bool], ...] = (
    ("both", "dimensions and signatures", True, True),
    ("dimension", "dimensions only", True, False),
    ("signature", "signatures only", False, True),
    ("none", "none", False, False),
)


def pruning_syntheses(ctx: Context, setup: TaskSetup) -> list[tuple[str, str, Synthesis]]:
    depth = ctx.scale.depth[setup.key]
    return [(key, title, Synthesis(setup.key, "L3", depth, dim, sig)) for key, title, dim, sig in PRUNINGS]


@table("features_enumerated")
def features_enumerated(ctx: Context) -> Doc:
    columns = [column("task", "task"), column("pruning", "pruning"), column("depth", "depth"),
               column("features", "features enumerated"), column("paper", "paper"), column("kept", "kept"),
               column("seconds", "synthesis"), column("success", "success of the program")]
    rows = []
    for t in tasks(ctx):
        for key, title, spec in pruning_syntheses(ctx, t):
            value = synthesis(ctx, t, spec)
            cells: dict[str, Value] = {"task": text(t.title), "pruning": text(title), "depth": count(spec.depth),
                                       "paper": paper_value(paper.features(key, t.key), "count")}
            if is_status(value):
                cells["features"] = cells["kept"] = cells["seconds"] = cells["success"] = value
            else:
                fs = value["features"]
                assert isinstance(fs, dict)
                built = fs.get("built_by_depth")
                enumerated = sum(int(v) for v in built.values()) if isinstance(built, dict) else int(fs["enumerated"])
                cells["features"] = count(enumerated, truncated=bool(fs["truncated"]))
                cells["kept"] = count(int(fs["enumerated"]))
                cells["seconds"] = number(float(value["synth_s"]), "s")
                cells["success"] = success(ctx, t, synthesized(ctx, t, spec))
            rows.append(row(f"{t.key}_{key}", cells))
    budget = f"{ctx.scale.synth_seconds:g} s and {ctx.scale.synth_memory_mb} MB"
    notes = [
        "Header-only (L3) synthesis from the bundled demonstrations with each combination of dimension "
        "pruning (operators only on operands of matching dimensions) and signature pruning (one "
        "expression per distinct value vector).",
        "Features enumerated: every type-correct candidate the enumerator built up to the depth (scalar "
        "and vector), before signature pruning; what dimension pruning removes never gets built.",
        "Kept: the features the bank holds for the search. A depth whose candidates do not fit the "
        "feature search's memory budget (an eighth of the machine, at most 1,000 MB) is not kept whole: "
        "the bank grows its best features per goal from the best operands instead, so without dimension "
        "pruning fewer can be kept than with it.",
        f"Budget per synthesis: {budget}; a cell over it says so.",
        "Success: as in Table 1, on the same problems; programs synthesized without dimension pruning are "
        "run without the dimension check (see Table 1).",
    ]
    return document(ctx, "features_enumerated", "Table 2 — features enumerated, by pruning",
                    "What dimensional analysis and signatures prune, and what the program found with each does.",
                    columns, rows, notes=notes)


# -- Table 3 ---------------------------------------------------------------------------------------
@table("data_efficiency")
def data_efficiency(ctx: Context) -> Doc:
    from ldips.envs import get_task

    columns = [column("task", "task"), column("method", "method"), column("trajectories", "trajectories"),
               column("examples", "examples"), column("accuracy", "held-out accuracy"),
               column("success", "success")]
    rows = []
    series: dict[str, object] = {}
    for key in ctx.scale.efficiency_tasks:
        t = task_setup(key)
        n = ctx.scale.efficiency_test_episodes.get(key)
        n = get_task(t.env).standard_episodes if n is None else int(n)
        curve = []
        for episodes in ctx.scale.efficiency_episodes[key]:
            rec = recorded(ctx, t, episodes)
            cells: dict[str, Value] = {"task": text(t.title), "method": text("LSTM"),
                                       "trajectories": count(episodes)}
            if is_status(rec):
                cells["examples"] = cells["accuracy"] = cells["success"] = rec
                rows.append(row(f"{key}_lstm_{episodes}", cells))
                continue
            data = TrainingSet(recorded=str(rec["cell"]), episodes=episodes)
            model = trained(ctx, t, "lstm", data)
            cells["examples"] = count(int(rec["rows"]))
            if is_status(model):
                cells["accuracy"] = cells["success"] = model
            else:
                rep = model["report"]
                assert isinstance(rep, dict)
                cells["accuracy"] = number(rep["heldout"]["accuracy"], "", 3)
                cells["success"] = success(ctx, t, baseline(ctx, t, "lstm", data), episodes=n)
                if not is_status(cells["success"]):
                    curve.append({"examples": int(rec["rows"]), "trajectories": episodes,
                                  "success_rate": cells["success"]["success_rate"],
                                  "ci95": cells["success"]["ci95"]})
            rows.append(row(f"{key}_lstm_{episodes}", cells))
        points = {}
        bundled_rows = _bundled_rows(ctx, t)
        for method, title in (("L3", "LDIPS-L3 (bundled demonstrations)"), ("reference", "Reference")):
            cells = {"task": text(t.title), "method": text(title),
                     "trajectories": count(t.trajectories) if method == "L3" else text("–"),
                     "examples": count(bundled_rows) if method == "L3" else text("–"),
                     "accuracy": text("–")}
            cells["success"] = success(ctx, t, method_policy(ctx, t, method), episodes=n)
            if not is_status(cells["success"]):
                points[method] = {"examples": bundled_rows, "success_rate": cells["success"]["success_rate"],
                                  "ci95": cells["success"]["ci95"]}
            rows.append(row(f"{key}_{method}", cells))
        series[key] = {"title": t.title, "test_episodes": n, "lstm": curve, **points}
    notes = [
        "LSTM training sets: the first N training problems of the task (its `train_seed`, apart from the "
        "test set) played by the reference program and recorded (`ldips demos`); every set contains the "
        "smaller ones. Examples: decisions recorded (rows).",
        f"The paper trains its LSTM on up to {paper.LSTM_EXAMPLES:,} examples ({paper.SOURCES['lstm_examples']}).",
        "LDIPS-L3: synthesized from the bundled demonstrations (Table 1's program).",
    ]
    return document(ctx, "data_efficiency", "Table 3 — data efficiency",
                    "Success against the number of demonstrated decisions: the LSTM on growing recorded sets, "
                    "LDIPS-L3 on the small bundled set.",
                    columns, rows, notes=notes, plots=["data_efficiency.png"], data={"series": series})


def _bundled_rows(ctx: Context, setup: TaskSetup) -> int:
    with open(ctx.path(setup.demos), encoding="utf-8") as f:
        return sum(1 for line in f if line.strip()) - 1


# -- the heatmap ----------------------------------------------------------------------------------
@table("heatmap")
def heatmap(ctx: Context) -> Doc:
    from ldips.envs.soccer.task import GRID_NX, GRID_NY, MODEL

    t = task_setup("attacker")
    columns = [column("policy", "policy"), column("success", "success")]
    rows, maps = [], {}
    for method, title in (("reference", "Reference"), ("L3", "LDIPS-L3"), ("lstm", "LSTM")):
        value = heatmap_rates(ctx, t, method_policy(ctx, t, method), episodes=ctx.scale.heatmap_episodes)
        if is_status(value):
            rows.append(row(method, {"policy": text(title), "success": value}))
            continue
        rows.append(row(method, {"policy": text(title), "success": value["overall"]}))
        maps[method] = {"title": title, "rates": value["rates"], "tries": value["tries"]}
    starts = _training_starts(ctx, t)
    data = {"maps": maps, "grid": [GRID_NX, GRID_NY], "field_m": [MODEL.field_length_m, MODEL.field_width_m],
            "training_starts": starts}
    n = "the standard test set" if ctx.scale.heatmap_episodes is None else f"{ctx.scale.heatmap_episodes} problems"
    notes = [f"Attacker success per ball start cell ({GRID_NX} x {GRID_NY} cells) over {n} of the standard "
             "test set; the robot starts at the centre spot. Crosses: the ball's start in the "
             f"{len(starts)} training trajectories ({t.demos})."]
    return document(ctx, "heatmap", "Generalisation heatmap — attacker",
                    "Where on the field each policy succeeds, with the training start positions marked.",
                    columns, rows, notes=notes, plots=["heatmap.png"], data=data)


def _training_starts(ctx: Context, setup: TaskSetup) -> list[list[float]]:
    from ldips.baselines.data import episode_rows
    from ldips.reproduce.cells import load_training_set

    demos = load_training_set(ctx, setup, TrainingSet())
    p_b = demos.inputs["p_b"]
    return [[float(p_b[rows[0], 0]), float(p_b[rows[0], 1])] for rows in episode_rows(demos)]


# -- Table 4 ---------------------------------------------------------------------------------------
#: Table 4's programs: (method, title). The LSTM has no thresholds: it is retrained instead.
SIM_TO_REAL: tuple[tuple[str, str], ...] = (("reference", "Reference"), ("L3", "LDIPS-L3"), ("lstm", "LSTM"))


def real_corrections_csv(setup: TaskSetup) -> str:
    """The bundled corrections of the reference, recorded in ``real`` (``demos/attacker_real.csv``)."""
    return setup.demos.replace(".csv", "_real.csv")


def hand_demonstrator(setup: TaskSetup) -> tuple[str, str]:
    """The hand-corrected program for ``real`` and its ten recorded runs there
    (``sketches/attacker_real_hand.asp``, ``demos/attacker_real_hand.csv``: ``ldips demos
    --physics real --policy PROGRAM -n 10``), the second kind of corrections of Table 4."""
    return setup.reference.replace("_ref.asp", "_real_hand.asp"), setup.demos.replace(".csv", "_real_hand.csv")


@table("sim_to_real")
def sim_to_real(ctx: Context) -> Doc:
    from ldips.envs import get_task

    columns = [column("task", "task"), column("program", "program"), column("sim", "sim (default)"),
               column("real", "real"), column("repaired", "repaired (oracle), in real"),
               column("corrections", "oracle's corrections"), column("accuracy", "accuracy on corrections"),
               column("changes", "thresholds moved"),
               column("repaired_hand", "repaired (hand demonstrator), in real"),
               column("hand_changes", "thresholds moved (hand)")]
    rows: list[dict[str, object]] = []
    results: dict[str, dict[str, dict[str, Value]]] = {}
    code: list[dict[str, str]] = []
    for t in tasks(ctx):
        if not t.env.startswith("soccer-"):
            continue  # the passer has no `real` profile
        n = ctx.scale.episodes_for(t.key, get_task(t.env).standard_episodes)
        bundled = real_corrections_csv(t)
        hand_program, hand_runs = hand_demonstrator(t)
        hand_ok = ctx.path(hand_program).is_file() and ctx.path(hand_runs).is_file()
        if hand_ok:
            hand = Policy(f"{t.key} hand-corrected", program=ctx.path(hand_program).read_text())
            rows.append(row(f"{t.key}_hand", {
                "task": text(f"{t.title} (n={n})"), "program": text(f"Hand-corrected demonstrator ({hand_program})"),
                "sim": success(ctx, t, hand), "real": success(ctx, t, hand, physics="real"),
                **{k: text("–") for k in ("repaired", "corrections", "accuracy", "changes", "hand_changes")},
                "repaired_hand": text(f"its 10 runs in real: {hand_runs}")}))
        for method, title in SIM_TO_REAL:
            policy = method_policy(ctx, t, method)
            cells: dict[str, Value] = {"task": text(f"{t.title} (n={n})"), "program": text(title),
                                       "sim": success(ctx, t, policy), "real": success(ctx, t, policy, physics="real")}
            if method == "lstm":
                # No thresholds to move: the LSTM is trained again on the reference's corrections.
                retrained = (baseline(ctx, t, "lstm", TrainingSet(csv=bundled)) if ctx.path(bundled).is_file()
                             else status("skipped", f"no corrections file {bundled}"))
                cells["repaired"] = success(ctx, t, retrained, physics="real")
                cells["corrections"] = text(f"retrained on {bundled}")
                cells["accuracy"] = cells["changes"] = cells["hand_changes"] = text("–")
                cells["repaired_hand"] = (success(ctx, t, baseline(ctx, t, "lstm", TrainingSet(csv=hand_runs)),
                                                  physics="real")
                                          if hand_ok else status("skipped", f"no {hand_runs}"))
            else:
                described = bundled
                if method == "reference":
                    rep = repaired(ctx, t, policy, bundled)
                else:
                    rep = corr = corrections(ctx, t, policy)
                    if not is_status(corr):
                        described = f"{corr['episodes']} recorded trajectories, {corr['rows']} rows"
                        rep = repaired(ctx, t, policy, str(corr["path"]))
                if is_status(rep):
                    cells["repaired"] = cells["corrections"] = cells["accuracy"] = cells["changes"] = rep
                else:
                    cells["repaired"], cells["changes"] = _repaired_in_real(ctx, t, f"{t.key} {method} repaired", rep)
                    cells["corrections"] = text(described)
                    cells["accuracy"] = text(f"{rep['before']:.3f} -> {rep['after']:.3f}")
                    code.append({"title": f"{t.title}, {title}, repaired", "text": _policy_part(str(rep["program"]))})
                by_hand = repaired(ctx, t, policy, hand_runs) if hand_ok else status("skipped", f"no {hand_runs}")
                if is_status(by_hand):
                    cells["repaired_hand"] = cells["hand_changes"] = by_hand
                else:
                    cells["repaired_hand"], cells["hand_changes"] = _repaired_in_real(
                        ctx, t, f"{t.key} {method} repaired by hand runs", by_hand)
            rows.append(row(f"{t.key}_{method}", cells))
            results.setdefault(t.key, {})[method] = {k: cells[k] for k in ("sim", "real", "repaired", "repaired_hand")}
    notes = [
        "Success as in Table 1, on the first n problems of each standard test set, in `default` physics (sim) "
        "and in `real` physics (docs/soccer.md: perception latency and noise, a sliding-then-rolling ball, "
        "weaker and noisier kicks, a slower robot, wheel slip), with 95% Wilson intervals.",
        f"Corrections: {ctx.scale.corrections_episodes} training problems played in `real` by the program, "
        "every state labelled with the action a look-ahead oracle in the `real` simulator finds best "
        "(`ldips demos --physics real --oracle`); the oracle never sees the repaired program. The reference's "
        "are the bundled files (" + ", ".join(real_corrections_csv(t) for t in tasks(ctx) if t.env.startswith("soccer-"))
        + "); the L3 program's are recorded in the run"
        + ("" if not ctx.scale.oracle else f" (oracle settings at this scale: {dict(ctx.scale.oracle)})") + ".",
        "Repaired: `ldips repair PROGRAM CORRECTIONS` (thresholds only, structure kept), run again in `real`. "
        "The LSTM has no thresholds: it is retrained on the reference's corrections.",
        "Hand demonstrator: the second kind of corrections, ten runs in `real` (the training problems) of a "
        "program a user retuned by hand for `real` (sketches/*_real_hand.asp, which say how; the reference's "
        "structure with other thresholds), recorded with `ldips demos --physics real --policy PROGRAM -n 10` "
        "(demos/*_real_hand.csv). Each program is repaired on those runs' decisions and run again in `real`; "
        "the LSTM is retrained on them.",
        "Paper (real robots; sim, real, repaired): "
        + "; ".join(f"{k} " + " -> ".join(f"{v:.0%}" for v in paper.SIM_TO_REAL[k]) for k in paper.SIM_TO_REAL)
        + f" ({paper.SOURCES['sim_to_real']}).",
    ]
    doc = document(ctx, "sim_to_real", "Table 4 — sim to real",
                   "Each soccer program in simulation, in the `real` profile, and in `real` after repair on "
                   "corrections recorded there.", columns, rows, notes=notes, code=code)
    doc["results"] = results  # {task: {program: {sim, real, repaired, repaired_hand}}}: success (or status) cells
    return doc


def _repaired_in_real(ctx: Context, t: TaskSetup, label: str, rep: Value) -> tuple[Value, Value]:
    """A repair cell's program run in `real`, and the thresholds it moved."""
    fixed = Policy(label, program=str(rep["program"]))
    return success(ctx, t, fixed, physics="real"), text("; ".join(_moved(c) for c in rep["changes"]) or "none")


def _moved(change: Mapping[str, Any]) -> str:
    unit = "" if change["unit"] in ("1", "?") else f" {change['unit']}"
    return f"{change['line']}:{change['column']} {change['comparison']}: {change['old']:g}{unit} -> {change['new']:g}{unit}"


# -- synthesis cost -------------------------------------------------------------------------------
def all_syntheses(ctx: Context) -> list[tuple[TaskSetup, Synthesis]]:
    """Every synthesis the tables use, once each (not those without a bundled sketch)."""
    from ldips.reproduce.cells import sketch_text

    seen: dict[Synthesis, TaskSetup] = {}
    for t in tasks(ctx):
        for method, _ in METHODS:
            spec = method_synthesis(ctx, t, method)
            if spec is not None and sketch_text(ctx, t, spec.layer) is not None:
                seen.setdefault(spec, t)
        for _, _, spec in pruning_syntheses(ctx, t):
            seen.setdefault(spec, t)
    return [(t, spec) for spec, t in seen.items()]


@table("synthesis_cost")
def synthesis_cost(ctx: Context) -> Doc:
    columns = [column("task", "task"), column("layer", "layer"), column("pruning", "pruning"),
               column("depth", "depth"), column("rows", "rows"), column("features", "features kept"),
               column("seconds", "synthesis"), column("wall", "process wall time"), column("workers", "workers"),
               column("memory", "peak memory"), column("accuracy", "training accuracy")]
    rows = []
    for t, spec in all_syntheses(ctx):
        value = synthesis(ctx, t, spec)
        cells: dict[str, Value] = {"task": text(t.title), "layer": text(spec.layer), "pruning": text(spec.pruning),
                                   "depth": count(spec.depth),
                                   # cells cached before synthesis had workers ran with 1
                                   "workers": count(int(value.get("workers", 1)))}
        if is_status(value):
            for k in ("rows", "features", "seconds", "accuracy"):
                cells[k] = value
            cells["wall"] = number(float(value.get("wall_s", 0.0)), "s")
            cells["memory"] = (number(float(value["peak_rss_mb"]), "MB", 0) if "peak_rss_mb" in value
                               else value)
        else:
            fs = value["features"]
            cells["rows"] = count(int(value["rows"]))
            cells["features"] = (count(int(fs["enumerated"]), truncated=bool(fs["truncated"]))
                                 if isinstance(fs, dict) else text("–"))
            cells["seconds"] = number(float(value["synth_s"]), "s")
            cells["wall"] = number(float(value["wall_s"]), "s")
            cells["memory"] = number(float(value["peak_rss_mb"]), "MB", 0)
            cells["accuracy"] = number(float(value["training"]["accuracy"]), "", 4)
        rows.append(row(f"{t.key}_{spec.layer}_{spec.pruning}_{spec.depth}", cells))
    notes = [
        "Synthesis: wall time of `ldips.synth.run.synthesize` in its own process; process wall time adds "
        "start-up and reading the files. Peak memory: the process's maximum resident set (VmHWM), "
        "Python, numpy and Z3 included; with workers (a local pool growing the cross-validation folds; "
        "the program is the same for any number) each worker holds the candidate tables besides.",
        f"Budget: {ctx.scale.synth_seconds:g} s and {ctx.scale.synth_memory_mb} MB of address space per synthesis.",
        "Measured on a machine shared with other work: compare within one run.",
    ]
    return document(ctx, "synthesis_cost", "Synthesis cost", "Time and memory of every synthesis in the run.",
                    columns, rows, notes=notes)


__all__ = ["TABLES", "table", "document", "status"]
