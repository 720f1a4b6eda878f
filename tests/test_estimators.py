"""Payload estimators of Sec. 5.1: exact on noise-free model data; the Sec. 6 estimates."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import DESIGNS

from workbench.sim.estimators import ESTIMATORS, estimate, estimator_init, estimator_update


@pytest.mark.parametrize("kind", ESTIMATORS)
def test_exact_on_model_data(kind):
    # θ_n = c·t² from rest satisfies (1)'s tip row m·θ̈_n = f with f = 2·m·c: the parabola fit of (18),
    # the integral and the double integral (19) are then exact, so every estimator returns m (1e-9).
    m, c, T = 0.12136, 0.7, 0.003
    st = estimator_init(kind, 1, T, fit=9)
    for k in range(200):
        t = k * T
        st = estimator_update(st, np.array([c * t * t]), np.array([2 * m * c]))
    assert estimate(st)[0] == pytest.approx(m, rel=1e-9)


def test_estimates_of_sec_6_2_3(request):
    # Sec. 6.2.3: 54 g → 58 g and 133 g → 120 g in the experiments (both within 10 %, Sec. 7). The
    # noise-free simulation with (18), the 100 rad/s low-pass and a 9-point parabola: within 10 %.
    import workbench
    from workbench.sim.scenario import run_scenario

    res = workbench.design(workbench.load_design(DESIGNS / "feliu-two-mass.toml"), optimise=False)
    for name, true in (("adaptive-54g", 54.0), ("adaptive-133g", 133.0)):
        sc = next(s for s in res.spec.scenarios if s.name == name)
        est_g = run_scenario(res, sc, trace=False).figures["estimated_payload"][0] * 453.59237
        assert est_g == pytest.approx(true, rel=0.10)


def test_double_integral_estimator_single_mass_sec_6_1_3():
    # Sec. 6.1.3: identification by (19); at 15.73, 54 and 142 g within 1 % without noise.
    import workbench
    from workbench.sim.scenario import run_scenario

    res = workbench.design(workbench.load_design(DESIGNS / "feliu-single-mass.toml"), optimise=False)
    sc = next(s for s in res.spec.scenarios if s.name == "adaptive-54g")
    pay = np.array([15.73, 54.0, 142.0])
    est = run_scenario(res, sc, payload=pay, trace=False).figures["estimated_payload"]
    np.testing.assert_allclose(est, pay, rtol=0.01)
