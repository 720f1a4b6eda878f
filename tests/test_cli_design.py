"""`workbench design`: the JSON contract, the files it writes, the one-line errors."""

from __future__ import annotations

import json

import pytest
from conftest import DESIGNS, SHIPPED


def test_json_contract_two_mass(cli, tmp_path):
    r = cli("design", DESIGNS / "feliu-two-mass.toml", "--json")
    assert r.code == 0, r.err
    d = json.loads(r.out)  # stdout holds exactly one JSON object
    assert d["design"]["name"] == "feliu-two-mass"
    p = d["plant"]
    assert p["natural_frequencies"] == sorted(p["natural_frequencies"])
    assert p["minimum_phase"] is False
    assert all(len(z) == 2 for z in p["tip_zeros"])  # complex as [re, im]
    assert len(d["outer"]["gain"]) == 4
    assert all(len(z) == 2 for z in d["outer"]["closed_loop_poles"])
    f = d["feedforward"]
    assert f["nmp_zeros"] == pytest.approx([35.683], abs=5e-4)
    assert len(f["alpha"]) == 3
    num, den = f["filter"]["num"], f["filter"]["den"]
    assert num[-1] / den[-1] == pytest.approx(1.0)  # value 1 at s = 0
    written = (tmp_path / "reports" / "feliu-two-mass" / "design.json").read_text()
    assert written == r.out


def test_out_moves_reports(cli, tmp_path):
    r = cli("design", DESIGNS / "feliu-single-mass.toml", "--json", "--no-optimise", "--out", "elsewhere")
    assert r.code == 0, r.err
    assert (tmp_path / "elsewhere" / "feliu-single-mass" / "design.json").is_file()
    assert not (tmp_path / "reports").exists()


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_every_shipped_design_runs_and_is_deterministic(cli, tmp_path, path):
    a = cli("design", path, "--json", "--no-optimise")
    b = cli("design", path, "--json", "--no-optimise")
    assert a.code == 0, a.err
    assert a.out == b.out  # byte-identical: no timestamps inside
    assert a.err == ""


def test_table_output_shows_paper_and_computed(cli):
    r = cli("design", DESIGNS / "feliu-two-mass.toml")
    assert r.code == 0, r.err
    assert "Paper vs computed" in r.out
    assert "(34)" in r.out and "0.4428" in r.out
    assert "\x1b[" not in r.out  # no colour codes when not on a terminal


def test_missing_file_is_one_line(cli, tmp_path):
    r = cli("design", "nope.toml")
    assert r.code == 2
    assert r.err.count("\n") == 1 and r.err.startswith("error: nope.toml: no such file")
    assert not (tmp_path / "reports").exists()


def test_unknown_option_is_one_line(cli):
    r = cli("design", DESIGNS / "feliu-two-mass.toml", "--jsn")
    assert r.code == 2
    assert r.err.count("\n") == 1 and r.err.startswith("error:")


def test_internal_error_exits_3_with_hint(cli, monkeypatch):
    import workbench.stages.design as stage

    def boom(*a, **k):
        raise RuntimeError("kaboom")

    monkeypatch.setattr(stage, "design", boom)
    r = cli("design", DESIGNS / "feliu-two-mass.toml")
    assert r.code == 3
    assert "kaboom" in r.err and "--debug" in r.err and "Traceback" not in r.err
    r = cli("--debug", "design", DESIGNS / "feliu-two-mass.toml")
    assert r.code == 3 and "Traceback" in r.err


def test_help_has_an_example(cli):
    r = cli("design", "--help")
    assert r.code == 0
    assert "Example: workbench design" in r.out


def test_compare_verify_compares_behaviour_too(cli):
    # Issue 31, item 6: with --verify each scenario both files have is compared by its figures: the one
    # --set changes differs, the other is the same to the bit (the same engine on the same numbers).
    f = str(DESIGNS / "three-mass-arm.toml")
    r = cli("compare", f, f, "--set", "scenario.move.payload=0.15", "--verify", "--json")
    assert r.code == 0, r.err
    rows = json.loads(r.out)["behaviour"]
    by = {(x["scenario"], x["key"]): x for x in rows}
    assert {s for s, _ in by} == {"move", "adaptive-150g"}
    assert {k for _, k in by} >= {"max_tip_error", "tip_settling_time", "tip_overshoot", "residual_tip_pp", "peak_current",
                                  "saturation_time"}  # fmt: skip
    assert by[("move", "max_tip_error")]["relative_change"] > 0.01
    assert all(x["relative_change"] in (0.0, None) for (s, _), x in by.items() if s == "adaptive-150g")
    plain = cli("compare", f, f, "--json")
    assert "behaviour" not in json.loads(plain.out)
