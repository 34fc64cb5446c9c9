"""Documents -> Markdown and plots; and the check that a document is well-formed.

Stage: reproduction, output.
Takes: a table document (JSON-able dict, as :mod:`ldips.reproduce.tables`
builds it and ``results/NAME.json`` stores it).
Returns: Markdown text (:func:`markdown`), PNG files (:data:`PLOTS`,
matplotlib with the Agg backend, imported lazily), or a ValueError naming
the first malformed part (:func:`validate`).

Only the document is read: every number in the Markdown and the plots
comes from the JSON the run wrote (``python -m ldips.reproduce --render``
redraws them from the files alone).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any
from pathlib import Path

Doc = Mapping[str, Any]  # a JSON object

CELL_TYPES = ("text", "count", "number", "paper", "success", "status", "synthesis", "baseline")
STATUSES = ("skipped", "over_time", "over_memory", "failed")
_TOP = ("table", "title", "description", "scale", "command", "columns", "rows", "extra_tables", "code", "notes",
        "plots", "data")


# -- validation ------------------------------------------------------------------------------------
def validate(doc: Doc) -> None:
    """ValueError unless ``doc`` has every part a table document has, each well-formed."""
    for k in _TOP:
        if k not in doc:
            raise ValueError(f"document has no {k!r}")
    for k in ("table", "title", "description", "scale", "command"):
        if not isinstance(doc[k], str):
            raise ValueError(f"{k!r} is not a string")
    _validate_table(doc, str(doc["table"]))
    for i, extra in enumerate(doc["extra_tables"]):
        if not isinstance(extra.get("title"), str):
            raise ValueError(f"extra table {i} has no title")
        _validate_table(extra, f"{doc['table']}.extra[{i}]")
    for i, block in enumerate(doc["code"]):
        if not (isinstance(block.get("title"), str) and isinstance(block.get("text"), str)):
            raise ValueError(f"code block {i} needs a title and a text")
    if not all(isinstance(n, str) for n in doc["notes"]):
        raise ValueError("notes must be strings")
    if not all(isinstance(p, str) and p.endswith(".png") for p in doc["plots"]):
        raise ValueError("plots must be .png file names")


def _validate_table(t: Mapping[str, Any], where: str) -> None:
    columns = t.get("columns")
    rows = t.get("rows")
    if not isinstance(columns, list) or not columns:
        raise ValueError(f"{where}: no columns")
    keys = []
    for c in columns:
        if not (isinstance(c, dict) and isinstance(c.get("key"), str) and isinstance(c.get("title"), str)):
            raise ValueError(f"{where}: a column needs a key and a title: {c!r}")
        keys.append(c["key"])
    if not isinstance(rows, list):
        raise ValueError(f"{where}: rows is not a list")
    for r in rows:
        if not (isinstance(r, dict) and isinstance(r.get("key"), str) and isinstance(r.get("cells"), dict)):
            raise ValueError(f"{where}: a row needs a key and cells: {r!r}")
        unknown = set(r["cells"]) - set(keys)
        if unknown:
            raise ValueError(f"{where}: row {r['key']} has cells for no column: {sorted(unknown)}")
        for k, cell in r["cells"].items():
            validate_cell(cell, f"{where}: row {r['key']}, column {k}")


def validate_cell(cell: object, where: str = "cell") -> None:
    if not isinstance(cell, dict) or cell.get("type") not in CELL_TYPES:
        raise ValueError(f"{where}: not a cell: {cell!r}")
    kind = cell["type"]
    if kind == "success":
        rate, ci, n = cell.get("success_rate"), cell.get("ci95"), cell.get("episodes")
        if not (isinstance(rate, (int, float)) and 0.0 <= rate <= 1.0):
            raise ValueError(f"{where}: success_rate {rate!r} is not a rate")
        if not (isinstance(n, int) and n >= 0):
            raise ValueError(f"{where}: episodes {n!r} is not a count")
        if not (isinstance(ci, list) and len(ci) == 2 and all(isinstance(x, (int, float)) for x in ci)
                and 0.0 <= ci[0] <= rate + 1e-12 and rate - 1e-12 <= ci[1] <= 1.0):
            raise ValueError(f"{where}: ci95 {ci!r} does not bracket {rate!r}")
        if "sd" in cell and not (isinstance(cell["sd"], (int, float)) and cell["sd"] >= 0
                                 and isinstance(cell.get("per_seed"), list)):
            raise ValueError(f"{where}: a cell over seeds needs sd >= 0 and per_seed: {cell!r}")
    if "paper_id" in cell:
        paper = cell.get("paper")
        if not isinstance(cell["paper_id"], str) or (paper is not None and not isinstance(paper, (int, float))):
            raise ValueError(f"{where}: paper value {paper!r} ({cell.get('paper_id')!r})")
    elif kind == "status":
        if cell.get("status") not in STATUSES or not isinstance(cell.get("reason"), str):
            raise ValueError(f"{where}: a status cell needs a known status and a reason: {cell!r}")
    elif kind == "count":
        if not isinstance(cell.get("value"), int) or cell["value"] < 0:
            raise ValueError(f"{where}: count {cell.get('value')!r}")
    elif kind == "number":
        if not isinstance(cell.get("value"), (int, float)) or not isinstance(cell.get("unit"), str):
            raise ValueError(f"{where}: number {cell!r}")
    elif kind == "paper":
        if cell.get("value") is not None and not isinstance(cell["value"], (int, float)):
            raise ValueError(f"{where}: paper value {cell.get('value')!r}")
    elif kind == "text":
        if not isinstance(cell.get("value"), str):
            raise ValueError(f"{where}: text {cell.get('value')!r}")


# -- Markdown ----------------------------------------------------------------------------------------
_STATUS_TEXT = {"skipped": "n/a", "over_time": "over budget", "over_memory": "over budget", "failed": "failed"}


class _Footnotes:
    def __init__(self) -> None:
        self.reasons: list[str] = []

    def mark(self, reason: str) -> str:
        if reason not in self.reasons:
            self.reasons.append(reason)
        return f"[{self.reasons.index(reason) + 1}]"


def format_cell(cell: Mapping[str, Any], notes: _Footnotes | None = None) -> str:
    kind = cell.get("type")
    if kind == "success":
        rate, lo, hi = float(cell["success_rate"]), float(cell["ci95"][0]), float(cell["ci95"][1])
        spread = f" ± {100 * float(cell['sd']):.1f}" if "sd" in cell else ""
        out = f"{100 * rate:.1f}%{spread} ({100 * lo:.1f}–{100 * hi:.1f})"
        if cell.get("note") and notes is not None:
            out += " " + notes.mark(str(cell["note"]))
        return out
    if kind == "status":
        label = _STATUS_TEXT[str(cell["status"])]
        return f"{label} {notes.mark(str(cell['reason']))}" if notes is not None else f"{label}: {cell['reason']}"
    if kind == "count":
        return f"≥ {cell['value']:,} (truncated)" if cell.get("truncated") else f"{cell['value']:,}"
    if kind == "number":
        digits = int(cell.get("digits", 2))
        unit = str(cell["unit"])
        return f"{float(cell['value']):.{digits}f}" + (f" {unit}" if unit else "")
    if kind == "paper":
        v = cell.get("value")
        if v is None:
            return "–"
        return f"{v:,}" if cell.get("kind") == "count" else f"{100 * float(v):.0f}%"
    if kind == "text":
        return str(cell["value"])
    return "?"


def _escape(s: str) -> str:
    return s.replace("|", "\\|")


def _table(t: Mapping[str, Any], notes: _Footnotes) -> list[str]:
    cols = t["columns"]
    lines = ["| " + " | ".join(_escape(str(c["title"])) for c in cols) + " |",
             "| " + " | ".join("---" for _ in cols) + " |"]
    for r in t["rows"]:
        cells = r["cells"]
        lines.append("| " + " | ".join(_escape(format_cell(cells[c["key"]], notes)) if c["key"] in cells else ""
                                       for c in cols) + " |")
    return lines


def markdown(doc: Doc) -> str:
    """The document as Markdown: title, description, tables, footnotes, programs, notes, plots."""
    notes = _Footnotes()
    out = [f"# {doc['title']}", "", str(doc["description"]), "",
           f"Scale `{doc['scale']}`; regenerate with `{doc['command']}`. Every number below is read from "
           f"`{doc['table']}.json`, written by that run.", ""]
    out += _table(doc, notes)
    for extra in doc["extra_tables"]:
        out += ["", f"## {extra['title']}", ""]
        out += _table(extra, notes)
    if notes.reasons:
        out += [""] + [f"[{i}] {r}  " for i, r in enumerate(notes.reasons, 1)]
    for block in doc["code"]:
        out += ["", f"**{block['title']}**", "", "```", str(block["text"]).rstrip("\n"), "```"]
    if doc["notes"]:
        out += ["", "## Notes", ""] + [f"* {n}" for n in doc["notes"]]
    for plot in doc["plots"]:
        out += ["", f"![{doc['title']}]({plot})"]
    return "\n".join(out).rstrip() + "\n"


# -- plots ------------------------------------------------------------------------------------------
def _pyplot():  # noqa: ANN202
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> None:  # noqa: ANN001
    fig.savefig(path, dpi=100, bbox_inches="tight", metadata={"Software": None})
    _pyplot().close(fig)


def plot_success_rates(doc: Doc, out: Path) -> list[str]:
    plt = _pyplot()
    task_cols = [c for c in doc["columns"] if c["key"] != "method" and not c["key"].endswith("_paper")]
    rows = doc["rows"]
    fig, ax = plt.subplots(figsize=(max(6, 2.4 * len(task_cols)), 4))
    width = 0.8 / max(len(rows), 1)
    for i, r in enumerate(rows):
        xs: list[float] = []
        ys: list[float] = []
        err: list[list[float]] = [[], []]
        for j, c in enumerate(task_cols):
            cell = r["cells"].get(c["key"], {})
            if cell.get("type") != "success":
                continue
            rate, (lo, hi) = cell["success_rate"], cell["ci95"]
            xs.append(j + (i - (len(rows) - 1) / 2) * width)
            ys.append(100 * rate)
            err[0].append(max(0.0, 100 * (rate - lo)))  # the interval brackets the rate up to rounding
            err[1].append(max(0.0, 100 * (hi - rate)))
        ax.bar(xs, ys, width, yerr=err, capsize=2, label=r["cells"]["method"]["value"])
    ax.set_xticks(range(len(task_cols)), [c["title"] for c in task_cols])
    ax.set_ylabel("success [%]")
    ax.set_ylim(0, 100)
    ax.legend(fontsize=7, ncols=2, loc="upper center", bbox_to_anchor=(0.5, -0.12))
    ax.set_title(str(doc["title"]))
    _save(fig, out / "success_rates.png")
    return ["success_rates.png"]


def plot_data_efficiency(doc: Doc, out: Path) -> list[str]:
    plt = _pyplot()
    series = doc["data"]["series"]
    keys = list(series)
    fig, axes = plt.subplots(1, max(len(keys), 1), figsize=(5 * max(len(keys), 1), 3.6), squeeze=False)
    for ax, key in zip(axes[0], keys):
        s = series[key]
        curve = s["lstm"]
        if curve:
            x = [p["examples"] for p in curve]
            y = [100 * p["success_rate"] for p in curve]
            yerr = [[max(0.0, 100 * (p["success_rate"] - p["ci95"][0])) for p in curve],
                    [max(0.0, 100 * (p["ci95"][1] - p["success_rate"])) for p in curve]]
            ax.errorbar(x, y, yerr=yerr, marker="o", capsize=3, label="LSTM (recorded sets)")
        if "L3" in s:
            p = s["L3"]
            ax.errorbar([p["examples"]], [100 * p["success_rate"]],
                        yerr=[[max(0.0, 100 * (p["success_rate"] - p["ci95"][0]))],
                              [max(0.0, 100 * (p["ci95"][1] - p["success_rate"]))]],
                        marker="*", ms=14, color="C3", capsize=3, linestyle="none", label="LDIPS-L3 (bundled set)")
        if "reference" in s:
            ax.axhline(100 * s["reference"]["success_rate"], color="gray", linestyle="--", label="reference")
        ax.set_xscale("log")
        ax.set_ylim(0, 100)
        ax.set_xlabel("training examples (decisions)")
        ax.set_ylabel("success [%]")
        ax.set_title(f"{s['title']} ({s['test_episodes']} test problems)")
        ax.legend(fontsize=8, loc="lower right")
    _save(fig, out / "data_efficiency.png")
    return ["data_efficiency.png"]


def plot_heatmap(doc: Doc, out: Path) -> list[str]:
    import numpy as np

    plt = _pyplot()
    data = doc["data"]
    maps = data["maps"]
    length, width = data["field_m"]
    starts = np.array(data["training_starts"], dtype=float).reshape(-1, 2)
    panels = list(maps) or ["none"]
    fig, axes = plt.subplots(1, len(panels), figsize=(4.6 * len(panels), 3.6), squeeze=False)
    image = None
    overall = {r["key"]: r["cells"]["success"] for r in doc["rows"]}
    for ax, key in zip(axes[0], panels):
        ax.set_xlim(-length / 2, length / 2)
        ax.set_ylim(-width / 2, width / 2)
        ax.set_aspect("equal")
        ax.set_facecolor("0.85")  # cells no problem started from
        if key in maps:
            rate = np.array([[np.nan if v is None else v for v in col] for col in maps[key]["rates"]], dtype=float)
            image = ax.imshow(rate.T, origin="lower", extent=(-length / 2, length / 2, -width / 2, width / 2),
                              cmap="viridis", vmin=0.0, vmax=1.0, interpolation="nearest")
            cell = overall.get(key, {})
            label = f" {100 * cell['success_rate']:.1f}%" if cell.get("type") == "success" else ""
            ax.set_title(f"{maps[key]['title']}{label}", fontsize=10)
        ax.plot([length / 2, length / 2], [-0.5, 0.5], color="white", lw=4)  # the goal attacked
        ax.plot(0, 0, marker="o", color="white", mec="black", ms=6)  # robot start
        if len(starts):
            ax.plot(starts[:, 0], starts[:, 1], "x", color="red", ms=7, mew=2, label="training starts")
        ax.set_xticks([])
        ax.set_yticks([])
    if image is not None:
        fig.colorbar(image, ax=list(axes[0]), fraction=0.02, pad=0.02, label="success rate")
    _save(fig, out / "heatmap.png")
    return ["heatmap.png"]


#: table name -> plot function (document, output directory) -> files written.
PLOTS: dict[str, Callable[[Doc, Path], list[str]]] = {
    "success_rates": plot_success_rates,
    "data_efficiency": plot_data_efficiency,
    "heatmap": plot_heatmap,
}
