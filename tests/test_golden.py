"""Every number the workbench prints stays what it was: the outputs of ``design --json`` and
``verify --json`` on the shipped designs against the stored ones (``tests/golden/``, made by
``tests/golden/make_golden.py`` at the commit in its PROVENANCE.json).

Tolerance: 1e-12 relative, with an absolute floor of 1e-14 for numbers that are numerical
zeros (residuals of order 1e-16, whose last bits follow the order of operations). Keys that
name where a run wrote its files (``report``, ``design.file``) are not numbers of the design.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from conftest import SHIPPED

GOLDEN = Path(__file__).resolve().parent / "golden"
RTOL, ATOL = 1e-12, 1e-14
SKIP = {"report", "design.file"}


def differences(a, b, where: str = "") -> list[str]:
    """Every place where ``b`` differs from ``a`` beyond the tolerance (dotted key: a vs b)."""
    if where in SKIP:
        return []
    if isinstance(a, dict) and isinstance(b, dict):
        key = {k: f"{where}.{k}" if where else k for k in a.keys() | b.keys()}
        out = [f"{key[k]}: missing" for k in a.keys() - b.keys() if key[k] not in SKIP]
        out += [f"{key[k]}: new" for k in b.keys() - a.keys() if key[k] not in SKIP]
        for k in a.keys() & b.keys():
            out += differences(a[k], b[k], key[k])
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{where}: length {len(a)} vs {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True)) for d in differences(x, y, f"{where}.{i}")]
    if isinstance(a, bool) or isinstance(b, bool) or not isinstance(a, int | float) or not isinstance(b, int | float):
        return [] if a == b else [f"{where}: {a!r} vs {b!r}"]
    return [] if math.isclose(a, b, rel_tol=RTOL, abs_tol=ATOL) else [f"{where}: {a!r} vs {b!r}"]


def test_the_comparison_sees_a_change():
    base = {"a": [1.0, {"b": 2.0}], "report": "x", "flag": True}
    assert differences(base, base) == []
    assert differences(base, {"a": [1.0 + 1e-13, {"b": 2.0}], "report": "y", "flag": True}) == []
    assert differences(base, {"a": [1.0 + 1e-11, {"b": 2.0}], "report": "x", "flag": True}) == ["a.0: 1.0 vs 1.00000000001"]
    assert differences(base, {"a": [1.0, {"b": 2.0}], "report": "x", "flag": False}) == ["flag: True vs False"]
    assert differences(base, {"a": [1.0], "flag": True}) == ["a: length 2 vs 1"]


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_verify_outputs_are_unchanged(reports, path):
    now = json.loads((reports / path.stem / "verify.json").read_text())
    then = json.loads((GOLDEN / f"{path.stem}.verify.json").read_text())
    assert differences(then, now) == []


#: What the inner-loop optimisation adds to a design (compared in the verify outputs, which run it).
OPTIMISER = ("inner.optimised", "inner.floor_settling_time", "inner.solver", "inner.at_paper_ratio")


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_design_outputs_are_unchanged(cli, path):
    # The design command without the optimiser (its results are in the verify outputs above).
    r = cli("design", path, "--json", "--no-optimise")
    assert r.code == 0, r.err
    then = json.loads((GOLDEN / f"{path.stem}.design.json").read_text())
    now = json.loads(r.out)
    skipped = [k for k in OPTIMISER if k.split(".")[1] in then.get("inner", {})]
    for k in skipped:
        then["inner"].pop(k.split(".")[1])
    assert differences(then, now) == []
    assert not skipped or "optimised" in json.loads((GOLDEN / f"{path.stem}.verify.json").read_text())["inner"]


def test_the_docs_stay_inside_the_repository():
    # A clone has no ../shared: README and docs/ send readers only to files of the repository.
    import re

    root = GOLDEN.parent.parent
    for doc in [root / "README.md", *sorted((root / "docs").glob("*.md"))]:
        text = doc.read_text()
        assert "../" not in text and "NOTES.md" not in text, doc
        for target in re.findall(r"\]\(([^)#:]+)\)", text):  # relative links point at files that exist
            assert (doc.parent / target).exists(), (doc, target)
