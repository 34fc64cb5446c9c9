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
    demonstrator,
    header,
    heatmap_rates,
    is_status,
    over_seeds,
    recorded,
    recorded_examples,
    reference,
    repaired,
    status,
    success,
    synthesis,
    synthesized,
    trained,
)
from ldips.reproduce.plan import SETTINGS, TASKS, TaskSetup, task_setup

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


# -- paper numbers beside ours ---------------------------------------------------------------
def with_paper(cell: Value, number: paper.Number | None) -> Value:
    """``cell`` with the paper's number it is compared with (``paper``, ``paper_id``); unchanged
    when the paper has none. Each paper number is attached to exactly one cell of ours."""
    if number is None:
        return cell
    return {**cell, "paper": number.value, "paper_id": number.id, "paper_kind": number.kind}


def paper_cell(number: paper.Number | None) -> Value:
    """The paper's number as a cell of its own column (a dash where it has none)."""
    return paper_value(None if number is None else number.value, "rate" if number is None else number.kind)


# -- Table 1 ---------------------------------------------------------------------------------------
METHODS: tuple[tuple[str, str], ...] = (
    ("reference", "Reference (hand-written)"),
    ("demonstrator", "Demonstrator (the training data)"),
    ("L1", "LDIPS-L1 (thresholds)"),
    ("L2", "LDIPS-L2 (sketch)"),
    ("L3", "LDIPS-L3 (header only)"),
    ("nodim", "NoDim (L3, no dimension pruning)"),
    ("lstm", "LSTM-Full"),
    ("tree_raw", "Tree, raw inputs"),
    ("tree_bank", "Tree, LDIPS feature bank"),
)


def method_synthesis(ctx: Context, setup: TaskSetup, method: str, setting: str = "human") -> Synthesis | None:
    depth = ctx.scale.depth[setup.key]
    return {
        "L1": Synthesis(setup.key, "L1", depth, setting=setting),
        "L2": Synthesis(setup.key, "L2", depth, setting=setting),
        "L3": Synthesis(setup.key, "L3", depth, setting=setting),
        "nodim": Synthesis(setup.key, "L3", depth, dim_pruning=False, setting=setting),
    }.get(method)


def lstm_full(ctx: Context, setup: TaskSetup, setting: str = "human", half: bool = False) -> TrainingSet | Value:
    """LSTM-Full's (or LSTM-Half's) training set: the first N decisions the setting's demonstrator
    records on training problems, N the paper's example count (``Scale.lstm_full_examples``)."""
    n = ctx.scale.lstm_full_examples[setup.key]
    return recorded_examples(ctx, setup, n // 2 if half else n, setting)


def method_policies(ctx: Context, setup: TaskSetup, method: str, setting: str = "human",
                    seeds: Sequence[int] | None = None) -> list[Policy | Value]:
    """The policies a Table 1 row plays on a task: one, or one per training seed for a baseline
    (each a status where there is none)."""
    if method == "reference":
        return [reference(ctx, setup)]
    if method == "demonstrator":
        return [demonstrator(ctx, setup, setting)]
    spec = method_synthesis(ctx, setup, method, setting)
    if spec is not None:
        return [synthesized(ctx, setup, spec)]
    seeds = ctx.scale.seeds if seeds is None else seeds
    data: TrainingSet | Value = lstm_full(ctx, setup, setting) if method == "lstm" else TrainingSet(setting=setting)
    if not isinstance(data, TrainingSet):
        return [dict(data)]
    return [baseline(ctx, setup, method, data, seed) for seed in seeds]


def method_policy(ctx: Context, setup: TaskSetup, method: str, setting: str = "human") -> Policy | Value:
    """The one policy of a Table 1 row (a baseline's first training seed)."""
    return method_policies(ctx, setup, method, setting)[0]


def method_success(ctx: Context, setup: TaskSetup, method: str, setting: str = "human", *,
                   seeds: Sequence[int] | None = None, physics: str | None = None,
                   episodes: int | None = None) -> Value:
    """A Table 1 cell: the method's success, over its training seeds for a baseline."""
    runs = [success(ctx, setup, p, physics=physics, episodes=episodes)
            for p in method_policies(ctx, setup, method, setting, seeds)]
    return runs[0] if method not in BASELINES else over_seeds(runs)


@table("success_rates")
def success_rates(ctx: Context) -> Doc:
    from ldips.envs import get_task

    columns = [column("method", "method")]
    for t in tasks(ctx):
        n = ctx.scale.episodes_for(t.key, get_task(t.env).standard_episodes)
        columns += [column(t.key, f"{t.title} (n={n}), {SETTINGS['human']}"), column(f"{t.key}_paper", "paper"),
                    column(f"{t.key}_exact", f"{t.title}, {SETTINGS['exact']}")]
    exact_seeds = ctx.scale.seeds[:1]
    rows, programs, validation = [], [], []
    for method, title in METHODS:
        cells: dict[str, Value] = {"method": text(title)}
        for t in tasks(ctx):
            number = paper.success(method, t.key)
            cells[t.key] = with_paper(method_success(ctx, t, method), number)
            cells[f"{t.key}_paper"] = paper_cell(number)
            if method == "reference":
                cells[f"{t.key}_exact"] = text("as beside")
            elif method == "demonstrator":
                cells[f"{t.key}_exact"] = text("the reference itself")
            else:
                cells[f"{t.key}_exact"] = method_success(ctx, t, method, "exact", seeds=exact_seeds)
            for setting in ("human", "exact"):
                spec = method_synthesis(ctx, t, method, setting)
                policy = method_policy(ctx, t, method, setting) if spec is not None else None
                if isinstance(policy, Policy) and policy.program is not None:
                    programs.append({"title": f"{t.title}, {title} ({SETTINGS[setting]})",
                                     "text": _policy_part(policy.program)})
            if method in BASELINES:
                validation.append(_validation_row(ctx, t, method))
        rows.append(row(method, cells))
    extra = [{
        "title": "Baselines: validation on held-out demonstration episodes (human-like setting, seed 0)",
        "columns": [column("task", "task"), column("baseline", "baseline"), column("accuracy", "held-out accuracy"),
                    column("balanced", "balanced accuracy"), column("transitions", "transition-balanced"),
                    column("changes", "action changes found"), column("model", "model chosen"),
                    column("seconds", "training")],
        "rows": validation,
    }]
    seeds = ", ".join(str(s) for s in ctx.scale.seeds)
    notes = [
        "Success: share of episodes that succeed (a goal; a completed pass), with its 95% Wilson interval, "
        "on the first n problems of the task's standard test set (seed as `ldips run`).",
        f"Main columns: every method learns from the {SETTINGS['human']}'s demonstrations — the reference "
        "played with a reaction delay, perception noise, hesitation and slips (`ldips demos --demonstrator "
        "human`, docs/demonstrators.md); its own success is the Demonstrator row. LDIPS synthesizes from "
        + ", ".join(f"{t.demos} ({t.trajectories} trajectories)" for t in tasks(ctx))
        + "; the trees train on the same files. The exact columns: the same methods on the reference's own "
        "recordings of the same problems (" + ", ".join(t.exact_demos for t in tasks(ctx)) + ").",
        "LSTM-Full: trained on the first N decisions the demonstrator records on training problems, N the "
        "paper's example count (" + ", ".join(f"{t.key} {ctx.scale.lstm_full_examples[t.key]:,}"
                                             for t in tasks(ctx)) + " at this scale); docs/baselines.md.",
        f"Baselines (LSTM, trees): trained with seeds {seeds} (the exact columns: seed {exact_seeds[0]}); a cell "
        "gives the mean, ± the standard deviation over seeds, and a 95% interval of the mean (Student's t "
        "over the seeds, at least the pooled Wilson interval). Action changes are weighted in the loss or "
        "fit and models are selected on held-out transition-balanced accuracy (docs/baselines.md).",
        "Feature depth: " + ", ".join(f"{t.key} {ctx.scale.depth[t.key]}" for t in tasks(ctx))
        + " (the paper: 3).",
        "NoDim programs may combine quantities of different dimensions (that is what dimension pruning "
        "prevents); the checker refuses them, so they are parsed and run by the same evaluator without it.",
        "Held-out accuracy: the LSTM's on the episodes held out for early stopping; a tree's pooled over "
        "the folds of its episode-wise cross-validation. \"Action changes found\": of the demonstrated rows "
        "where the demonstrator switched action, the share predicted. Transition-balanced: the mean over "
        "transitions (current -> next action) of the share predicted.",
        f"Paper: {paper.SOURCE}; its number agrees with ours when it lies inside our 95% interval.",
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
    data: TrainingSet | Value = lstm_full(ctx, setup) if kind == "lstm" else TrainingSet()
    value = trained(ctx, setup, kind, data, ctx.scale.seeds[0]) if isinstance(data, TrainingSet) else dict(data)
    cells: dict[str, Value] = {"task": text(setup.title), "baseline": text(BASELINES[kind])}
    if is_status(value):
        for k in ("accuracy", "balanced", "transitions", "changes", "model", "seconds"):
            cells[k] = value
        return row(f"{setup.key}_{kind}", cells)
    rep = value["report"]
    assert isinstance(rep, dict)
    held = rep["heldout"]
    cells["accuracy"] = number(held["accuracy"], "", 3)
    cells["balanced"] = number(held["balanced_accuracy"], "", 3)
    cells["transitions"] = number(held.get("transition_balanced", float("nan")), "", 3) \
        if "transition_balanced" in held else text("–")
    cells["changes"] = text(f"{held['change_recall']:.0%} of {held['changes']}")
    if kind == "lstm":
        cells["model"] = text(f"hidden {rep.get('hidden', rep['config']['hidden'])}, learning rate "
                              f"{rep.get('learning_rate', rep['config']['learning_rate']):g} (of "
                              f"{max(1, len(rep.get('tried', [])))} tried), best epoch {rep['best_epoch']} of "
                              f"{rep['epochs_run']}, {len(rep['heldout_episodes'])} of {rep['episodes']} "
                              f"episodes held out, {value['rows']:,} examples")
    else:
        bank = "" if rep["bank_depth"] is None else f" of depth {rep['bank_depth']}"
        cells["model"] = text(f"{rep['columns']} columns{bank}; max depth {rep['max_depth']}, min leaf "
                              f"{rep['min_leaf']} -> {rep['leaves']} leaves, depth {rep['depth']}")
    cells["seconds"] = number(rep["seconds"], "s", 1)
    return row(f"{setup.key}_{kind}", cells)


# -- Table 2 ---------------------------------------------------------------------------------------
#: The paper's four variants: (key, title, dimension pruning, signature pruning). Normal-form
#: deduplication (ours, not the paper's) is off in all four, and every depth is enumerated whole,
#: so that the count is what each pruning alone keeps.
PRUNINGS: tuple[tuple[str, str, bool, bool], ...] = (
    ("both", "dimensions and signatures", True, True),
    ("dimension", "dimensions only", True, False),
    ("signature", "signatures only", False, True),
    ("none", "none", False, False),
)


def pruning_syntheses(ctx: Context, setup: TaskSetup) -> list[tuple[str, str, Synthesis]]:
    depth = ctx.scale.depth[setup.key]
    return [(key, title, Synthesis(setup.key, "L3", depth, dim, sig, nf_pruning=False, whole_depths=True,
                                   bank_memory_mb=ctx.scale.bank_memory_mb))
            for key, title, dim, sig in PRUNINGS]


@table("features_enumerated")
def features_enumerated(ctx: Context) -> Doc:
    columns = [column("task", "task"), column("pruning", "pruning"), column("depth", "depth"),
               column("features", "features enumerated"), column("paper", "paper"),
               column("built", "candidates built"), column("seconds", "synthesis"),
               column("success", "success of the program"), column("success_paper", "paper")]
    rows = []
    for t in tasks(ctx):
        variants = [(key, title, spec) for key, title, spec in pruning_syntheses(ctx, t)]
        variants.append(("ours", "ours: dimensions, signatures and normal forms (Table 1's L3)",
                         Synthesis(t.key, "L3", ctx.scale.depth[t.key])))
        for key, title, spec in variants:
            value = synthesis(ctx, t, spec)
            counted = paper.features(key, t.key)
            rated = paper.pruned_success(key, t.key)
            cells: dict[str, Value] = {"task": text(t.title), "pruning": text(title), "depth": count(spec.depth),
                                       "paper": paper_cell(counted), "success_paper": paper_cell(rated)}
            if is_status(value):
                cells["features"] = with_paper(value, counted)
                cells["built"] = cells["seconds"] = value
                cells["success"] = with_paper(value, rated)
            else:
                fs = value["features"]
                assert isinstance(fs, dict)
                kept = sum(int(v) for v in fs["kept_by_depth"].values()) if "kept_by_depth" in fs \
                    else int(fs["enumerated"])
                built = sum(int(v) for v in fs["built_by_depth"].values()) if "built_by_depth" in fs else kept
                truncated = bool(fs["truncated"])
                cells["features"] = with_paper(count(kept, truncated=truncated), counted)
                cells["built"] = count(built, truncated=truncated)
                cells["seconds"] = number(float(value["synth_s"]), "s")
                if truncated and spec.whole_depths:
                    # The depth did not fit: the search is not over the variant's features.
                    cells["success"] = with_paper(status(
                        "over_memory", f"intractable: depth {spec.depth} enumerated whole does not fit the "
                        f"bank's {spec.bank_memory_mb:,} MB (stopped after {kept:,} features); no program is "
                        "reported"), rated)
                else:
                    cells["success"] = with_paper(success(ctx, t, synthesized(ctx, t, spec)), rated)
            rows.append(row(f"{t.key}_{key}", cells))
    budget = f"{ctx.scale.synth_seconds:g} s and {ctx.scale.synth_memory_mb:,} MB"
    spaces = [_feature_space(ctx, t) for t in tasks(ctx)]
    notes = [
        "Header-only (L3) synthesis from the bundled demonstrations (human-like setting) with each of the "
        "paper's combinations of dimension pruning (operators only on operands of matching dimensions) and "
        "signature pruning (one expression per distinct value vector).",
        "Features enumerated: the features (scalar and vector, every depth up to the table's) each variant "
        "keeps after its pruning — what the paper counts. In the paper's four variants our normal-form "
        "deduplication is off and every depth is enumerated whole (`ldips synth --no-nf-pruning "
        "--whole-depths`), so \"none\" keeps every type-correct expression. Candidates built: every "
        "type-correct expression the enumerator built (what dimension pruning removes is never built).",
        f"Every depth is enumerated whole within {ctx.scale.bank_memory_mb:,} MB for feature values; a "
        "variant whose depth does not fit is reported as intractable, with the count reached, and without a "
        "success rate (the paper's dash).",
        f"Budget per synthesis: {budget}; a cell over it says so.",
        "Success: as in Table 1, on the same problems; programs synthesized without dimension pruning are "
        "run without the dimension check (see Table 1).",
        "Feature spaces (inputs and operators of the L3 header): " + "; ".join(spaces) + ". The paper's "
        "(not published in full): its soccer tasks' robot and ball states and their vector operations, its "
        "passer's driving state.",
    ]
    return document(ctx, "features_enumerated", "Table 2 — features enumerated, by pruning",
                    "What dimensional analysis and signatures prune, and what the program found with each does.",
                    columns, rows, notes=notes)


def _feature_space(ctx: Context, setup: TaskSetup) -> str:
    h = header(ctx, setup)
    inputs = ", ".join(f"{name}" for name, _ in h.inputs)
    return f"{setup.key}: {len(h.inputs)} inputs ({inputs}), operators {', '.join(h.ops)}"


# -- Table 3 ---------------------------------------------------------------------------------------
#: The paper's rows: (key, title).
EFFICIENCY_ROWS: tuple[tuple[str, str], ...] = (
    ("lstm_full", "LSTM-Full"), ("lstm_half", "LSTM-Half"), ("lstm_synth", "LSTM-Synth"), ("ldips", "LDIPS-L3"))


@table("data_efficiency")
def data_efficiency(ctx: Context) -> Doc:
    from ldips.envs import get_task

    columns = [column("task", "task"), column("method", "method"), column("trajectories", "trajectories"),
               column("examples", "examples N"), column("examples_paper", "paper N"),
               column("accuracy", "held-out accuracy"), column("success", "success"),
               column("success_paper", "paper")]
    rows = []
    series: dict[str, object] = {}
    for key in ctx.scale.efficiency_tasks:
        t = task_setup(key)
        n = ctx.scale.efficiency_test_episodes.get(key)
        n = get_task(t.env).standard_episodes if n is None else int(n)
        points: dict[str, object] = {}
        for method, title in EFFICIENCY_ROWS:
            examples_p = paper.efficiency(method, key, "examples")
            success_p = paper.efficiency(method, key, "success")
            cells: dict[str, Value] = {"task": text(t.title), "method": text(title),
                                       "examples_paper": paper_cell(examples_p),
                                       "success_paper": paper_cell(success_p)}
            if method == "ldips":
                rows_n = _bundled_rows(ctx, t)
                cells["trajectories"] = count(t.trajectories)
                cells["examples"] = with_paper(count(rows_n), examples_p)
                cells["accuracy"] = text("–")
                cells["success"] = with_paper(method_success(ctx, t, "L3", episodes=n), success_p)
            else:
                data: TrainingSet | Value = (TrainingSet() if method == "lstm_synth"
                                             else lstm_full(ctx, t, half=method == "lstm_half"))
                if not isinstance(data, TrainingSet):
                    cells["trajectories"] = cells["examples"] = cells["accuracy"] = cells["success"] = dict(data)
                    rows.append(row(f"{key}_{method}", cells))
                    continue
                first = trained(ctx, t, "lstm", data, ctx.scale.seeds[0])
                if is_status(first):
                    cells["trajectories"] = cells["examples"] = cells["accuracy"] = first
                else:
                    cells["trajectories"] = count(int(first["report"]["episodes"]))
                    cells["examples"] = with_paper(count(int(first["rows"])), examples_p)
                    cells["accuracy"] = number(first["report"]["heldout"]["accuracy"], "", 3)
                runs = [success(ctx, t, baseline(ctx, t, "lstm", data, seed), episodes=n) for seed in ctx.scale.seeds]
                cells["success"] = with_paper(over_seeds(runs), success_p)
            if cells["success"].get("type") == "success" and cells["examples"].get("type") == "count":
                points[method] = {"examples": cells["examples"]["value"], "title": title,
                                  "success_rate": cells["success"]["success_rate"], "ci95": cells["success"]["ci95"]}
            rows.append(row(f"{key}_{method}", cells))
        curve = []
        for episodes in ctx.scale.efficiency_episodes[key]:
            rec = recorded(ctx, t, episodes)
            cells = {"task": text(t.title), "method": text("LSTM (curve, seed 0)"), "trajectories": count(episodes),
                     "examples_paper": text("–"), "success_paper": text("–")}
            if is_status(rec):
                cells["examples"] = cells["accuracy"] = cells["success"] = rec
                rows.append(row(f"{key}_lstm_{episodes}", cells))
                continue
            data = TrainingSet(recorded=str(rec["cell"]), episodes=episodes)
            model = trained(ctx, t, "lstm", data, ctx.scale.seeds[0])
            cells["examples"] = count(int(rec["rows"]))
            if is_status(model):
                cells["accuracy"] = cells["success"] = model
            else:
                rep = model["report"]
                assert isinstance(rep, dict)
                cells["accuracy"] = number(rep["heldout"]["accuracy"], "", 3)
                cells["success"] = success(ctx, t, baseline(ctx, t, "lstm", data, ctx.scale.seeds[0]), episodes=n)
                if not is_status(cells["success"]):
                    curve.append({"examples": int(rec["rows"]), "trajectories": episodes,
                                  "success_rate": cells["success"]["success_rate"],
                                  "ci95": cells["success"]["ci95"]})
            rows.append(row(f"{key}_lstm_{episodes}", cells))
        ref = success(ctx, t, reference(ctx, t), episodes=n)
        rows.append(row(f"{key}_reference", {"task": text(t.title), "method": text("Reference"),
                                             "trajectories": text("–"), "examples": text("–"),
                                             "examples_paper": text("–"), "accuracy": text("–"), "success": ref,
                                             "success_paper": text("–")}))
        if not is_status(ref):
            points["reference"] = {"success_rate": ref["success_rate"], "ci95": ref["ci95"]}
        series[key] = {"title": t.title, "test_episodes": n, "lstm": curve, **points}
    seeds = ", ".join(str(s) for s in ctx.scale.seeds)
    notes = [
        "LSTM training sets: the decisions the human-like demonstrator records on the task's training problems "
        "(its `train_seed`, apart from the test set), in problem order; every set is a prefix of the larger "
        "ones. LSTM-Full: the first N decisions, N the paper's example count (at this scale "
        + ", ".join(f"{k} {ctx.scale.lstm_full_examples[k]:,}" for k in ctx.scale.efficiency_tasks)
        + "); LSTM-Half: the first N/2; LSTM-Synth: the bundled demonstrations LDIPS uses. Examples: "
        "decisions (rows).",
        f"LSTM-Full, -Half and -Synth: trained with seeds {seeds}; mean ± standard deviation over seeds and a 95% "
        "interval of the mean (as Table 1). The curve's sizes: seed 0.",
        "LDIPS-L3: synthesized from the bundled demonstrations (Table 1's program).",
        f"Paper: {paper.SOURCE}; the paper's LDIPS and LSTM-Synth used 750 examples, ours the bundled files' rows.",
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
#: Table 4's programs: (method, title). The LSTM has no thresholds: it is not repaired (the paper's dash).
SIM_TO_REAL: tuple[tuple[str, str], ...] = (("reference", "Reference"), ("L3", "LDIPS-L3"), ("lstm", "LSTM-Full"))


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

    columns = [column("task", "task"), column("program", "program"),
               column("sim", "sim (default)"), column("sim_paper", "paper"),
               column("real", "real"), column("real_paper", "paper"),
               column("repaired", "repaired on the oracle's corrections, in real"),
               column("repaired_paper", "paper"),
               column("corrections", "the oracle's corrections"),
               column("agreement", "accuracy / balanced accuracy on them, before -> after"),
               column("chosen", "repair chosen (training problems in real)"),
               column("changes", "thresholds moved"),
               column("repaired_hand", "repaired on the hand demonstrator's runs, in real"),
               column("hand_changes", "thresholds moved (hand)")]
    rows: list[dict[str, object]] = []
    results: dict[str, dict[str, dict[str, Value]]] = {}
    code: list[dict[str, str]] = []
    dash = text("–")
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
                **{k: dash for k in ("sim_paper", "real_paper", "repaired", "repaired_paper", "corrections",
                                     "agreement", "chosen", "changes", "hand_changes")},
                "repaired_hand": text(f"its 10 runs in real: {hand_runs}")}))
        for method, title in SIM_TO_REAL:
            sim = method_success(ctx, t, method, seeds=ctx.scale.seeds[:1])
            real = method_success(ctx, t, method, physics="real", seeds=ctx.scale.seeds[:1])
            cells: dict[str, Value] = {"task": text(f"{t.title} (n={n})"), "program": text(title)}
            for key, value in (("sim", sim), ("real", real)):
                number_ = paper.sim_to_real(t.key, method, key)
                cells[key] = with_paper(value, number_)
                cells[f"{key}_paper"] = paper_cell(number_)
            repaired_p = paper.sim_to_real(t.key, method, "repaired")
            cells["repaired_paper"] = paper_cell(repaired_p)
            if method == "lstm":
                # No thresholds to move: not repaired, as in the paper.
                cells["repaired"] = with_paper(text("– (no thresholds)"), repaired_p)
                for k in ("corrections", "agreement", "chosen", "changes", "repaired_hand", "hand_changes"):
                    cells[k] = dash
                rows.append(row(f"{t.key}_{method}", cells))
                results.setdefault(t.key, {})[method] = {k: cells[k] for k in ("sim", "real", "repaired")}
                continue
            policy = method_policy(ctx, t, method)
            described = bundled
            if method == "reference":
                rep = repaired(ctx, t, policy, bundled)
            else:
                rep = corr = corrections(ctx, t, policy)
                if not is_status(corr):
                    described = f"{corr['episodes']} recorded trajectories, {corr['rows']} rows"
                    rep = repaired(ctx, t, policy, str(corr["path"]))
            if is_status(rep):
                cells["repaired"] = with_paper(rep, repaired_p)
                cells["corrections"] = cells["agreement"] = cells["chosen"] = cells["changes"] = rep
            else:
                fixed, moved = _repaired_in_real(ctx, t, f"{t.key} {method} repaired", rep)
                cells["repaired"], cells["changes"] = with_paper(fixed, repaired_p), moved
                cells["corrections"] = text(described)
                cells["agreement"] = text(_agreement(rep))
                cells["chosen"] = text(_chosen(rep))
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
        "weaker and noisier kicks, a slower robot, wheel slip), with 95% Wilson intervals. LDIPS-L3 and "
        "LSTM-Full are Table 1's (human-like setting; the LSTM's first seed).",
        f"Corrections: {ctx.scale.corrections_episodes} training problems played in `real` by the program, "
        "every state labelled with the action a look-ahead oracle in the `real` simulator finds best: that "
        "action taken now, the program going on from it (`ldips demos --physics real --oracle`); the oracle "
        "never sees the repaired program. The reference's are the bundled files ("
        + ", ".join(real_corrections_csv(t) for t in tasks(ctx) if t.env.startswith("soccer-"))
        + "); the L3 program's are recorded in the run"
        + ("" if not ctx.scale.oracle else f" (oracle settings at this scale: {dict(ctx.scale.oracle)})") + ".",
        "Repaired: `ldips repair PROGRAM CORRECTIONS --validate-env ENV --physics real --validate-episodes "
        f"{ctx.scale.validate_episodes}`: the repairs that agree with the corrections in different ways (the "
        "minimal moves, their feasible intervals' ends, each threshold capped at 10%, 25% or 50% of its value) "
        f"are each played on {ctx.scale.validate_episodes} *training* problems in `real`, and the best kept — "
        "never one that plays worse there than the program itself (then the program stays as it is). The "
        "accuracies are the chosen program's agreement with the corrections (balanced: the mean over actions).",
        "The LSTM has no thresholds: it is not repaired (the paper's dash).",
        "Hand demonstrator: the second kind of corrections, ten runs in `real` (the first ten training "
        "problems) of a program retuned by hand for `real` on training problems only (sketches/*_real_hand.asp "
        "say which and how; the reference's structure with other thresholds), recorded with `ldips demos "
        "--physics real --policy PROGRAM -n 10` (demos/*_real_hand.csv). Each program is repaired on those "
        "runs' decisions, validated as above, and run again in `real`.",
        f"Paper: {paper.SOURCE} (real robots); its repaired numbers are compared with the oracle column.",
    ]
    doc = document(ctx, "sim_to_real", "Table 4 — sim to real",
                   "Each soccer program in simulation, in the `real` profile, and in `real` after repair on "
                   "corrections recorded there.", columns, rows, notes=notes, code=code)
    doc["results"] = results  # {task: {program: {sim, real, repaired, repaired_hand}}}
    return doc


def _agreement(rep: Value) -> str:
    b, a = rep["before"], rep["after"]
    return (f"{b['accuracy']:.3f} / {b['balanced_accuracy']:.3f} -> {a['accuracy']:.3f} / "
            f"{a['balanced_accuracy']:.3f}")


def _chosen(rep: Value) -> str:
    tried = "; ".join(f"{c['label']} {100 * c['success']:.1f}%" for c in rep.get("candidates", []))
    return f"{rep.get('chosen', 'minimal')} ({tried})" if tried else str(rep.get("chosen", "minimal"))


def _repaired_in_real(ctx: Context, t: TaskSetup, label: str, rep: Value) -> tuple[Value, Value]:
    """A repair cell's program run in `real`, and the thresholds it moved."""
    fixed = Policy(label, program=str(rep["program"]))
    return success(ctx, t, fixed, physics="real"), text("; ".join(_moved(c) for c in rep["changes"]) or "none")


def _moved(change: Mapping[str, Any]) -> str:
    unit = "" if change["unit"] in ("1", "?") else f" {change['unit']}"
    where = f"{change['line']}:{change['column']} " if "line" in change else ""
    return f"{where}{change['comparison']}: {change['old']:g}{unit} -> {change['new']:g}{unit}"


# -- synthesis cost -------------------------------------------------------------------------------
def all_syntheses(ctx: Context) -> list[tuple[TaskSetup, Synthesis]]:
    """Every synthesis the tables use, once each (not those without a bundled sketch)."""
    from ldips.reproduce.cells import sketch_text

    seen: dict[Synthesis, TaskSetup] = {}
    for t in tasks(ctx):
        for method, _ in METHODS:
            for setting in SETTINGS:
                spec = method_synthesis(ctx, t, method, setting)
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
        pruning = spec.pruning + ("" if spec.nf_pruning else ", no normal forms") + (
            "" if spec.setting == "human" else f" ({SETTINGS[spec.setting]})")
        cells: dict[str, Value] = {"task": text(t.title), "layer": text(spec.layer), "pruning": text(pruning),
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
        rows.append(row(f"{t.key}_{spec.layer}_{spec.pruning}_{spec.depth}"
                        + ("" if spec.nf_pruning else "_nonf") + ("" if spec.setting == "human" else f"_{spec.setting}"),
                        cells))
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
