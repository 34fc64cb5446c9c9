"""``python -m ldips.reproduce``: run the reproduction (see ``docs/reproduce.md``).

Exit status: 0 when every table was written; 1 when a cell raised (its
table says ``failed`` and why; cells over their budget or skipped for a
missing library are results, not failures); 2 for usage errors.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any


def main(argv: list[str] | None = None) -> int:
    from ldips.reproduce import SCALES, repository_root, reproduce, rerender
    from ldips.reproduce.cells import Log
    from ldips.reproduce.tables import TABLES

    ap = argparse.ArgumentParser(prog="python -m ldips.reproduce", description=__doc__.splitlines()[0])
    ap.add_argument("--scale", choices=list(SCALES), default="full", help="how large a run (default: full)")
    ap.add_argument("--out", type=Path, default=None, help="output directory (default: results/, or "
                    "out/reproduce-SCALE for other scales)")
    ap.add_argument("--cache", type=Path, default=None, help="cell cache directory (default: OUT/.cache)")
    ap.add_argument("--no-cache", action="store_true", help="compute every cell, store nothing")
    ap.add_argument("--only", nargs="+", metavar="TABLE", choices=list(TABLES), help="just these tables")
    ap.add_argument("--workers", type=int, default=None, help="simulator processes (default: the scale's)")
    ap.add_argument("--executor", choices=["local", "ray"], default="local",
                    help="who runs the episodes: one local pool for the whole run, or Ray (default: local)")
    ap.add_argument("--address", default=None, help="Ray: the cluster to join (default: $RAY_ADDRESS, else a "
                    "new local Ray)")
    ap.add_argument("--test-episodes", type=int, default=None, metavar="N",
                    help="Table 1 and 2 test problems per task (default: the scale's; full: the standard sets)")
    ap.add_argument("--synth-seconds", type=float, default=None, help="time budget of each synthesis")
    ap.add_argument("--synth-memory-mb", type=int, default=None, help="memory budget of each synthesis")
    ap.add_argument("--render", action="store_true", help="only redraw OUT/*.md and plots from OUT/*.json")
    ap.add_argument("--readme", action="store_true",
                    help="only rewrite README.md's Results section from OUT/*.json (ldips.reproduce.readme)")
    ap.add_argument("--list", action="store_true", help="list the tables and exit")
    ap.add_argument("--quiet", action="store_true", help="no progress on stderr")
    args = ap.parse_args(argv)

    if args.list:
        for name in TABLES:
            print(name)
        return 0
    scale = SCALES[args.scale]
    changes: dict[str, Any] = {k: v for k, v in (("workers", args.workers), ("synth_seconds", args.synth_seconds),
                                 ("synth_memory_mb", args.synth_memory_mb)) if v is not None}
    if args.test_episodes is not None:
        changes["test_episodes"] = {key: args.test_episodes for key in scale.test_episodes}
    if changes:
        scale = replace(scale, **changes)
    root = repository_root()
    out = args.out or (root / "results" if scale.name == "full" else root / "out" / f"reproduce-{scale.name}")
    if args.render:
        for name in rerender(out):
            print(out / name)
        return 0
    if args.readme:
        from ldips.reproduce import _atomic
        from ldips.reproduce.readme import updated

        readme = root / "README.md"
        try:
            text = updated(readme.read_text(encoding="utf-8"), out, str(out.relative_to(root)) if
                           out.is_relative_to(root) else str(out))
        except (OSError, ValueError, KeyError) as e:
            print(f"python -m ldips.reproduce --readme: {e}", file=sys.stderr)
            return 1
        _atomic(readme, text)
        print(readme)
        return 0
    cache = None if args.no_cache else (args.cache or out / ".cache")
    log = Log(quiet=args.quiet)
    command = "python -m ldips.reproduce" + ("" if scale.name == "full" else f" --scale {scale.name}")
    if args.address is not None and args.executor != "ray":
        ap.error("--address is for --executor ray")
    from ldips.infra.executor import make_executor
    from ldips.errors import LdipsError

    try:
        executor = make_executor(args.executor, workers=scale.workers, address=args.address)
    except LdipsError as e:
        ap.error(str(e))
    try:
        with executor:
            docs = reproduce(scale, out, cache=cache, root=root, only=args.only, log=log, command=command,
                             executor=executor)
    except KeyboardInterrupt:
        print("interrupted; computed cells are cached, run again to resume", file=sys.stderr)
        return 130
    for name, doc in docs.items():
        print(out / f"{name}.md")
        for plot in doc["plots"]:
            print(out / plot)
    log.line(f"done: {log.computed} cells computed, {log.cached} from the cache, {log.errors} failed")
    return 1 if log.errors else 0


if __name__ == "__main__":
    sys.exit(main())
