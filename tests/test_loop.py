"""The whole sampled loop (workbench.analysis.loop, issue 17): its period map against the engine,
its margins against python-control, the retune readings, the compensation's timing, the
residual oscillation figures and the design-time warnings."""

from __future__ import annotations

import dataclasses as dc
from pathlib import Path

import numpy as np
import pytest

import workbench
from workbench.analysis.loop import retune_survey
from workbench.analysis.margins import loop_margins
from workbench.analysis.period_map import _lifted, sampled_loop
from workbench.control.arm_controller import inner_loop, outer_controller

DESIGNS = Path(__file__).resolve().parent.parent / "designs"
LB = 453.59237  # g per lb


def _design(name: str, **motor):
    spec = workbench.load_design(DESIGNS / f"{name}.toml")
    if motor:
        spec = dc.replace(spec, motor=dc.replace(spec.motor, **motor))
    return spec, workbench.design(spec, optimise=False)


def _nominal_loop(spec, res, **kw):
    return sampled_loop(spec, inner_loop(spec), outer_controller(res), **kw)


@pytest.mark.parametrize(
    ("design", "scenario", "start", "duration", "W"),
    [
        ("feliu-two-mass", "adaptive-54g", 1.2, 6.0, 60),  # the general scheme, Λ of (34), at 54 g
        ("feliu-two-mass", "nominal-133g", 1.2, 6.0, 60),  # at 133 g
        ("feliu-single-mass", "nominal-54g", 1.2, 4.0, 60),  # the minimum-phase loop (27)
        ("feliu-single-mass", "nominal-15g", 0.2, 1.5, 15),  # Fig. 14: unstable at 15.73 g, it grows
    ],
)
def test_period_map_gives_the_engines_decay_rate(design, scenario, start, duration, W):
    # The engine made linear (no Coulomb friction, nor its compensation; the current limit out of
    # reach; no noise) runs a nominal move; after it the tip's error decays (or grows) as ρ^p per
    # period of the map, ρ = |z|max of the period map built apart from the engine. The next slowest
    # mode of these loops differs from ρ by ≥ 0.009, the tolerance is 1.5e-3.
    from workbench.sim.scenario import run_scenario

    spec, res = _design(design, coulomb=0.0, current_limit=1e9)
    sc = next(s for s in spec.scenarios if s.name == scenario)
    sc = dc.replace(sc, controller="nominal", experiment="move", coulomb=0.0, noise=0.0, duration=duration)
    L = _nominal_loop(spec, res, tip_mass=sc.payload)
    run = run_scenario(res, sc)
    ko = L.ratio
    t = run.trace["t"][::ko]
    tip = run.trace["masses"][0, ::ko, -1]  # Θ_n, kept up to a blow-up
    e = np.abs(tip - run.trace["tip_ref"][::ko])
    keep = np.isfinite(e) & (np.abs(tip) < 100.0)  # before the engine's blow-up guard (1e3 rad) freezes it
    e, t = e[keep], t[keep]
    # W outer periods per window: several periods of the slowest oscillation
    i1 = int(np.searchsorted(t, start))
    i2 = len(e) - W
    assert i2 - i1 > 2 * W
    rate = (np.max(e[i2:]) / np.max(e[i1 : i1 + W])) ** (1.0 / (i2 - i1))
    assert abs(rate - L.spectral_radius) < 1.5e-3, (rate, L.spectral_radius)
    assert (L.spectral_radius > 1) == (scenario == "nominal-15g")


def test_the_broken_loops_close_into_the_period_map():
    # A + B·C of every broken step is the closed step; the lifted loop (k_o inputs at the current
    # input, one at θ_mr) closed by u = y has the period map's poles.
    spec, res = _design("feliu-two-mass")
    L = _nominal_loop(spec, res)
    for at in ("reference", "current"):
        for (A, B, C), closed in zip(L.steps.broken[at], L.steps.closed, strict=True):
            np.testing.assert_allclose(A + np.outer(B, C), closed, atol=1e-12)
        np.testing.assert_allclose(L.with_gain(1.0, at), L.matrix, atol=1e-12)
        A_L, B_L, C_L, D_L = _lifted(L, at)
        closed = A_L + B_L @ np.linalg.solve(np.eye(D_L.shape[0]) - D_L, C_L)
        z = np.sort_complex(np.linalg.eigvals(closed))
        np.testing.assert_allclose(z, np.sort_complex(L.poles), atol=1e-9)


@pytest.mark.parametrize("design", ["feliu-two-mass", "feliu-single-mass"])
def test_reference_margins_match_python_control(design):
    # Broken at θ_mr the loop is SISO at T_o: python-control's stability_margins on the lifted
    # discrete system gives the same gain and phase margins as the period map's scalar gain.
    import control as ct

    spec, res = _design(design)
    L = _nominal_loop(spec, res)
    m = loop_margins(L, "reference")
    A_L, B_L, C_L, D_L = _lifted(L, "reference")
    loop = -ct.ss(A_L, B_L, C_L, D_L, dt=L.period)  # L = −G: the loop closes by u = y
    gm, pm, *_ = ct.stability_margins(loop)
    assert m.gain_margin == pytest.approx(gm, rel=1e-6)
    assert m.phase_margin == pytest.approx(pm, abs=0.05)
    assert m.peak_sensitivity >= 1 / (1 - 1 / m.gain_margin) - 1e-9  # |S| at the −1/GM crossing bounds the peak


def test_margins_of_the_shipped_loops():
    # The numbers README quotes (workbench design --json → loop.margins), and that one more sample
    # of delay at the break point is what the delay margin says.
    spec, res = _design("feliu-two-mass")
    d = res.loop.to_dict()["margins"]
    assert d["reference"]["gain_margin"] == pytest.approx(2.083, abs=2e-3)
    assert d["reference"]["phase_margin"] == pytest.approx(12.35, abs=0.05)
    assert d["reference"]["delay_margin"] == 0  # one outer period more (6 ms > 4.45 ms) loses it
    assert d["reference"]["delay_margin_s"] == pytest.approx(4.45e-3, abs=5e-5)
    assert d["current"]["delay_margin"] == 1
    assert res.loop.loop.spectral_radius == pytest.approx(0.98607, abs=1e-5)


def test_retune_readings_over_the_payload_range():
    # Sec. 5.2.2 / 6.2.3 on the two-mass arm, 30-160 g, each reading's whole sampled loop at the true
    # payload with a perfect estimate: (35)/(36) as printed loses the loop between 75 and 85 g,
    # keeping Λ loses it below 40 g, the tip-only reading and pole re-placement keep it everywhere.
    spec, res = _design("feliu-two-mass")
    lo, hi = spec.payload_range
    sv = retune_survey(res, np.linspace(lo, hi, 27))
    first_bad = sv.payloads[np.argmax(sv.radius["rule"] >= 1)] * LB
    assert 75 < first_bad < 85
    assert np.all(sv.radius["rule"][sv.payloads * LB > 85] > 1)
    assert sv.radius["none"][0] > 1 and sv.unstable("none")[0][1] * LB < 40
    assert np.all(sv.radius["tip-rule"] < 1) and np.all(sv.radius["poles"] < 1)


def _verify_json(reports, name: str) -> dict:
    import json

    return json.loads((reports / name / "verify.json").read_text())


def test_verify_counts_an_unstable_reading_as_an_infinite_deviation(reports):
    # adaptation.max_deviation: null (infinite, JSON has no inf) for the readings whose sampled loop
    # fails somewhere in the range; the default reading's scenario runs stable (engine and map).
    d = _verify_json(reports, "feliu-two-mass")
    dev = d["adaptation"]["max_deviation"]
    assert dev["rule"] is None and dev["none"] is None
    assert dev["tip-rule"] < 0.2 and dev["poles"] < 1e-9
    by = {s["name"]: s for s in d["scenarios"]}
    assert by["adaptive-54g"]["retune"] == "tip-rule"
    assert by["adaptive-133g-rule"]["loop"]["spectral_radius"] > 1 and not by["adaptive-133g-rule"]["stable"]
    for name in ("adaptive-54g", "adaptive-133g", "nominal-133g", "adaptive-54g-qp"):
        assert by[name]["loop"]["spectral_radius"] < 1 and by[name]["stable"]


def test_default_retune_is_stable_at_every_payload_in_the_range():
    # An adaptive scenario with the default retune, swept over payload_range on the engine (friction,
    # the estimate, the limit: everything the scenario has): every sample stable.
    spec = workbench.load_design(DESIGNS / "feliu-two-mass.toml")
    lo, hi = spec.payload_range
    sw = workbench.sweep(spec, "adaptive-54g", [("payload", lo, hi)], 12, grid=True, jobs=1)
    assert spec.scenarios[0].retune == "tip-rule"
    assert sw.summary()["stable"] == 12


def test_compensation_timing_is_a_choice_reported_both_ways():
    # Sec. 6.1.1: the computation delay is on the whole control signal. With friction, the paper's
    # A(z), B(z): 71.4 ms / 6.35 % with (4) delayed, 55.5 ms / 6.61 % undelayed (issue 17's figures).
    spec, res = _design("feliu-two-mass")
    assert spec.inner.compensation_timing == "delayed"
    by = res.inner.paper.friction_by_timing
    assert by["delayed"].settling_time == pytest.approx(0.0714, abs=5e-4)
    assert by["immediate"].settling_time == pytest.approx(0.0555, abs=5e-4)
    assert by["delayed"].overshoot == pytest.approx(0.0635, abs=5e-4)
    assert by["immediate"].overshoot == pytest.approx(0.0661, abs=5e-4)
    assert res.inner.paper.friction_compensated is by["delayed"]


def test_residual_oscillation_and_limit_cycle(reports):
    # Every single-mass scenario ends with the motor hunting ~24 mrad peak-to-peak: a friction limit
    # cycle (the sampled loop is stable, ρ = 0.986); without Coulomb friction it is gone.
    from workbench.sim.scenario import run_scenario

    d = _verify_json(reports, "feliu-single-mass")
    nom = next(s for s in d["scenarios"] if s["name"] == "nominal-54g")
    assert nom["limit_cycle"] and nom["loop"]["stable"]
    assert 0.015 < nom["residual_motor_pp"] < 0.035
    assert nom["residual_tip_error"] >= nom["final_tip_error"]
    spec, res = _design("feliu-single-mass", coulomb=0.0)
    sc = next(s for s in spec.scenarios if s.name == "nominal-54g")
    run = run_scenario(res, dc.replace(sc, coulomb=0.0))
    assert not run.figures["limit_cycle"][0]
    assert run.figures["residual_motor_pp"][0] < 1e-3


def test_design_warns_about_a_fast_outer_loop_and_B1():
    # Issue 17's case: LQR poles at hundreds of rad/s over a slow inner loop; and B(1) ≠ 1.
    spec = workbench.load_design(DESIGNS / "feliu-two-mass.toml")
    fast = dc.replace(spec, outer=dc.replace(spec.outer, R2=1e-7), inner=dc.replace(spec.inner, B=(6.667, -5.0)))
    res = workbench.design(fast, optimise=False)
    text = " ".join(res.warnings)
    assert "not well below the inner loop's" in text and "ratio" in text
    assert "B(1) = 1.667" in text
    assert not any("not well below" in w for w in workbench.design(spec, optimise=False).warnings)


def test_scenario_loop_figures_are_checkable(tmp_path):
    # scenarios.<name>.loop.spectral_radius is a figure a check may name; a misspelt one is refused.
    from workbench.errors import DesignFileError

    text = (DESIGNS / "feliu-two-mass.toml").read_text()
    bad = text + '\n[[check]]\nname = "x"\nquantity = "scenarios.adaptive-54g.loop.spectral_radio"\nmax = 1\n'
    f = tmp_path / "bad.toml"
    f.write_text(bad)
    with pytest.raises(DesignFileError, match="loop.spectral_radius"):
        workbench.load_design(f)


def test_inner_optimum_at_the_papers_current_ratio(reports):
    # Issue 17 item 7: beside the file's ±2 A, the optimum and the floor with the current the printed
    # A(z) asks on the design step (a0 = 17.442 A/rad × 0.1 rad, Sec. 6.1.1). A tighter limit can be
    # no faster, the optimum holds its limit, and no controller beats the floor.
    i = _verify_json(reports, "feliu-single-mass")["inner"]
    r = i["at_paper_ratio"]
    assert r["current_per_rad"] == 17.442 and r["current_limit"] == pytest.approx(1.7442, abs=1e-12)
    o = r["optimised"]
    assert o["peak_current"] <= r["current_limit"] * (1 + 1e-9) and o["overshoot"] <= 1e-9
    assert o["settling_time"] >= i["optimised"]["settling_time"] - i["solver"]["resolution"]
    assert r["floor_settling_time"] >= i["floor_settling_time"]
    assert r["floor_settling_time"] - i["solver"]["resolution"] <= o["settling_time"] <= i["settling_time"]


def test_checks_read_the_loop_poles_as_z_domain(reports):
    # loop.poles are z-plane poles of period loop.period: a pole region maps them by s = ln z / T_o.
    # The two-mass dominant pole has Re s = −2.34: decay 2 holds, decay 3 does not.
    from workbench.checks import evaluate_checks
    from workbench.spec.schema import CheckSpec

    d = _verify_json(reports, "feliu-two-mass")
    ok, bad = evaluate_checks(
        (CheckSpec(name="a", quantity="loop.poles", min_decay=2.0), CheckSpec(name="b", quantity="loop.poles", min_decay=3.0)), d
    )
    assert ok.passed and not bad.passed
    assert bad.value["max Re s"] == pytest.approx(-2.338, abs=1e-3)


def test_a_sweep_names_the_loop_checks_it_does_not_evaluate():
    # The sampled-loop figures (scenarios.<name>.loop.*) come from verify's analysis, not from the
    # engine's samples: a sweep says which checks it left out instead of failing or passing them.
    spec = workbench.load_design(DESIGNS / "feliu-two-mass.toml")
    s = workbench.sweep(spec, "adaptive-133g", [("payload", 0.25, 0.3)], 2, grid=True, jobs=1).summary()
    assert s["checks_not_evaluated"] == ["133 g adaptive: the sampled loop it ran (Λ re-placed at the estimate) is stable"]
    assert "133 g: estimate within 10 %" in s["checks"]


def test_no_controller_at_the_papers_ratio_is_reported_not_fatal(monkeypatch, tmp_path):
    # The paper's 17.442 A/rad is a comparison: for another motor there may be no controller at that
    # current; the design then says why instead of failing (the optimiser stubbed: this tests the wiring).
    # An empty cache of its own: the stub's results must neither be read from nor land in the real one.
    from workbench.errors import DesignError
    from workbench.synthesis import inner_optimise as inner_mod

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))

    spec = workbench.load_design(DESIGNS / "feliu-single-mass.toml")
    calls = []

    def fake_optimise(ins, mot, paper, progress=None, floor=None):
        calls.append(mot.current_limit)
        if len(calls) == 2:
            raise DesignError("no controller on the search grid meets it", key="inner.max_overshoot")
        return paper, {"resolution": 3e-4, "converged": True}

    monkeypatch.setattr(inner_mod, "optimise_inner", fake_optimise)
    monkeypatch.setattr(inner_mod, "settling_floor", lambda ins, mot: 0.02)
    d = inner_mod.inner_loop_design(spec, optimise=True).to_dict()
    assert calls == [2.0, pytest.approx(1.7442)]
    r = d["at_paper_ratio"]
    assert r["optimised"] is None and "no controller" in r["why_none"] and r["floor_settling_time"] == 0.02
