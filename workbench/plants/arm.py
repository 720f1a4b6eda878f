"""The whole flexible arm as one linear model: beam (1) + motor (2) + coupling (3).

State z = (θ_m, ω_m, Θ, Θ̇) (d = 2 + 2n). With the motor's friction mode σ fixed, the
arm is linear in the augmented state (z, i, σ·CF), whose inputs are held over a step:

    θ̈_m = (K·i − V·ω_m − C_t − σ·CF)/J,  C_t = s·(h_{n+1}·θ_m + ℋ·Θ)   (2), (3)
    m_j·Θ̈_j = s·(EI·𝒜·Θ + EI·ℬ·θ_m)_j                                   (1)

with s the stiffness scale (it multiplies EI, hence EI·𝒜, EI·ℬ and the coupling alike).
The engine (:mod:`workbench.sim.arm`) integrates it exactly with friction events; the
sampled-loop analysis (:mod:`workbench.analysis.loop`) takes its moving-mode flow with
σ·CF = 0 (Coulomb friction excluded).
"""

from __future__ import annotations

import numpy as np

__all__ = ["arm_generator", "arm_modes"]


def arm_generator(masses, stiffness, inp, coupling, J: float, V: float, K: float, stiffness_scale) -> np.ndarray:
    """The augmented generator M (B, d+2, d+2) of ż = M·(z, i, σ·CF) per batch member (moving motor).

    Parameters
    ----------
    masses
        (B, n) or (n,): the masses, tip last (the file's mass unit).
    stiffness, inp, coupling
        EI·𝒜 (n, n), EI·ℬ (n,), (ℋ, h_{n+1}) (n+1,) of (1), (3).
    J, V, K
        The motor's inertia, viscous coefficient and torque constant (2).
    stiffness_scale
        (B,) or a number: the factor on EI.
    """
    masses = np.atleast_2d(np.asarray(masses, dtype=float))
    Bn, n = masses.shape
    d = 2 + 2 * n
    s = np.broadcast_to(np.asarray(stiffness_scale, dtype=float), (Bn,))
    H = np.asarray(coupling[:n], dtype=float)
    hm = float(coupling[n])
    stiffness = np.asarray(stiffness, dtype=float)
    inp = np.asarray(inp, dtype=float)
    M = np.zeros((Bn, d + 2, d + 2))
    M[:, 0, 1] = 1.0
    M[:, 1, 1] = -V / J
    M[:, 1, 0] = -s * hm / J
    M[:, 1, 2 : 2 + n] = -(s[:, None] * H[None, :]) / J
    M[:, 1, d] = K / J
    M[:, 1, d + 1] = -1.0 / J
    idx = np.arange(n)
    M[:, 2 + idx, 2 + n + idx] = 1.0
    M[:, 2 + n : 2 + 2 * n, 2 : 2 + n] = s[:, None, None] * stiffness[None, :, :] / masses[:, :, None]
    M[:, 2 + n : 2 + 2 * n, 0] = s[:, None] * inp[None, :] / masses
    return M


def arm_modes(masses, stiffness, inp, coupling, J: float, V: float, K: float) -> tuple[np.ndarray, np.ndarray]:
    """(clamped, free) mode frequencies of the arm, rad/s, ascending: clamped √(−eig ℳ⁻¹EI·𝒜), the
    natural frequencies of (1) with the hub held; free, the oscillatory eigenvalues of the whole arm
    (the resonances of current → θ_m)."""
    M = arm_generator(masses, stiffness, inp, coupling, J, V, K, 1.0)[0]
    d = M.shape[0] - 2
    ev = np.linalg.eigvals(M[:d, :d])
    free = np.sort(np.unique(np.round(np.abs(ev.imag[ev.imag > 1e-9]), 9)))
    W = np.asarray(stiffness, dtype=float) / np.asarray(masses, dtype=float).reshape(-1)[:, None]
    clamped = np.sort(np.sqrt(np.abs(np.linalg.eigvals(W).real)))
    return clamped, free
