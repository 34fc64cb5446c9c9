"""Build hook: the wheel carries ``ldips_gym.pth``, so an installed ldips registers its
gymnasium ids whenever gymnasium is imported (``gymnasium.make("ldips/Passer-v0")``
with no ``import ldips`` first; gymnasium 1.x reads no plugin entry points).
Everything else is declared in pyproject.toml. Editable installs (``make install``)
get the same file from the Makefile."""

from __future__ import annotations

import ast
import os
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py


def _hook_constant(name: str) -> str:
    """A constant of ldips/gym_hook.py, read without importing ldips (the build may not have it)."""
    tree = ast.parse(Path(__file__).with_name("ldips").joinpath("gym_hook.py").read_text(encoding="utf-8"))
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == name for t in node.targets):
            return str(ast.literal_eval(node.value))
    raise LookupError(name)


PTH, PTH_LINE = _hook_constant("PTH_NAME"), _hook_constant("PTH_LINE")


class BuildPyWithHook(build_py):
    def run(self) -> None:
        super().run()
        with open(os.path.join(self.build_lib, PTH), "w", encoding="utf-8") as f:
            f.write(PTH_LINE)

    def get_outputs(self, include_bytecode: bool = True) -> list[str]:
        return [*super().get_outputs(include_bytecode), os.path.join(self.build_lib, PTH)]


setup(cmdclass={"build_py": BuildPyWithHook})
