"""Arms from geometry (massless Euler-Bernoulli cantilever, Fig. 1) against (28), (29) and FEM."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.plants.geometry import arm_matrices_from_geometry


def test_equal_spacing_has_the_shape_of_29_and_28():
    # docs/papers.md: (28), (29) fit two equally spaced masses: A11/A22 = 8, A12/A21 = 4,
    # h1 : h2 : h3 = −3 : 1 : 2, and the rows of [A | B] sum to zero.
    A, B, h = arm_matrices_from_geometry(np.array([0.3, 0.3]), 5.0)
    assert A[0, 0] / A[1, 1] == pytest.approx(8.0, rel=1e-12)
    assert A[0, 1] / A[1, 0] == pytest.approx(4.0, rel=1e-12)
    np.testing.assert_allclose(h / h[1], [-3.0, 1.0, 2.0], rtol=1e-12)
    np.testing.assert_allclose(A.sum(axis=1) + B, 0, atol=1e-9)


def test_paper_29_is_proportional_to_the_geometry():
    # (29) is the geometry scaled by EI/l³ = 12.877 lb/s² (and (28) by EI/l), to 1e-5.
    A, B, h = arm_matrices_from_geometry(np.array([1.0, 1.0]), 1.0)
    paper_A = np.array([[-176.6032, 110.377], [27.59425, -22.0754]])
    ratio = paper_A / A
    np.testing.assert_allclose(ratio, ratio[0, 0], rtol=1e-5)
    np.testing.assert_allclose(np.array([66.2262, -5.51885]) / B, ratio[0, 0], rtol=1e-5)
    hr = np.array([-6.159, 2.053, 4.106]) / h
    np.testing.assert_allclose(hr, hr[0], rtol=2e-4)  # (28) printed to 4 digits


def test_single_mass_closed_form():
    # One mass at L: EI·A = −3EI/L³ (the cantilever tip stiffness), h = (−3EI/L, 3EI/L).
    A, B, h = arm_matrices_from_geometry(np.array([0.5]), 2.0)
    assert A[0, 0] == pytest.approx(-3 * 2.0 / 0.5**3)
    np.testing.assert_allclose(h, [-3 * 2.0 / 0.5, 3 * 2.0 / 0.5])


def _fem_condensed_stiffness(x: np.ndarray, EI: float) -> np.ndarray:
    """Independent check: Hermite-cubic beam elements between the masses, clamped at 0,
    statically condensed onto the translations (exact for point loads at nodes)."""
    nodes = np.concatenate([[0.0], x])
    n = len(nodes)
    K = np.zeros((2 * n, 2 * n))
    for e in range(n - 1):
        L = nodes[e + 1] - nodes[e]
        k = (
            EI
            / L**3
            * np.array(
                [
                    [12, 6 * L, -12, 6 * L],
                    [6 * L, 4 * L * L, -6 * L, 2 * L * L],
                    [-12, -6 * L, 12, -6 * L],
                    [6 * L, 2 * L * L, -6 * L, 4 * L * L],
                ]
            )
        )
        idx = [2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3]
        K[np.ix_(idx, idx)] += k
    free = np.arange(2, 2 * n)
    K = K[np.ix_(free, free)]
    t = np.arange(0, len(free), 2)  # translations of nodes 1..n
    r = np.arange(1, len(free), 2)  # rotations
    return K[np.ix_(t, t)] - K[np.ix_(t, r)] @ np.linalg.solve(K[np.ix_(r, r)], K[np.ix_(r, t)])


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6])
def test_agrees_with_finite_elements(n):
    rng = np.random.default_rng(n)
    lengths = rng.uniform(0.05, 0.4, size=n)
    EI = float(rng.uniform(0.5, 20))
    A, B, h = arm_matrices_from_geometry(lengths, EI)
    x = np.cumsum(lengths)
    Kfem = _fem_condensed_stiffness(x, EI)
    A_fem = -(Kfem * x[None, :]) / x[:, None]
    np.testing.assert_allclose(A, A_fem, rtol=1e-8, atol=1e-8 * np.max(np.abs(A_fem)))
    H_fem = -(x[:, None] * Kfem * x[None, :]).sum(axis=0)
    np.testing.assert_allclose(h[:-1], H_fem, rtol=1e-8, atol=1e-8 * np.max(np.abs(H_fem)))
