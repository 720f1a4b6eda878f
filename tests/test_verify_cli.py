"""`workbench verify`: exit codes, the JSON contract, JUnit, bad checks."""

from __future__ import annotations

import json
import math
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest
from conftest import DESIGNS


def test_two_mass_passes_with_json_contract(cli, tmp_path):
    r = cli("verify", DESIGNS / "feliu-two-mass.toml", "--json", "--junit", "checks.xml")
    assert r.code == 0, r.err
    d = json.loads(r.out)
    assert d["passed"] is True and d["report"].endswith("feliu-two-mass/index.html")
    for c in d["checks"]:
        assert set(c) >= {"name", "passed", "value", "limit"}
    names = {s["name"] for s in d["scenarios"]}
    assert {"adaptive-54g", "adaptive-133g", "nominal-133g"} <= names
    for s in d["scenarios"]:
        assert set(s) >= {"name", "payload", "controller", "estimated_payload", "stable", "max_tip_error", "final_tip_error"}
    nominal = next(s for s in d["scenarios"] if s["controller"] == "nominal")
    assert nominal["estimated_payload"] is None
    assert "NaN" not in r.out and "Infinity" not in r.out
    root = ET.parse(tmp_path / "checks.xml").getroot()
    assert int(root.get("tests")) == len(d["checks"]) and root.get("failures") == "0"
    assert (tmp_path / "reports" / "feliu-two-mass" / "verify.json").is_file()
    assert (tmp_path / "reports" / "feliu-two-mass" / "scenario-adaptive-54g.csv").is_file()


def _variant(tmp_path, extra: str, base: str = "feliu-two-mass.toml") -> str:
    p = tmp_path / "variant.toml"
    p.write_text((DESIGNS / base).read_text() + "\n" + extra)
    return str(p)


def test_failing_check_exits_1(cli, tmp_path):
    f = _variant(tmp_path, '[[check]]\nname = "impossible"\nquantity = "outer.closed_loop_poles"\nmin_decay = 100.0\n')
    r = cli("verify", f, "--json")
    assert r.code == 1
    d = json.loads(r.out)
    assert d["passed"] is False
    bad = [c for c in d["checks"] if not c["passed"]]
    assert [c["name"] for c in bad] == ["impossible"]


def test_unknown_quantity_is_exit_2_and_writes_nothing(cli, tmp_path):
    f = _variant(tmp_path, '[[check]]\nname = "typo"\nquantity = "outer.closed_loop_pols"\nmax = 1.0\n')
    r = cli("verify", f)
    assert r.code == 2
    assert r.err.count("\n") == 1 and "check.typo.quantity" in r.err and "did you mean 'outer.closed_loop_poles'" in r.err
    assert not (tmp_path / "reports").exists()


def test_unknown_scenario_in_check(cli, tmp_path):
    f = _variant(tmp_path, '[[check]]\nname = "x"\nquantity = "scenarios.adaptive-55g.stable"\nexpect = true\n')
    r = cli("verify", f)
    assert r.code == 2 and "did you mean 'adaptive-54g'" in r.err


def test_diverging_scenario_is_reported_not_crashed(reports):
    # verify on the shipped single-mass design (the session's run): the 15.73 g arm diverges.
    d = json.loads((reports / "feliu-single-mass" / "verify.json").read_text())
    assert d["passed"] is True
    s = next(s for s in d["scenarios"] if s["name"] == "nominal-15g")
    assert s["stable"] is False
    for v in s.values():
        assert not (isinstance(v, float) and not math.isfinite(v))


@pytest.mark.parametrize("columns", [80, 120, 160])
@pytest.mark.parametrize("name", ["feliu-two-mass", "feliu-single-mass", "three-mass-arm", "hwang-3dof"])
def test_no_name_or_number_is_cut_at_any_width(name, columns):
    # Issue 20, item 1: the tables choose a layout that fits (a stacked key/value layout when the columns
    # cannot all fit): no "…", every scenario and check name whole, no line past the width. Rendered
    # from the golden verify and design outputs (the same dicts the commands print).
    import io

    from rich.cells import cell_len
    from rich.console import Console

    from workbench.cli import render

    golden = Path(__file__).resolve().parent / "golden"
    out = io.StringIO()
    console = Console(file=out, width=columns, no_color=True, highlight=False)
    d = json.loads((golden / f"{name}.verify.json").read_text())
    render.verify_tables(console, d)
    render.design_tables(console, json.loads((golden / f"{name}.design.json").read_text()))
    text = out.getvalue()
    assert "…" not in text
    for word in [s["name"] for s in d["scenarios"]] + [c["quantity"] for c in d["checks"]]:
        assert word in text, word
    assert max(cell_len(line) for line in text.splitlines()) <= columns  # combining dots (θ̇) take no cell


def test_names_with_brackets_are_printed_as_written():
    # A design file's own text is not rich markup: "[red]" in a check's name is shown, not obeyed.
    import io

    from rich.console import Console

    from workbench.cli import render

    d = json.loads((Path(__file__).resolve().parent / "golden" / "feliu-two-mass.verify.json").read_text())
    d["checks"][0]["name"] = "poles [red] within [1]"
    d["scenarios"][0]["name"] = "x[bold]y"
    for width in (80, 200):
        out = io.StringIO()
        render.verify_tables(Console(file=out, width=width, no_color=True), d)
        text = " ".join(out.getvalue().split())
        assert "[red]" in text and "x[bold]y" in text
