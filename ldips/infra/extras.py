"""Optional extras: which ``pip install 'ldips[EXTRA]'`` a missing module needs.

Takes: an ImportError (or a module name) raised where an optional dependency
is imported lazily.
Returns: :class:`MissingExtra`, an ImportError whose message names the extra
to install; the CLI turns it into exit 2 and that one line.
"""

from __future__ import annotations

import importlib

#: Top-level module -> the extra that installs it.
EXTRA_OF_MODULE: dict[str, str] = {
    "highway_env": "sim",
    "gymnasium": "sim",
    "pygame": "sim",
    "matplotlib": "sim",
    "PIL": "sim",
    "ray": "ray",
}


class MissingExtra(ImportError):
    """An optional dependency is not installed."""

    def __init__(self, module: str, extra: str, needed_for: str) -> None:
        self.module, self.extra, self.needed_for = module, extra, needed_for
        super().__init__(
            f"{needed_for} needs the Python package {module!r}, which is not installed; "
            f"install it with: pip install 'ldips[{extra}]'",
            name=module,
        )


def require(modules: tuple[str, ...], needed_for: str) -> None:
    """Import each module now, or raise :class:`MissingExtra` naming its extra."""
    for module in modules:
        try:
            importlib.import_module(module)
        except ImportError as e:
            raise as_missing_extra(e, needed_for) from e


def as_missing_extra(e: ImportError, needed_for: str) -> ImportError:
    """``e`` as a :class:`MissingExtra` when the missing module belongs to an extra, else ``e``."""
    if isinstance(e, MissingExtra):
        return e
    top = (e.name or "").split(".")[0]
    extra = EXTRA_OF_MODULE.get(top)
    return MissingExtra(top, extra, needed_for) if extra else e
