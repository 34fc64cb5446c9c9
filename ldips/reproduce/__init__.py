"""Reproduce the paper's evaluation: tables, a heatmap and synthesis costs, from one command.

Stage: reproduction (``python -m ldips.reproduce``, ``make reproduce``,
``make reproduce-quick``; ``docs/reproduce.md``).
Takes: a :class:`~ldips.reproduce.plan.Scale` (``full``, ``quick``,
``tiny``), an output directory and a cache directory; the bundled
sketches and demonstrations of the repository.
Returns: for each table ``NAME`` of :data:`~ldips.reproduce.tables.TABLES`,
``NAME.json`` (every number), ``NAME.md`` (rendered from that JSON) and
its plots ``*.png``; :func:`reproduce` also returns the documents.

Modules, in pipeline order: :mod:`plan` (tasks and scales), :mod:`cache`
(content-addressed cells), :mod:`synth_worker` (synthesis in a child
process under a budget), :mod:`cells` (synthesis, training, recording and
run cells), :mod:`tables` (cells -> documents), :mod:`render` (documents
-> Markdown and PNG).
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from ldips.reproduce.cache import Cache
from ldips.reproduce.cells import Context, Log, dumps
from ldips.reproduce.plan import SCALES, Scale


def repository_root() -> Path:
    """The directory holding ``sketches/`` and ``demos/`` (the checkout ldips runs from)."""
    here = Path(__file__).resolve().parents[2]
    if (here / "sketches").is_dir() and (here / "demos").is_dir():
        return here
    return Path.cwd()


def reproduce(scale: Scale, out: str | Path, *, cache: str | Path | None, root: str | Path | None = None,
              only: Iterable[str] | None = None, log: Log | None = None, command: str | None = None,
              executor: Any = None) -> dict[str, dict]:
    """Compute the tables named in ``only`` (default: all) and write their files to ``out``.

    ``executor`` (:func:`ldips.infra.executor.make_executor`) runs every cell's
    episodes; None: each simulation starts a local pool of ``scale.workers``.
    The numbers do not depend on it."""
    from ldips.reproduce.tables import TABLES

    names = list(TABLES) if only is None else list(only)
    unknown = [n for n in names if n not in TABLES]
    if unknown:
        raise KeyError(f"unknown table {', '.join(unknown)}; known: {', '.join(TABLES)}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ctx = Context(Path(root) if root is not None else repository_root(), scale, Cache(cache), log or Log(),
                  command or f"python -m ldips.reproduce --scale {scale.name}", executor)
    docs = {}
    for name in names:
        ctx.log.line(f"== {name}")
        doc = TABLES[name](ctx)
        docs[name] = write(doc, out)
    return docs


def write(doc: dict, out: Path) -> dict:
    """Write ``NAME.json``, then the Markdown and plots rendered from what was written."""
    from ldips.reproduce.render import validate

    text = dumps(doc) + "\n"
    stored = json.loads(text)
    validate(stored)
    name = stored["table"]
    _atomic(out / f"{name}.json", text)
    render_files(stored, out)
    return stored


def render_files(doc: dict, out: Path) -> list[str]:
    """The Markdown and plots of a stored document; returns the files written."""
    from ldips.reproduce.render import PLOTS, markdown

    name = doc["table"]
    _atomic(out / f"{name}.md", markdown(doc))
    written = [f"{name}.md"]
    if name in PLOTS:
        written += PLOTS[name](doc, out)
    return written


def rerender(out: str | Path) -> list[str]:
    """Redraw every ``*.md`` and plot in ``out`` from the ``*.json`` files there alone."""
    from ldips.reproduce.render import validate

    written = []
    for path in sorted(Path(out).glob("*.json")):
        doc = json.loads(path.read_text())
        validate(doc)
        written += render_files(doc, Path(out))
    return written


def _atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)


__all__ = ["SCALES", "Scale", "reproduce", "rerender", "repository_root"]
