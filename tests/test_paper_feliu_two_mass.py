"""Feliu, Rattan & Brown 1989, Sec. 6.2: every number printed for the two-mass arm.

Tolerances: half a unit of the last printed digit where the paper rounds; one
unit where it evidently truncates (40.01166 is printed 40.0116); a relative
1e-5 where the paper's own arithmetic on the 6-7 digit data of (29) differs
from exact arithmetic in the 7th digit (stated per test).
"""

from __future__ import annotations

import numpy as np
import pytest


def test_natural_frequencies_sec_6_2(two_mass):
    # Sec. 6.2: "6.014 rad./sec. and 40.0116 rad./sec." -- one unit of the last digit (truncated).
    w = two_mass.plant.natural_frequencies
    assert w[0] == pytest.approx(6.014, abs=1e-3)
    assert w[1] == pytest.approx(40.0116, abs=1e-4)


def test_tip_zero_sec_6_2(two_mass):
    # Sec. 6.2: "a positive zero placed at 35.683" -- half a unit of the last digit.
    assert not two_mass.plant.minimum_phase
    np.testing.assert_allclose(two_mass.feedforward.nmp_zeros, [35.683], atol=5e-4)
    np.testing.assert_allclose(two_mass.plant.mp_zeros, [-35.683], atol=5e-4)


def test_transfer_function_30(two_mass):
    # (30): θ1/θm = 545.7 (s² + 106.10833) / (s⁴ + 1637.1 s² + 57903.3175); relative 1e-5.
    g = two_mass.plant.transfer_functions[0]
    assert g.gain == pytest.approx(545.7, rel=1e-5)
    np.testing.assert_allclose(g.zeros_s2, [-106.10833], rtol=1e-5)
    np.testing.assert_allclose(g.den, [1, 0, 1637.1, 0, 57903.3175], rtol=1e-5, atol=1e-9)


def test_transfer_function_31_with_its_slip(two_mass):
    # (31): θ2/θm = -45.465 (s² - 1273.3)/(...) as printed. docs/papers.md: -45.475 is the value that
    # gives a DC gain of exactly 1 (a rigid rotation); the printed -45.465 is a slip.
    g = two_mass.plant.transfer_functions[1]
    assert g.gain == pytest.approx(-45.475, abs=5e-4)
    assert g.gain != pytest.approx(-45.465, abs=5e-4)
    assert g.dc_gain == pytest.approx(1.0, abs=1e-9)
    np.testing.assert_allclose(g.zeros_s2, [1273.3], rtol=1e-5)


def test_lqr_gain_34(two_mass):
    # (34): Λ = (0.4428 0.5572 0.0534 0.1828), to the 4 printed decimals (half a unit: 5e-5).
    np.testing.assert_allclose(two_mass.outer.gain, [0.4428, 0.5572, 0.0534, 0.1828], atol=5e-5)


def test_lqr_poles_after_34(two_mass):
    # After (34): poles -3.79 ± j7.375, -6.61 ± j40.506 (half a unit of each printed digit).
    p = two_mass.outer.closed_loop_poles
    paper = np.array([-6.61 - 40.506j, -6.61 + 40.506j, -3.79 - 7.375j, -3.79 + 7.375j])
    np.testing.assert_allclose(p.real, paper.real, atol=5e-3)
    np.testing.assert_allclose(p.imag, paper.imag, atol=5e-4)


def test_feedforward_factor_32_33(two_mass):
    # (32), (33): 1 + 0.05605 s + 0.00157075 s² = 1 + 2s/b + 2s²/b² (docs/papers.md); the paper's
    # 0.00157075 is 2/35.683² (b rounded), so relative 3e-5 on it, half a unit on 0.05605.
    f = two_mass.feedforward
    q = f.paper_q
    assert q[0] == 1.0
    assert q[1] == pytest.approx(0.05605, abs=5e-6)
    assert q[2] == pytest.approx(0.00157075, rel=3e-5)
    b = f.nmp_zeros[0]
    np.testing.assert_allclose(q, [1, 2 / b, 2 / b**2], rtol=1e-12)


def test_feedforward_split_32_33(two_mass):
    # (32): θ'_mr = (852.81575 + 2.6791 s²)·q(s)/(0.6697676 (s + 35.6833)²)·P_p
    # (33): θ''_mr = s²(176.6032 + 0.12136 s²)·q(s)/(0.6697676 (s + 35.6833)²)·P_p
    # relative 2e-5 on 2.6791 (printed to 5 digits), 1e-6 on the rest.
    f, p = two_mass.feedforward, two_mass.plant
    np.testing.assert_allclose(p.d_prime[[2, 4]], [2.6791, 852.81575], rtol=2e-5)
    np.testing.assert_allclose(p.d_prime[[0, 1, 3]], 0, atol=1e-9)
    np.testing.assert_allclose(p.d_second, [0.12136, 0, 176.6032, 0, 0], rtol=1e-6, atol=1e-9)
    assert f.paper_gain == pytest.approx(0.6697676, rel=1e-6)
    np.testing.assert_allclose(f.denominator_roots, [-35.6833, -35.6833], atol=5e-5)


def test_split_recombines_21(two_mass):
    # (21): ĝ_n = ĝ'_n + m_n·ĝ''_n at the nominal tip mass, at any s.
    f, m = two_mass.feedforward, two_mass.spec.arm.masses[-1]
    for s in (0.3j, 2.0 + 1j, 17.0j, 50.0):
        assert f.g_hat(s) == pytest.approx(f.g_hat_prime(s) + m * f.g_hat_second(s), rel=1e-10)


def test_steady_state_of_split_sec_6_2_2(two_mass):
    # After (33): θ'_mr → desired tip position and θ''_mr → 0 (a step's final value).
    f = two_mass.feedforward
    assert f.g_hat_prime(0.0) == pytest.approx(1.0, rel=1e-9)
    assert abs(f.g_hat_second(0.0)) < 1e-12
