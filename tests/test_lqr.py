"""The outer-loop LQR (13): closed-form cases and independent solvers."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import linalg

from workbench.errors import DesignError
from workbench.synthesis.lqr import check_stabilisable, riccati_residual


def test_double_integrator_closed_form():
    # ẍ = u, Q = I, R = 1 through the workbench's outer_lqr: K = [1, √3] (the textbook case;
    # Drake's controllers_test), closed-loop poles (−√3 ± j)/2, X = [[√3, 1], [1, √3]]; 1e-12.
    from types import SimpleNamespace

    from workbench.synthesis.lqr import outer_lqr

    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    res = outer_lqr(SimpleNamespace(A=A, B=B), np.eye(2), 1.0)
    np.testing.assert_allclose(res.gain, [1.0, np.sqrt(3.0)], rtol=1e-12)
    np.testing.assert_allclose(res.riccati, [[np.sqrt(3.0), 1.0], [1.0, np.sqrt(3.0)]], rtol=1e-12)
    np.testing.assert_allclose(
        np.sort_complex(res.closed_loop_poles), np.sort_complex((-np.sqrt(3) + np.array([1j, -1j])) / 2), rtol=1e-12
    )
    assert res.riccati_residual < 1e-12 and riccati_residual(A, B, np.eye(2), 1.0, res.riccati) == res.riccati_residual


@pytest.mark.parametrize("fixture", ["two_mass", "single_mass", "three_mass"])
def test_lqr_matches_scipy_riccati(fixture, request):
    # Λ = R2⁻¹ Bᵀ X with X from scipy's solve_continuous_are (an independent solver).
    res = request.getfixturevalue(fixture)
    A, B = res.plant.A, res.plant.B
    lqr = res.outer.continuous if res.outer.sampled is not None else res.outer  # the three-mass arm is designed sampled
    X = linalg.solve_continuous_are(A, B, lqr.R1, np.array([[lqr.R2]]))
    np.testing.assert_allclose(lqr.gain, (B.T @ X).ravel() / lqr.R2, rtol=1e-7, atol=1e-10)
    assert lqr.riccati_residual < 1e-9
    assert np.all(lqr.closed_loop_poles.real < 0)


def test_three_mass_closed_loop_poles_are_eigenvalues(three_mass):
    A, B, K = three_mass.plant.A, three_mass.plant.B, three_mass.outer.gain
    ev = np.sort_complex(np.linalg.eigvals(A - B @ K[None, :]))
    np.testing.assert_allclose(np.sort_complex(three_mass.outer.closed_loop_poles), ev, rtol=1e-10)


def test_unstabilisable_pair_is_rejected():
    # Two decoupled undamped modes, the input reaching only one: not stabilisable.
    A = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [-1, 0, 0, 0], [0, -4, 0, 0]], dtype=float)
    B = np.array([[0], [0], [1], [0]], dtype=float)
    with pytest.raises(DesignError, match="not stabilisable"):
        check_stabilisable(A, B, np.eye(4))


def test_undetectable_weight_is_rejected():
    A = np.array([[0, 1], [-1, 0]], dtype=float)
    B = np.array([[0], [1]], dtype=float)
    with pytest.raises(DesignError, match="R1 does not see"):
        check_stabilisable(A, B, np.zeros((2, 2)))
