"""Arms from geometry: point masses on a massless Euler–Bernoulli cantilever.

The beam is clamped at the hub, whose angle is θ_m; mass i sits at
x_i = l_1 + … + l_i. In the hub frame the deflections w = X·(Θ − θ_m·1), with
X = diag(x_i) and θ_i the angle of Fig. 1 (small deflections). The cantilever's
flexibility is δ_ij = x_i²(3x_j − x_i)/(6EI) for x_i ≤ x_j (the closed-form
tip-load deflection), its stiffness 𝒦 = δ⁻¹, and Newton on each mass gives

    m_i·x_i·θ̈_i = −(𝒦·w)_i   ⇒   ℳ·Θ̈ = EI·𝒜·Θ + EI·ℬ·θ_m  (1),
    EI·𝒜 = −X⁻¹·𝒦·X,   EI·ℬ = X⁻¹·𝒦·X·1,

so the rows of [EI·𝒜 | EI·ℬ] sum to zero (a rigid rotation strains nothing).
The root bending moment, the coupling torque (3) on the motor, is
C_t = Σ_i x_i·(𝒦·w)_i with opposite sign to w:

    ℋ = −1ᵀ·X·𝒦·X,   h_{n+1} = 1ᵀ·X·𝒦·X·1.

Units: any coherent system in which force = mass × length / time² (SI: kg, m,
N·m², giving EI·𝒜 in kg/s² and ℋ in N·m/rad). Not lb-mass with lbf·in².
"""

from __future__ import annotations

import numpy as np

__all__ = ["cantilever_flexibility", "arm_matrices_from_geometry"]


def cantilever_flexibility(positions: np.ndarray, EI: float) -> np.ndarray:
    """δ_ij: deflection at x_i per unit load at x_j of a clamped–free beam."""
    x = np.asarray(positions, dtype=float)
    a = np.minimum.outer(x, x)
    b = np.maximum.outer(x, x)
    return a * a * (3 * b - a) / (6 * EI)


def arm_matrices_from_geometry(lengths: np.ndarray, EI: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """EI·𝒜, EI·ℬ of (1) and (h_1..h_{n+1}) of (3) for masses spaced by ``lengths``.

    Parameters
    ----------
    lengths
        l_1..l_n: hub to mass 1, then between consecutive masses.
    EI
        Bending stiffness of the beam (constant along it).

    Returns
    -------
    stiffness, input, coupling
    """
    x = np.cumsum(np.asarray(lengths, dtype=float))
    K = np.linalg.inv(cantilever_flexibility(x, EI))
    K = 0.5 * (K + K.T)
    XKX = x[:, None] * K * x[None, :]
    stiffness = -(K * x[None, :]) / x[:, None]  # −X⁻¹·𝒦·X
    inp = -stiffness.sum(axis=1)
    H = -XKX.sum(axis=0)
    return stiffness, inp, np.concatenate([H, [-H.sum()]])
