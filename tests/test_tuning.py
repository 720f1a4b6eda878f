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


def test_r1_and_the_outer_period_tune_the_two_mass_arm(cli, tmp_path):
    # The paper's two-mass design has 12.4° at θ_mr; with R1's tip entry, R2 and the outer period as tunables the
    # goals (25°, ×2, ρ ≤ 0.995) are met: measured R2 4.48 and the outer loop at 3 ms (29.8° at θ_mr).
    f = tmp_path / "two.toml"
    f.write_text(
        (DESIGNS / "feliu-two-mass.toml").read_text()
        + '\n[tune]\nphase_margin = 25.0\nmax_spectral_radius = 0.995\ntunables = ["R1.1", "R2", "outer.period"]\n'
    )
    r = cli("design", f, "--tune", "--json", "--out", str(tmp_path / "o"))
    assert r.code == 0, r.err
    t = json.loads(r.out)["tune"]
    assert t["met"] and t["start"]["outer.period"] == 0.006 and t["values"]["outer.period"] in (0.003, 0.006, 0.009, 0.012)
    assert t["values"] != t["start"] and t["achieved"]["reference.phase_margin"] >= 25.0


def test_the_simulated_goals_and_the_damping(cli):
    # A scenario's peak current (the amplifier's 3 A by default) and residual are goals too: the shipped
    # three-mass arm meets them where it stands (one evaluation, the figures reached reported); a damping
    # no pole of this loop reaches is exit 4, named with its best value.
    r = cli("design", THREE, "--tune", "--set", "tune.scenario=move", "--set", "tune.max_residual=0.001", "--json")
    assert r.code == 0, r.err
    t = json.loads(r.out)["tune"]
    assert t["met"] and t["evaluations"] == 1 and 0 < t["achieved"]["peak_current"] <= 3.0 and t["achieved"]["residual"] <= 1e-3
    r = cli("design", THREE, "--tune", "--set", "tune.min_damping=0.99", "--set", 'tune.tunables=["R2"]')
    assert r.code == 4 and r.err.count("\n") == 1 and "min_damping reaches" in r.err and "(its goal: ζ ≥ 0.99)" in r.err, r.err


def test_an_unmet_simulated_goal_is_measured_not_assumed():
    # The achievement of a scenario's goals is the engine's figure: a peak current bound below what the move
    # needs is missed by exactly that ratio.
    import workbench
    from workbench.sim.scenario import run_scenario
    from workbench.synthesis.tuning import _achievement, _goals

    spec = workbench.load_design(THREE, {"tune.scenario": "move", "tune.max_peak_current": 0.2})
    reached, ach = _achievement(spec, _goals(spec))
    peak = float(run_scenario(workbench.design(spec, optimise=False), spec.scenarios[0], trace=False).figures["peak_current"][0])
    assert reached["peak_current"] == peak and ach["peak_current"] == 0.2 / peak < 1


def test_the_scenario_goal_names_a_scenario(cli):
    r = cli("design", THREE, "--set", "tune.scenario=nope")
    assert r.code == 2 and r.err.count("\n") == 1 and "tune.scenario" in r.err and "'nope' is not a scenario" in r.err, r.err
    r = cli("design", THREE, "--set", "tune.max_residual=0.01")
    assert r.code == 2 and "scenario" in r.err and "is missing" in r.err, r.err
    r = cli("design", THREE, "--set", 'tune.tunables=["R1.9"]')
    assert r.code == 2 and "R1.9 is past R1's diagonal" in r.err, r.err


def test_verify_says_which_goal_binds(reports):
    # The shipped three-mass arm's [tune] goals as its design stands, in verify's JSON and on its page: all met,
    # the current's phase margin binding (35.4° against 30°), the values reached the loop's own margins.
    d = json.loads((reports / "three-mass-arm" / "verify.json").read_text())
    t = d["tune_goals"]
    assert t["met"] and t["binding"] == "current.phase_margin"
    assert t["achieved"]["current.phase_margin"] == d["loop"]["margins"]["current"]["phase_margin"]
    page = (reports / "three-mass-arm" / "index.html").read_text()
    assert "Tuning goals ([tune], as the design stands: every goal met)" in page and "current.phase_margin (binds)" in page
