"""Optional extras: which ``pip install 'ldips[EXTRA]'`` a missing module needs.

Takes: an ImportError (or a module name) raised where an optional dependency
is imported lazily.
Returns: :class:`ldips.errors.MissingExtra`, an ImportError whose message names
the extra to install; the CLI turns it into exit 2 and that one line.
"""

from __future__ import annotations

import importlib

from ldips.errors import MissingExtra

#: Top-level module -> the extra that installs it.
EXTRA_OF_MODULE: dict[str, str] = {
    "highway_env": "sim",
    "gymnasium": "sim",
    "pygame": "sim",
    "matplotlib": "sim",
    "PIL": "sim",
    "ray": "ray",
}


def require(modules: tuple[str, ...], needed_for: str) -> None:
    """Import each module now, or raise :class:`MissingExtra` naming its extra."""
    for module in modules:
        try:
            importlib.import_module(module)
        except ImportError as e:
            raise as_missing_extra(e, needed_for) from e


def missing_extra(e: ImportError, needed_for: str, extra: str) -> MissingExtra:
    """``e`` as a :class:`MissingExtra`: of the module's own extra when it is listed,
    else of ``extra``."""
    found = as_missing_extra(e, needed_for)
    return found if isinstance(found, MissingExtra) else MissingExtra(e.name or str(e), extra, needed_for)


def as_missing_extra(e: ImportError, needed_for: str) -> ImportError:
    """``e`` as a :class:`MissingExtra` when the missing module belongs to an extra, else ``e``."""
    if isinstance(e, MissingExtra):
        return e
    top = (e.name or "").split(".")[0]
    extra = EXTRA_OF_MODULE.get(top)
    return MissingExtra(top, extra, needed_for) if extra else e
