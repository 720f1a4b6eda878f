"""The library how-to's example runs as written (from the repository's root, as the page says)."""

from __future__ import annotations

import os
import re

from conftest import ROOT


def test_the_library_example_runs_as_written(monkeypatch):
    page = (ROOT / "docs" / "how-to" / "library.md").read_text()
    block = re.search(r"# Use workbench as a Python library\n\n```python\n(.*?)```", page, re.S).group(1)
    monkeypatch.chdir(ROOT)
    names: dict = {}
    exec(compile(block, "docs/how-to/library.md", "exec"), names)  # noqa: S102 - the page's own code
    assert names["vr"].passed and names["run"].controller.inner.A == (17.442, -2.442)
    assert 0 < names["sw"].summary()["passed"] <= 8
    resp = names["resp"]
    assert resp.output_labels == ["tip", "theta_1", "theta_2", "theta_m"] and resp.outputs.shape[1] == resp.time.size
    assert names["heavier"].meta.overrides == (("scenario.nominal-133g.payload", 0.25), ("outer.R2", 2.0))
    res = names["res"]
    assert res.closed_loop.input_labels == ["v"] and res.plant_ss.input_labels == ["theta_m"]
    assert res.filter_tf.input_labels == ["P_p"] and res.filter_tf.output_labels == ["theta_nr"]
    assert os.getcwd() == str(ROOT)
