"""Controller tuning, Sec. 5.2: (35)/(36), pole re-placement, the 30-160 g pole map."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.control.retune import pole_map, retune_gain, state_matrices

LB = 1 / 453.59237  # lb per g


def test_rule_35_36_closed_form(two_mass):
    g = two_mass.outer.gain
    np.testing.assert_allclose(retune_gain(g, 1.0, "rule"), g, rtol=1e-15)  # ρ = 1: unchanged
    r = 1.7
    out = retune_gain(g, r, "rule")
    np.testing.assert_allclose(out[:2], r * (1 + g[:2]) - 1, rtol=1e-15)  # (35)
    np.testing.assert_allclose(out[2:], r * g[2:], rtol=1e-15)  # (36)


def test_pole_replacement_keeps_the_poles(two_mass):
    # Last bullet of 5.2.2: solve for Λ' so the closed loop with the new tip mass has the nominal poles.
    arm, p0 = two_mass.spec.arm, two_mass.outer.closed_loop_poles
    m = 133 * LB
    g = retune_gain(two_mass.outer.gain, m / arm.masses[-1], "poles", arm, p0)
    A, B = state_matrices(arm, m)
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(A - B @ g[None, :])), np.sort_complex(p0), rtol=1e-9)


def test_pole_map_30_to_160_g(two_mass):
    # Sec. 6.2.3: "deviations less than 20 %" over 30-160 g "by tuning independently the P.D.
    # controllers" -- met by pole re-placement (0 %). The simple law (35)/(36) as printed does not
    # meet it in this model (a finding, README): 73 % on some pole, worse than not retuning (44 %).
    pm = pole_map(two_mass.spec.arm, two_mass.outer.gain, two_mass.outer.closed_loop_poles, np.linspace(30, 160, 27) * LB)
    assert pm.max_deviation["poles"] < 1e-9
    assert pm.max_deviation["rule"] == pytest.approx(0.728, abs=0.005)
    assert pm.max_deviation["none"] == pytest.approx(0.443, abs=0.005)


def test_an_estimate_outside_the_stated_range_tunes_nothing(two_mass):
    # Issue 30, item 9: an estimate beyond ten times (or below a tenth of) the nominal tip mass keeps the
    # nominal tuning, so the work of the tuning tick (a QP re-posed at m̂ took 18.6 ms at m̂ = 1e6) stays
    # that of a real payload. Within the range the estimate tunes as before.
    import dataclasses as dc

    from workbench.control.estimator import ESTIMATE_RANGE
    from workbench.sim.scenario import run_scenario

    spec = two_mass.spec
    sc = next(s for s in spec.scenarios if s.name == "adaptive-54g")
    m_nom = float(spec.arm.masses[-1])
    heavy = run_scenario(two_mass, dc.replace(sc, payload=12 * m_nom), trace=False)
    est = float(heavy.figures["estimated_payload"][0])
    assert est > ESTIMATE_RANGE * m_nom  # the estimator saw the heavy payload ...
    assert float(heavy.tuned[1][0]) == m_nom  # ... and the controller kept the nominal
    inside = run_scenario(two_mass, dc.replace(sc, payload=3 * m_nom), trace=False)
    assert float(inside.tuned[1][0]) == float(inside.figures["estimated_payload"][0]) != m_nom
