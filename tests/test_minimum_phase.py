"""The minimum-phase scheme (Sec. 4.1, 6.1.2): (7), (8), (26), (27)."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.synthesis.minphase import pd_loop_poles


def test_tustin_reproduces_27(single_mass):
    # (27): G_c(z) = 3281.25 (1 − 0.987 z⁻¹)/(1 − 0.74 z⁻¹), from (164.0625 + 37.5 s)/(1 + s/100) at 3 ms.
    # Zero and pole to half a unit of their printed digits; the gain to 5e-4 relative, because the
    # printed 3281.25 = 20·164.0625 was computed from the rounded zero and pole (design file note).
    pd = single_mass.pd
    assert pd.period == 0.003
    assert pd.z0 == pytest.approx(0.987, abs=5e-4)
    assert pd.zp == pytest.approx(0.74, abs=5e-3)
    assert pd.K == pytest.approx(3281.25, rel=5e-4)
    # Tustin keeps the DC gain: G_c(1) = kp.
    assert pd.K * (1 - pd.z0) / (1 - pd.zp) == pytest.approx(pd.kp, rel=1e-12)
    assert 3281.25 * (1 - 0.987) / (1 - 0.74) == pytest.approx(164.0625, rel=1e-12)


def test_tustin_scale_invariance():
    # (T, kd, p) → (T/2, kd/2, 2p) gives the same G_c(z): why the period cannot be read off (27).
    from workbench.synthesis.minphase import tustin_pd

    np.testing.assert_allclose(tustin_pd(164.0625, 75.0, 50.0, 0.006), tustin_pd(164.0625, 37.5, 100.0, 0.003), rtol=1e-12)


def test_linearising_feedback_26_corrected(single_mass):
    # (26) as corrected in docs/papers.md: θ_mr = η/2362.5 + θ1 (the text prints − θ_m).
    pd = single_mass.pd
    assert pd.eta_gain == pytest.approx(1 / 2362.5, rel=1e-12)
    np.testing.assert_allclose(pd.theta_gains, [1.0], rtol=1e-12)
    assert pd.gain_block == 54.0  # the block m_n of Fig. 4 (m_n/EI with EI outside A, B)


@pytest.mark.parametrize("fixture", ["single_mass", "two_mass"])
def test_linearising_loop_gives_double_integrator_8(fixture, request):
    # (7) on (14): θ_n/η = 1/(m_n s²) (8); its other poles are the zeros of g_n, so an NMP arm
    # gets unstable internal modes (Sec. 4.1).
    res = request.getfixturevalue(fixture)
    arm, A, B = res.spec.arm, res.plant.A, res.plant.B
    n = arm.n
    cb, ca = arm.input[-1], arm.stiffness[-1]
    K = np.concatenate([-ca / cb, np.zeros(n)])  # θ_m = (η − C_n·EI·A·Θ)/(C_n·EI·B)
    Acl = A + B @ K[None, :]
    Bcl = B / cb
    C = np.zeros(2 * n)
    C[n - 1] = 1
    for s in (0.5j, 3 + 2j, 20.0):
        g = C @ np.linalg.solve(s * np.eye(2 * n) - Acl, Bcl[:, 0])
        assert g == pytest.approx(1 / (arm.masses[-1] * s * s), rel=1e-9)
    ev = np.linalg.eigvals(Acl)
    zeros = res.plant.tip_zeros
    for z in zeros:
        assert np.min(np.abs(ev - z)) < 1e-6 * max(1, abs(z))


def test_ideal_loop_margin_sec_6_1_3(single_mass):
    # With the inner loop idealised as 1 the 3 ms loop keeps a gain margin above 54/15.73 = 3.43,
    # so the instability of Fig. 14 is *not* predicted by the ideal analysis: it takes the inner
    # loop's lag (tests/test_verify.py reproduces it in the full simulation).
    pd = single_mass.pd
    radius = lambda m: np.max(np.abs(pd_loop_poles(pd.K, pd.z0, pd.zp, pd.period, pd.delay, 54.0 / m)))  # noqa: E731
    assert radius(54.0) < 1 and radius(142.0) < 1
    assert pd.gain_margin == pytest.approx(5.98, abs=0.01)
