"""The optimal feedforward (10)-(12) for any number of NMP zeros."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.polynomials import taylor_ratio
from workbench.synthesis.feedforward import h2_norm_squared


def test_h2_norm_first_order():
    # ∫ (e^{-at})² dt = 1/(2a) for 1/(s + a).
    assert h2_norm_squared(np.array([1.0]), np.array([1.0, 3.0])) == pytest.approx(1 / 6, rel=1e-12)


def test_alpha_one_zero_closed_form(two_mass):
    # One zero b: (s+b)/(s³(s−b)) = −1/s³ − (2/b)/s² − (2/b²)/s + …  ⇒ (α0, α1, α2) = (−2/b², −2/b, −1).
    b = two_mass.feedforward.nmp_zeros[0]
    np.testing.assert_allclose(two_mass.feedforward.alpha, [-2 / b**2, -2 / b, -1.0], rtol=1e-12)


def test_cost_10_one_zero_closed_form(two_mass):
    # With one zero, 1 − g·ĝ = (2s³/b²)/(s + b), so e = 4/(b²(s+b)) and J = 8/b⁵ (derived in README).
    b = two_mass.feedforward.nmp_zeros[0]
    assert two_mass.feedforward.cost == pytest.approx(8 / b**5, rel=1e-10)


@pytest.mark.parametrize("fixture", ["two_mass", "single_mass", "three_mass"])
def test_filter_value_one_and_triple_zero(fixture, request):
    # (12): g_n·ĝ_n(0) = 1 and 1 − g_n·ĝ_n has a triple zero at s = 0 (the optimality condition).
    f = request.getfixturevalue(fixture).feedforward
    assert f.filter(0.0) == pytest.approx(1.0, abs=1e-12)
    assert np.max(f.low_order_residual) < 1e-10
    for s in (1e-3, 2e-3):  # |1 − F(s)| = O(s³)
        assert abs(1 - f.filter(s)) < 1e3 * s**3 * max(1.0, float(np.max(np.abs(f.q))))


def test_filter_is_g_times_g_hat(three_mass):
    # (12) = g_n(s)·ĝ_n(s) of (11), evaluated independently at a few points.
    g = three_mass.plant.tip
    f = three_mass.feedforward
    for s in (0.7j, 5 + 3j, 40j, 120.0):
        gn = np.polyval(g.num, s) / np.polyval(g.den, s)
        assert gn * f.g_hat(s) == pytest.approx(f.filter(s), rel=1e-8)


def test_optimum_beats_perturbations(three_mass):
    # Any other admissible filter B·(Q + s³R) (still bounded, still triple zero) costs more.
    f = three_mass.feedforward
    b = f.nmp_zeros
    Bnum, Bden = np.poly(b), np.poly(-b)
    rng = np.random.default_rng(1)
    J0 = f.cost
    for _ in range(20):
        r = rng.normal(size=1) * 1e-7
        pole = 50.0
        # Q̃ = Q + r s³/(s + pole): F = B·Q̃ = B·(Q(s+pole) + r s³)/(s+pole)
        qn = np.polyadd(np.polymul(f.q, [1, pole]), np.r_[r, 0, 0, 0])
        Fn, Fd = np.polymul(qn, Bnum), np.polymul([1, pole], Bden)
        e_num = 2 * np.polysub(Fd, Fn)[:-3]
        assert h2_norm_squared(e_num, Fd) >= J0 * (1 - 1e-9)


def test_taylor_ratio_conjugate_pair_is_real():
    # A complex NMP pair still gives real α (the set is conjugate-closed).
    r = taylor_ratio([3 + 4j, 3 - 4j], 2)
    assert np.isrealobj(r)
    assert r[0] == pytest.approx(1.0)  # (−1)² for two zeros


def test_minimum_phase_arm_filter_is_identity(single_mass):
    # No NMP zeros: α = (0, 0, 1), g_n·ĝ_n = 1, ĝ_n = g_n⁻¹ (Sec. 4.2.1), cost 0.
    f = single_mass.feedforward
    np.testing.assert_allclose(f.alpha, [0, 0, 1])
    assert f.cost == 0.0
    g = single_mass.plant.tip
    s = 2 + 1j
    assert f.g_hat(s) * np.polyval(g.num, s) / np.polyval(g.den, s) == pytest.approx(1.0)


def test_reference_filters_are_bounded_16(three_mass):
    # Θ_r/P_p = Υ(s)·g_n·ĝ_n (15), (16): the NMP roots of Υ's denominator are cancelled,
    # so every reference filter has its poles in the left half-plane.
    for r in three_mass.feedforward.reference:
        assert np.all(np.roots(r.den).real < 0)
    # and the tip's reference filter is the filter (12) itself
    tip = three_mass.feedforward.reference[-1]
    for s in (1j, 7.0):
        assert tip(s) == pytest.approx(three_mass.feedforward.filter(s), rel=1e-9)
