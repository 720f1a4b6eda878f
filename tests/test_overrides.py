"""Issue 20, item 4: --set KEY=VALUE (validated as the file's, recorded) and `workbench compare`."""

from __future__ import annotations

import json

import pytest
from conftest import DESIGNS

TWO = DESIGNS / "feliu-two-mass.toml"


def test_set_changes_the_result_and_is_recorded(cli, tmp_path):
    plain = json.loads(cli("design", TWO, "--json", "--no-optimise").out)
    r = cli("design", TWO, "--json", "--no-optimise", "--set", "outer.R2=2", "--set", "scenario.adaptive-54g.payload=0.2")
    assert r.code == 0, r.err
    d = json.loads(r.out)
    assert d["design"]["overrides"] == {"outer.R2": 2, "scenario.adaptive-54g.payload": 0.2}
    assert d["outer"]["R2"] == 2 and d["outer"]["gain"] != plain["outer"]["gain"]
    assert "overrides" not in plain["design"]


def test_set_on_verify_reaches_the_scenario_and_the_page(cli, tmp_path):
    r = cli("verify", TWO, "--set", "scenario.nominal-133g.payload=0.25")
    assert r.code == 0, r.err
    d = json.loads((tmp_path / "reports" / "feliu-two-mass" / "verify.json").read_text())
    assert next(s for s in d["scenarios"] if s["name"] == "nominal-133g")["payload"] == 0.25
    page = (tmp_path / "reports" / "feliu-two-mass" / "index.html").read_text()
    assert "--set scenario.nominal-133g.payload=0.25" in page and "with values over the file" in r.out


@pytest.mark.parametrize(
    ("arg", "line"),
    [
        ("outer.R2", "--set: 'outer.R2' is not KEY=VALUE"),
        ("R2=1", "--set: 'R2' is not a dotted key"),
        ("scenario.nope.payload=1", "has no [[scenario]] named 'nope'"),
        ("outer.R2=abc", "outer.R2: is a string (expected a number)"),
        ("outer.R2=-1", "outer.R2: -1 is not positive"),
        ("outer.R3=1", "outer.R3: unknown key"),
    ],
)
def test_a_bad_set_is_one_line_and_exit_2(cli, tmp_path, arg, line):
    r = cli("verify", TWO, "--set", arg)
    assert r.code == 2 and r.err.count("\n") == 1 and line in r.err, r.err
    assert not (tmp_path / "reports").exists()


def test_compare_puts_two_designs_side_by_side(cli):
    r = cli("compare", TWO, TWO, "--set", "outer.R2=2", "--json")
    assert r.code == 0, r.err
    rows = {x["key"]: x for x in json.loads(r.out)["rows"]}
    assert rows["plant.natural_frequencies"]["relative_change"] == 0
    assert rows["outer.gain"]["relative_change"] > 0.3  # R2 doubled: Λ about 40 % smaller
    assert rows["loop.margins.reference.gain_margin"]["b"] > rows["loop.margins.reference.gain_margin"]["a"]
    t = cli("compare", TWO, TWO, "--set", "outer.R2=2")
    assert t.code == 0 and "gain margin at θ_mr" in t.out and "--set outer.R2=2" in t.out


def test_compare_refuses_two_kinds(cli):
    r = cli("compare", TWO, DESIGNS / "hwang-3dof.toml")
    assert r.code == 2 and r.err.count("\n") == 1 and "two designs of one kind" in r.err
