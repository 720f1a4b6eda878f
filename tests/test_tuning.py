"""Issue 29, item 2: tuning goals on the whole sampled loop (``[tune]``, ``workbench design --tune``)."""

from __future__ import annotations

import json

from conftest import DESIGNS

THREE = DESIGNS / "three-mass-arm.toml"
#: The three-mass arm with the paper's motor loop, all of (4)'s coupling cancelled and R2 = 1 (the shipped file is tuned).
PAPER = ("--set", "inner.A=[17.442,-2.442]", "--set", "inner.coupling_gain=1", "--set", "outer.R2=1")


def test_the_three_mass_goals_are_met_from_the_papers_loops(cli):
    r = cli("design", THREE, *PAPER, "--tune", "--json")
    assert r.code == 0, r.err
    d = json.loads(r.out)
    t = d["tune"]
    assert t["met"] and t["start"]["inner.coupling_gain"] == 1.0 and t["start"]["inner.A"] == [17.442, -2.442]
    assert min(a for a in t["achievement"].values() if a is not None) >= 1.1  # every goal with 10 % to spare (null: infinite)
    m = d["loop"]["margins"]  # the design printed is the tuned one, and its analysis is the goals'
    for at in ("reference", "current"):
        assert m[at]["gain_margin"] >= 2 and m[at]["phase_margin"] >= 30
        assert m[at]["phase_margin"] == t["achieved"][f"{at}.phase_margin"]
    assert d["loop"]["spectral_radius"] <= 0.99
    # the shipped file holds those values: tuning it again moves nothing
    r = cli("design", THREE, "--tune", "--json")
    t2 = json.loads(r.out)["tune"]
    assert t2["values"] == t2["start"] and t2["evaluations"] == 1


def test_an_unreachable_goal_is_exit_4_and_named(cli, tmp_path):
    f = tmp_path / "two.toml"
    f.write_text((DESIGNS / "feliu-two-mass.toml").read_text() + '\n[tune]\nphase_margin = 80.0\ntunables = ["R2"]\n')
    r = cli("design", f, "--tune", "--out", "o")
    assert r.code == 4 and r.err.count("\n") == 1, r.err
    assert (
        "the tuning goals cannot all be met by R2: " in r.err and "phase_margin reaches" in r.err and "(its goal: ≥ 80°)" in r.err
    )
    assert not (tmp_path / "o").exists()


def test_tune_needs_a_tune_table(cli):
    r = cli("design", DESIGNS / "feliu-two-mass.toml", "--tune")
    assert r.code == 2 and r.err.count("\n") == 1 and "has no [tune] table" in r.err, r.err
    r = cli("design", THREE, "--set", 'tune.tunables=["R3"]')
    assert r.code == 2 and r.err.count("\n") == 1 and "tune.tunables" in r.err, r.err


def test_the_help_names_the_table(cli):
    r = cli("design", "--help")
    assert r.code == 0 and "--tune" in r.out and "[tune]" in r.out  # escaped for rich: the table's name is printed
