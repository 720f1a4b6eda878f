"""Issue 8: every bad design file gets one clear line, exit 2, no traceback, nothing written."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

BAD = sorted((Path(__file__).parent / "bad_designs").glob("*.toml"))


def test_corpus_is_large_enough():
    assert len(BAD) >= 40


@pytest.mark.parametrize("path", BAD, ids=lambda p: p.stem)
def test_bad_design(cli, tmp_path, path):
    expect = re.match(r"# expect: (.*)", path.read_text().splitlines()[0]).group(1)
    r = cli("verify", path, "--out", tmp_path / "out")
    assert r.code == 2, (r.code, r.err)
    assert r.err.count("\n") == 1, r.err
    assert r.err.startswith(f"error: {path}"), r.err
    assert expect in r.err, r.err
    assert "Traceback" not in r.err and r.out == ""
    assert not (tmp_path / "out").exists()
