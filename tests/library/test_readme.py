"""The README's Library example and the library's docstring examples run as doctests."""

from __future__ import annotations

import doctest
import os
import re

import pytest

from conftest import ROOT


def test_readme_library_example(monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("pandas")
    text = (ROOT / "README.md").read_text()
    section = text.split("## Library", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    assert blocks, "the README's Library section has a python example"
    monkeypatch.chdir(ROOT)
    test = doctest.DocTestParser().get_doctest("\n".join(blocks), {}, "README.md#library", "README.md", 0)
    assert len(test.examples) >= 6
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    runner.run(test)
    assert runner.summarize(verbose=False).failed == 0


def test_library_docstrings() -> None:
    import ldips.library

    failed, tried = doctest.testmod(ldips.library, optionflags=doctest.ELLIPSIS)
    assert tried >= 3 and failed == 0
