"""``ldips import pips``: the command line over :func:`ldips.pips.import_pips`.

Takes: pips examples files (one episode each, in the order given), an
optional ``--library``, and the two outputs ``-o OUT.csv --header OUT.asp``.
Returns: exit status 0 (both files written, atomically), 1 (the input has
errors; diagnostics on stderr, nothing written), 2 (usage error, an
unreadable file, or an output that exists without ``--force``).

``import_group`` is the ``ldips import`` group; :mod:`ldips.cli` adds it to
its main group. This module does not import :mod:`ldips.cli` (that would
be circular), and the import stage itself is loaded only when run.
"""

from __future__ import annotations

import sys
from pathlib import Path

import click

from ldips.diagnostics import Diagnostic, Diagnostics, render_text
from ldips.source import SourceFile

EXIT_ERRORS, EXIT_USAGE = 1, 2
#: Longer source lines are not echoed under a diagnostic (a minified JSON file is one line).
_MAX_ECHO = 200


def _render(d: Diagnostic, sources: dict[str, SourceFile]) -> str:
    src = sources.get(d.file)
    if src is not None and d.span.line and len(src.line_text(d.span.line)) > _MAX_ECHO:
        src = None
    return render_text(d, src)


@click.command(name="pips")
@click.argument("examples", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("--library", type=click.Path(dir_okay=False), help="pips operator library (JSON) for the `ops` line")
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False), help="the demonstration CSV to write")
@click.option("--header", "header_out", required=True, type=click.Path(dir_okay=False), help="the .asp header to write")
@click.option("--force", is_flag=True, help="replace OUTPUT and HEADER if they exist")
def pips(examples: tuple[str, ...], library: str | None, output: str, header_out: str, force: bool) -> None:
    """Import pips JSON EXAMPLES (one episode per file) as a CSV and an .asp header."""
    from ldips import api
    from ldips.files import atomic_write
    from ldips.pips import import_pips

    inputs = [*examples, *([library] if library else [])]
    if Path(output).resolve() == Path(header_out).resolve():
        raise click.UsageError("-o and --header name the same file")
    for out in (output, header_out):
        target = Path(out).resolve()
        if any(Path(p).resolve() == target for p in inputs):
            raise click.UsageError(f"output {out} is one of the inputs; refusing to overwrite it")
        if target.is_dir():
            raise click.UsageError(f"output {out} is a directory")
        if target.exists() and not force:
            raise click.UsageError(f"{out} exists; use --force to replace it")
    try:
        sources = [api.read_source(p) for p in examples]
        lib = api.read_source(library) if library else None
        diags = Diagnostics()
        result = import_pips(sources, lib, diags)
        by_name = {s.name: s for s in [*sources, *([lib] if lib else [])]}
        for d in diags:
            click.echo(_render(d, by_name), err=True)
        if result is None:
            sys.exit(EXIT_ERRORS)
        atomic_write(output, result.csv_text())
        atomic_write(header_out, result.header_text)
    except api.UnreadableFile as e:
        click.echo(f"ldips: error: {e}", err=True)
        sys.exit(EXIT_USAGE)
    except OSError as e:  # the outputs' directory is missing or not writable
        click.echo(f"ldips: error: cannot write: {e.strerror or e} ({e.filename or output})", err=True)
        sys.exit(EXIT_USAGE)
    except KeyboardInterrupt:
        click.echo("ldips: interrupted", err=True)
        sys.exit(130)
    h = result.header
    click.echo(f"wrote {output}: {result.rows} decisions in {len(examples)} episode{'s' if len(examples) > 1 else ''}; "
               f"wrote {header_out}: {len(h.actions)} actions ({', '.join(h.actions)}), {len(h.inputs)} inputs"
               + (f", ops {', '.join(h.ops)}" if library else ""), err=True)


import_group = click.Group(name="import", help="Import demonstrations recorded in other formats.")
import_group.add_command(pips)
