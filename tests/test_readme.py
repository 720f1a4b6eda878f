"""README's library example runs as written (from the repository's root, as README says)."""

from __future__ import annotations

import os
import re

from conftest import ROOT


def test_the_library_example_runs_as_written(monkeypatch):
    block = re.search(r"## Use it as a library\n\n```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S).group(1)
    monkeypatch.chdir(ROOT)
    names: dict = {}
    exec(compile(block, "README.md", "exec"), names)  # noqa: S102 - the README's own code
    assert names["vr"].passed and names["run"].controller.inner.A == (17.442, -2.442)
    assert 0 < names["sw"].summary()["passed"] <= 8
    assert os.getcwd() == str(ROOT)
