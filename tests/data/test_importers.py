"""Import formats are a registry (ldips.data.importers.FORMATS): each entry is an
``ldips import`` command, and a new format is its entry plus its module."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import pytest

from conftest import run_cli as run
from ldips import cli
from ldips.data.importers import BY_NAME, FORMATS, ExtraInput, Format, Imported
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.header import Header
from ldips.lang.source import SourceFile


def test_every_format_is_an_import_command_that_resolves() -> None:
    assert set(cli.import_group.commands) == {f.name for f in FORMATS} == set(BY_NAME)
    for f in FORMATS:
        assert callable(f.importer())


def _tsv_run(sources: Sequence[SourceFile] | Sequence[str], extras: Mapping[str, SourceFile | None],
             diags: Diagnostics, progress=None) -> Imported | None:  # noqa: ANN001
    """A toy format: lines ``start next gap`` separated by tabs, one episode per file."""
    files = [s for s in sources if isinstance(s, SourceFile)]
    rows = [ln.split("\t") for src in files for ln in src.text.splitlines() if ln.strip()]
    if not rows:
        diags.add("E610", files[0].name, message="no rows")
        return None
    csv = ["episode,start,next,gap[m]\n"] + [f"0,{a},{b},{g}\n" for a, b, g in rows]
    header = Header(("Wait", "Go"), ())
    note = extras.get("units")
    return Imported(header, "actions Wait, Go\ninput gap : num m\n", csv, len(rows), len(files),
                    counts=f"{len(rows)} toy decisions", facts={"units": None if note is None else note.text.strip()},
                    summary=" (toy)")


def test_a_new_format_is_its_entry_and_its_function(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    toy = Format("toy", f"{__name__}:_tsv_run", "Import toy TSV RUNS.\n\nOne episode per file.",
                 recordings="runs", extras=(ExtraInput("--units", "units", "a units file"),))
    monkeypatch.setitem(BY_NAME, "toy", toy)
    cli._import_command(toy)
    try:
        (tmp_path / "a.tsv").write_text("Wait\tGo\t5\nGo\tGo\t3\n")
        (tmp_path / "u.txt").write_text("metres\n")
        r = run("import", "toy", str(tmp_path / "a.tsv"), "--units", str(tmp_path / "u.txt"),
                "-o", str(tmp_path / "d.csv"), "--header", str(tmp_path / "h.asp"), "--format", "json")
        assert r.exit_code == 0, r.output
        assert '"units": "metres"' in r.stdout and '"rows": 2' in r.stdout
        assert (tmp_path / "d.csv").read_text().startswith("episode,start,next,gap[m]\n0,Wait,Go,5")
        assert "Import toy TSV RUNS." in run("import", "toy", "--help").stdout
        r = run("import", "toy", str(tmp_path / "a.tsv"), "-o", str(tmp_path / "e.csv"), "--header", str(tmp_path / "e.asp"))
        assert r.exit_code == 0 and "wrote " + str(tmp_path / "e.csv") + ": 2 toy decisions; wrote" in r.stderr
        assert "2 actions (Wait, Go), 0 inputs (toy)" in r.stderr
    finally:
        del cli.import_group.commands["toy"]
