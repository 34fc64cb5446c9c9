"""Packaging: a built wheel, installed (not editable) into a fresh venv, finds
its grammar (grammars/asp.lark ships as ldips.grammars), checks a sketch, and
registers its gymnasium environments on gymnasium's import (ldips_gym.pth).

Needs the build backend and the runtime dependencies from the machine's
package index or cache; about 30 s.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

from conftest import CHECK_CASES, ROOT, SKETCHES


def _run(cmd: list[str], **kw) -> subprocess.CompletedProcess:  # noqa: ANN003
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, **kw)
    assert proc.returncode == 0, f"{cmd}\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}"
    return proc


def test_wheel_installs_and_checks(tmp_path: Path) -> None:
    # Build from a copy, so the build leaves nothing (build/, *.egg-info) in the work tree.
    src = tmp_path / "src"
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
    for name in ("ldips", "grammars"):
        shutil.copytree(ROOT / name, src / name, ignore=ignore)
    for name in ("pyproject.toml", "setup.py", "README.md", "LICENSE"):
        if (ROOT / name).exists():
            shutil.copy2(ROOT / name, src / name)
    dist = tmp_path / "dist"
    _run([sys.executable, "-m", "build", "--wheel", "--outdir", str(dist), str(src)])
    (wheel,) = dist.glob("ldips-*.whl")
    assert "ldips/grammars/asp.lark" in zipfile.ZipFile(wheel).namelist()
    assert "ldips_gym.pth" in zipfile.ZipFile(wheel).namelist()  # the gymnasium start-up hook

    env = tmp_path / "venv"
    venv.EnvBuilder(with_pip=False).create(env)
    python = env / "bin" / "python"
    # This interpreter's pip installs into the new venv (faster than bootstrapping pip there).
    _run([sys.executable, "-m", "pip", "--python", str(python), "install", "--quiet",
          "--disable-pip-version-check", str(wheel), "gymnasium"])

    outside = tmp_path / "elsewhere"  # not the repository, so nothing is imported from the work tree
    outside.mkdir()
    where = _run([str(python), "-c", "import ldips, ldips.lang.parser; print(ldips.__file__)"], cwd=outside).stdout
    assert str(env) in where
    ldips = env / "bin" / "ldips"
    ok = _run([str(ldips), "check", "-v", str(SKETCHES / "kick.asp")], cwd=outside)
    assert "OK (sketch" in ok.stdout
    bad = subprocess.run([str(ldips), "check", str(CHECK_CASES / "three_mistakes.asp")],
                         capture_output=True, text=True, cwd=outside, timeout=60)
    assert bad.returncode == 1 and bad.stderr.count(": error[") == 3
    # Right after install, gymnasium finds ldips's environments without an import of ldips.
    made = _run([str(python), "-c", "import gymnasium; e = gymnasium.make('ldips/SoccerDeflector-v0'); "
                 "print(e.action_space, e.reset(seed=2)[1]['seed'])"], cwd=outside)
    assert made.stdout.split() == ["Discrete(3)", "2"]
