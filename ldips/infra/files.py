"""Output files: checked before any work, written atomically, never over a user's file unasked.

Takes: the paths a command was asked to write (``-o``, ``--report``,
``--predictions``, ``--render``, ...), the command's input paths, and text.
Returns: :class:`Output` (a checked destination) from :func:`check_output`,
or :class:`OutputError` with one line saying what is wrong; then
:func:`write_text` / :func:`atomic_output` write it.

Rules, the same for every command:

* ``-`` is standard output (for text outputs; an image cannot go there).
* A missing folder, an empty name, a directory, a read-only file or folder,
  a suffix the writer does not know, one of the command's own inputs
  (unless ``force``) and an existing file where the command refuses to
  replace one (``ldips demos``, ``ldips import pips``) are refused before
  the command does any work, so finished work is never thrown away; a
  temporary file is created there (and removed) to be sure.
* The file appears complete or not at all: a temporary file in the same
  folder is renamed over the target. A new file gets the permissions the
  umask gives (``0666 & ~umask``, as ``open`` would); a replaced file keeps
  its own.
* A symbolic link is written *through*: the file it points to is replaced
  and the link stays a link (as ``cp`` and shell redirection do). A path
  that exists but is not a regular file (``/dev/null``, a FIFO) is written
  in place, not renamed over.
"""

from __future__ import annotations

import os
import stat
import sys
import tempfile
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from ldips.errors import OutputError

#: The name that means standard output (outputs) and standard input (inputs).
STDIO = "-"


@dataclass(frozen=True)
class Output:
    """A checked output destination.

    ``name`` is the path as the user wrote it (for messages); ``target`` the
    file actually written (symbolic links followed), None for stdout.
    """

    name: str
    target: Path | None

    @property
    def is_stdout(self) -> bool:
        return self.target is None


def check_output(
    path: str,
    option: str,
    *,
    inputs: Iterable[str] = (),
    force: bool = False,
    replace: bool = True,
    suffixes: Sequence[str] = (),
    stdout: bool = True,
    force_overwrites_inputs: bool = True,
) -> Output:
    """Check that ``path`` can be written, before any work is done.

    ``option`` names the option in messages (``-o``, ``--report``).
    ``inputs``: the command's input files, never overwritten unless ``force``.
    ``replace=False``: an existing file is refused unless ``force``.
    ``suffixes``: the allowed file name endings (lower case, with the dot).
    ``stdout``: whether ``-`` (standard output) is allowed.
    ``force_overwrites_inputs=False``: ``force`` replaces existing outputs only.
    Raises :class:`OutputError`.
    """
    if path == "":
        raise OutputError(f"{option}: the file name is empty")
    if path == STDIO:
        if not stdout:
            raise OutputError(f"{option} -: this output cannot go to standard output; give a file name")
        return Output(path, None)
    if path.endswith(("/", os.sep)):
        raise OutputError(f"{option} {path}: names a folder (it ends in {path[-1]}); give a file name")
    if suffixes and Path(path).suffix.lower() not in suffixes:
        raise OutputError(f"{option} {path}: the file name must end in {_either(suffixes)}")
    target = Path(os.path.realpath(path))
    shown = path if target == Path(os.path.abspath(path)) else f"{path} (a link to {target})"
    if target.is_dir():
        raise OutputError(f"{option} {shown}: is a directory")
    folder = target.parent
    if not folder.exists():
        raise OutputError(f"{option} {shown}: folder {_folder_name(path, folder)} does not exist")
    if not folder.is_dir():
        raise OutputError(f"{option} {shown}: {_folder_name(path, folder)} is not a folder")
    for p in inputs:
        if p and p != STDIO and Path(os.path.realpath(p)) == target and not (force and force_overwrites_inputs):
            hint = " (use --force)" if force_overwrites_inputs else ""
            raise OutputError(f"{option} {shown}: is one of the inputs; refusing to overwrite it{hint}")
    exists = target.exists()
    if exists and not replace and not force:
        raise OutputError(f"{option} {shown}: exists; use --force to replace it")
    if exists and _regular(target):
        if not os.access(target, os.W_OK):
            raise OutputError(f"{option} {shown}: the file is read-only")
        if not os.access(folder, os.W_OK | os.X_OK):
            raise OutputError(f"{option} {shown}: cannot replace a file in folder {_folder_name(path, folder)} "
                              "(permission denied)")
    elif exists:
        if not os.access(target, os.W_OK):
            raise OutputError(f"{option} {shown}: permission denied")
    elif not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(f"{option} {shown}: cannot create a file in folder {_folder_name(path, folder)} "
                          "(permission denied)")
    if not exists or _regular(target):
        _probe(folder, f"{option} {shown}")
    return Output(path, target)


def _probe(folder: Path, what: str) -> None:
    """Create (and remove) the kind of temporary file :func:`atomic_output` will write
    in ``folder``: permissions say yes to root everywhere, and a folder like /proc
    refuses files whatever they say, so only trying tells."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=".ldips-probe.", dir=folder)
    except OSError as e:
        raise OutputError(f"{what}: cannot create a file in folder {folder} ({e.strerror or e})") from None
    os.close(fd)
    os.unlink(tmp)


def distinct(outputs: Iterable[tuple[str, Output | None]]) -> None:
    """Refuse two options naming the same file (``-o x --report x``)."""
    seen: dict[Path, str] = {}
    for option, out in outputs:
        if out is None or out.target is None:
            continue
        if out.target in seen:
            raise OutputError(f"{seen[out.target]} and {option} name the same file, {out.name}")
        seen[out.target] = option


def write_text(out: Output | str, text: str | Iterable[str]) -> None:
    """Write ``text`` (or its pieces, in order: a large table need not be one string)
    to ``out``: standard output, or the file atomically (see the module docstring).

    A plain path is checked first (:func:`check_output`, option "output").
    A failure while writing (a disk that fills up) is :class:`OutputError`
    naming the output; the old file, if any, is left as it was.
    """
    if isinstance(out, str):
        out = check_output(out, "output")
    pieces = [text] if isinstance(text, str) else text
    if out.target is None:
        sys.stdout.writelines(pieces)
        sys.stdout.flush()
        return
    try:
        if out.target.exists() and not _regular(out.target):
            with open(out.target, "w", encoding="utf-8", newline="") as fh:
                fh.writelines(pieces)
            return
        with atomic_output(out) as tmp:
            with open(tmp, "w", encoding="utf-8", newline="") as fh:
                fh.writelines(pieces)
    except OutputError:
        raise
    except OSError as e:
        raise OutputError(f"{out.name}: cannot write it: {e.strerror or e}") from None


# The historical name (tests and other stages call it with a path).
atomic_write = write_text


@contextmanager
def atomic_output(out: Output | str | Path) -> Iterator[str]:
    """A temporary path beside the target, with its suffix (image writers pick the
    format by it); renamed over the target when the block ends normally, removed
    otherwise. Permissions as the module docstring says."""
    if not isinstance(out, Output):
        out = check_output(str(out), "output", stdout=False)
    if out.target is None:
        raise OutputError(f"{out.name}: this output cannot go to standard output")
    target = out.target
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=target.suffix or ".tmp", dir=target.parent)
    except OSError as e:
        raise OutputError(f"{out.name}: cannot write it: {e.strerror or e}") from None
    os.close(fd)
    try:
        try:
            yield tmp  # the writer fills tmp; its OSError (a full disk) is this output's
            os.chmod(tmp, _mode_for(target))
            os.replace(tmp, target)
        except OSError as e:
            raise OutputError(f"{out.name}: cannot write it: {e.strerror or e}") from None
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def _mode_for(target: Path) -> int:
    """The permissions the written file gets: a replaced file's own, else 0666 & ~umask."""
    try:
        st = target.stat()
        if stat.S_ISREG(st.st_mode):
            return stat.S_IMODE(st.st_mode)
    except OSError:
        pass
    return 0o666 & ~current_umask()


def current_umask() -> int:
    """The process's umask (read by setting it and putting it back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _regular(p: Path) -> bool:
    try:
        return stat.S_ISREG(p.stat().st_mode)
    except OSError:
        return False


def _folder_name(path: str, folder: Path) -> str:
    given = os.path.dirname(path)
    return given if given and Path(os.path.realpath(given)) == folder else str(folder)


def _either(suffixes: Sequence[str]) -> str:
    if len(suffixes) == 1:
        return suffixes[0]
    return ", ".join(suffixes[:-1]) + " or " + suffixes[-1]
