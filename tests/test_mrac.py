"""Hwang 1985 (issue 6 foundation): P of (40) and (42), (45), the reference model of (50), J_s (49)."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.synthesis.mrac import reference_model
from workbench.synthesis.trajectory import circle, moving_frame

# (50): A_1 = diag(400), A_2 = diag(40), Γ_1 (printed F_1) = diag(400), Γ_2 (printed F_2) = diag(1)
RM = reference_model([400.0] * 3, [40.0] * 3, [400.0] * 3, [1.0] * 3)


def test_p40_satisfies_42_and_matches_a_lyapunov_solver():
    # (42): A_MᵀP + PA_M = −2 diag(Γ_1, Γ_2), exactly with P_22 = A_2⁻¹Γ_1A_1⁻¹ + A_2⁻¹Γ_2 (not "V_2⁻¹").
    assert RM.residual_42 < 1e-14
    np.testing.assert_allclose(RM.P, RM.P_lyapunov, rtol=1e-10)
    assert np.all(np.linalg.eigvalsh(RM.P) > 0)


def test_reference_model_eigenvalues_50():
    # After (50): "so that the eigenvalues of the reference model are at −20" (s² + 40s + 400 = (s + 20)²).
    np.testing.assert_allclose(RM.eigenvalues, -20.0, atol=1e-5)


def test_time_constants_45():
    # (45): τ = (γ_1 + λ_1γ_2)/(λ_2γ_1) = (400 + 400·1)/(40·400) = 0.05 s with (50).
    np.testing.assert_allclose(RM.time_constants, 0.05, rtol=1e-15)


@pytest.mark.parametrize("phi", [0.0, 0.7, 2.5, -1.9])
def test_moving_frame_is_49_as_printed(phi):
    a, b = np.radians(30), np.radians(60)  # Fig. 3: α = 30°, β = 60°
    ca, sa, cb, sb, cp, sp = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(phi), np.sin(phi)
    printed = np.array(  # (49), printed column by column
        [
            [cp * ca * cb - sp * sa, cp * sa * cb + sp * ca, -cp * sb],
            [-sp * ca * cb - cp * sa, -sp * sa * cb + cp * ca, sp * sb],
            [ca * sb, sa * sb, cb],
        ]
    )
    Js = moving_frame(phi, a, b)
    np.testing.assert_allclose(Js, printed, atol=1e-15)
    np.testing.assert_allclose(Js @ Js.T, np.eye(3), atol=1e-14)
    # tangent = dr/dφ normalised, normal points to the centre, for the 10 cm circle of Fig. 3
    c = np.array([0.30, 0.30, 0.40])
    h = 1e-6
    d = (circle(phi + h, c, 0.10, a, b) - circle(phi - h, c, 0.10, a, b))[0] / (2 * h)
    np.testing.assert_allclose(d / np.linalg.norm(d), Js[0], atol=1e-9)
    r = circle(phi, c, 0.10, a, b)[0]
    np.testing.assert_allclose((c - r) / 0.10, Js[1], atol=1e-12)
