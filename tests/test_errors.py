"""One error root: every exception ldips defines is an LdipsError with its exit status,
and the CLI turns any of them into that status and one line."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

from conftest import ROOT, run_cli as run
from ldips import errors
from ldips.lang.diagnostics import EXIT_ERRORS, EXIT_USAGE


def _exception_classes() -> list[tuple[str, str]]:
    """(module, class) of every class in ldips/ whose bases name an Exception or an Error."""
    found = []
    for path in sorted((ROOT / "ldips").rglob("*.py")):
        module = ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ClassDef) and any(
                    (b.id if isinstance(b, ast.Name) else b.attr if isinstance(b, ast.Attribute) else "")
                    .endswith(("Error", "Exception", "Extra")) for b in node.bases):
                found.append((module, node.name))
    return found


def test_every_exception_ldips_defines_is_an_ldips_error() -> None:
    classes = _exception_classes()
    assert len(classes) >= 8  # the scan finds them (errors.py alone holds seven)
    for module, name in classes:
        cls = getattr(importlib.import_module(module), name)
        assert issubclass(cls, errors.LdipsError), f"{module}.{name} is not an LdipsError"
        assert cls.exit_status in (EXIT_ERRORS, EXIT_USAGE), f"{module}.{name}"


@pytest.mark.parametrize("cls, status", [(errors.UsageError, 2), (errors.InputError, 2), (errors.OutputError, 2),
                                         (errors.SynthesisError, 1), (errors.ProgramError, 1)])
def test_the_cli_exits_with_the_status_the_error_carries(monkeypatch: pytest.MonkeyPatch, cls: type,
                                                         status: int) -> None:
    """The one ``except`` of the CLI: whatever the error, its own status and message."""
    from ldips import api

    def refuse(*_args: object, **_kwargs: object) -> None:
        raise cls("refused here")

    monkeypatch.setattr(api, "read_sources", refuse)
    r = run("check", str(Path(ROOT / "sketches" / "kick.asp")))
    assert r.exit_code == status and r.stderr.strip() == "ldips: error: refused here"


def test_a_missing_extra_is_still_an_import_error() -> None:
    e = errors.MissingExtra("ray", "ray", "--executor ray")
    assert isinstance(e, ImportError) and e.name == "ray" and e.exit_status == EXIT_USAGE
    assert str(e) == "--executor ray needs the Python package 'ray', which is not installed; " \
                     "install it with: pip install 'ldips[ray]'"
