"""The cell cache: a computed cell is stored once, under a key of everything that determines it.

Stage: reproduction, storage.
Takes: a cell's kind and its parameters (JSON values: input files'
SHA-256, options, seeds, episode counts), plus a fingerprint of the code
and library versions that kind of cell depends on.
Returns: the stored record of a cell computed before, or None; and paths
for a cell's artifacts (trained policies, recorded demonstrations).

A record is one JSON file ``cells/<key>.json`` written atomically once the
cell is complete, so an interrupted run resumes at the first cell it had
not finished. Changing an input file, an option, a seed or the code a cell
depends on changes its key: the cell is computed again.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
from collections.abc import Mapping
from functools import cache
from pathlib import Path

from ldips.envs import REGISTRY

#: What each kind of cell depends on: folders and files under the ldips package
#: (a folder: every module in it and below). A stage folder a kind does not
#: list is code it never imports — running, recording and training do not
#: synthesize, so a change to the synthesis engine keeps hours of simulated
#: episodes — kept true by a test that runs each kind's code in a fresh
#: interpreter and checks every ldips module it loaded is in its fingerprint
#: (tests/reproduce/test_reproduce.py). Package ``__init__`` files on the way
#: are always included, and ``lang`` includes the grammar.
_CODE: dict[str, tuple[str, ...]] = {
    "synth": ("api.py", "lang", "data", "synth", "infra", "reproduce/cells.py", "reproduce/synth_worker.py"),
    "run": ("api.py", "lang", "data", "envs", "infra", "baselines", "reproduce/cells.py"),
    # the decision tree over the feature bank enumerates features
    "train": ("api.py", "lang", "data", "synth/l1", "synth/l2", "synth/options.py", "synth/budget.py", "baselines", "infra",
              "reproduce/cells.py"),
    "record": ("api.py", "lang", "data", "envs", "infra", "reproduce/cells.py"),
    "correct": ("api.py", "lang", "data", "envs", "infra", "reproduce/cells.py"),
    "repair": ("api.py", "lang", "data", "synth", "repair", "envs", "infra", "reproduce/cells.py"),
}
def _family_of(module: str) -> str | None:
    """``soccer`` for ``ldips.envs.soccer.task``: the folder under ``envs/`` a task lives in."""
    parts = module.split(".")
    return parts[2] if len(parts) > 3 and parts[:2] == ["ldips", "envs"] else None


#: The simulators' families, one folder each under ``envs/`` (read from the task
#: registry): a cell of one task's environment leaves the other families'
#: folders out of its fingerprint (a change to the soccer physics keeps the
#: passer's episodes). The same test checks that a run of one family loads
#: none of the other's modules.
ENV_FAMILIES: tuple[str, ...] = tuple(dict.fromkeys(
    f for f in (_family_of(target.partition(":")[0]) for target in REGISTRY.values()) if f is not None))
_LIBRARIES: dict[str, tuple[str, ...]] = {
    "synth": ("numpy", "z3-solver"),
    "run": ("numpy", "highway-env", "gymnasium"),
    "train": ("numpy", "torch", "scikit-learn"),
    "record": ("numpy", "highway-env", "gymnasium"),
    "correct": ("numpy",),
    "repair": ("numpy", "z3-solver"),
}


def sha256_file(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def sha256_text(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def _version(dist: str) -> str | None:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(dist)
    except PackageNotFoundError:
        return None


def env_family(env: str | None) -> str | None:
    """The family (folder) of the registered task ``env``: ``soccer`` for
    ``soccer-attacker``, ``highway`` for ``highway-twoway``; None otherwise."""
    if env is None or env not in REGISTRY:
        return None
    return _family_of(REGISTRY[env].partition(":")[0])


@cache
def fingerprint(kind: str, env: str | None = None) -> str:
    """SHA-256 of the code and library versions cells of ``kind`` (of task
    environment ``env``, if the cell names one) depend on."""
    h = hashlib.sha256()
    for f in sorted(code_files(kind, env), key=lambda p: (p.name, str(p))):
        h.update(f.name.encode())
        h.update(f.read_bytes())
    versions = {d: _version(d) for d in _LIBRARIES[kind]}
    versions["python"] = platform.python_version()
    h.update(json.dumps(versions, sort_keys=True).encode())
    return h.hexdigest()


def code_files(kind: str, env: str | None = None) -> set[Path]:
    """The files whose text goes into :func:`fingerprint`."""
    import ldips

    base = Path(ldips.__file__).resolve().parent
    files: set[Path] = {base / "__init__.py"}
    family = env_family(env)
    skipped = {base / "envs" / f for f in ENV_FAMILIES if family is not None and f != family}
    for entry in _CODE[kind]:
        if entry == "lang":  # the parser reads the grammar, shipped as ldips.grammars
            grammar = _grammar_dir()
            if grammar is not None:
                files.update(grammar.glob("*.lark"))
                files.update(grammar.glob("__init__.py"))
        path = base / entry
        found = [path] if path.suffix == ".py" else [
            f for f in path.rglob("*.py") if not any(s in f.parents for s in skipped)]
        for f in found:
            files.add(f)
            files.update(p / "__init__.py" for p in f.parents if base in p.parents)
    return {f for f in files if f.exists()}


def _grammar_dir() -> Path | None:
    try:
        from importlib.resources import files

        return Path(str(files("ldips.grammars")))
    except (ModuleNotFoundError, TypeError):
        return None


def cell_key(kind: str, params: Mapping[str, object]) -> str:
    """The cache key of a cell: its kind, parameters and code fingerprint."""
    env = params.get("env")
    blob = json.dumps({"kind": kind, "params": params,
                       "code": fingerprint(kind, env if isinstance(env, str) else None)}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:32]


class Cache:
    """Cells and artifacts under one directory (``None``: remember nothing)."""

    def __init__(self, directory: str | Path | None) -> None:
        self.directory = None if directory is None else Path(directory)
        self._memory: dict[str, dict[str, object]] = {}
        if self.directory is not None:
            (self.directory / "cells").mkdir(parents=True, exist_ok=True)
            self._artifacts = self.directory / "artifacts"
        else:
            import tempfile

            self._artifacts = Path(tempfile.mkdtemp(prefix="ldips-reproduce-"))
        self._artifacts.mkdir(parents=True, exist_ok=True)

    def get(self, key: str) -> dict[str, object] | None:
        if key in self._memory:
            return self._memory[key]
        if self.directory is None:
            return None
        path = self.directory / "cells" / f"{key}.json"
        try:
            record = json.loads(path.read_text())
        except (FileNotFoundError, json.JSONDecodeError):
            return None
        self._memory[key] = record
        return record

    def put(self, key: str, record: dict[str, object]) -> None:
        self._memory[key] = record
        if self.directory is not None:
            _atomic_write(self.directory / "cells" / f"{key}.json", json.dumps(record, indent=1))

    def forget(self, key: str) -> None:
        """Drop a stored cell (its artifact went missing: it must be computed again)."""
        self._memory.pop(key, None)
        if self.directory is not None:
            (self.directory / "cells" / f"{key}.json").unlink(missing_ok=True)

    def artifact(self, key: str, suffix: str) -> Path:
        """Where cell ``key`` keeps a file (a temporary directory without a cache)."""
        return self._artifacts / f"{key}{suffix}"


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_suffix(path.suffix + f".tmp{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)

