"""Hwang 1985, Sec. 3-4: the reference model (21)/(39), P of (40), (42), (45).

A_M = [[0, I], [−A_1, −A_2]] with A_1 = diag(λ_1i), A_2 = diag(λ_2i) (39), and

    P = [[A_2⁻¹Γ_1 + A_2Γ_1A_1⁻¹ + A_2⁻¹Γ_2A_1,  Γ_1A_1⁻¹],
         [A_1⁻¹Γ_1,                               A_2⁻¹Γ_1A_1⁻¹ + A_2⁻¹Γ_2]]   (40)

(the text prints "V_2⁻¹" in P_22: it is A_2⁻¹, docs/papers.md), for which
A_Mᵀ·P + P·A_M = −2·diag(Γ_1, Γ_2) (42) exactly. (50) prints F_1, F_2 for Γ_1, Γ_2.
On v = 0 the position error decays with the time constant
τ_i = (γ_1i + λ_1i·γ_2i)/(λ_2i·γ_1i) (45).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ReferenceModel", "reference_model"]


@dataclass(frozen=True, eq=False)
class ReferenceModel:
    """The reference model (21) with A_1 = diag(λ_1i), A_2 = diag(λ_2i) (39) and P of (40)."""

    lam1: np.ndarray
    lam2: np.ndarray
    gam1: np.ndarray
    gam2: np.ndarray
    A_M: np.ndarray
    P: np.ndarray
    P_lyapunov: np.ndarray  # the Lyapunov solver's P for the same right-hand side
    residual_42: float  # ‖A_MᵀP + PA_M + 2·diag(Γ_1, Γ_2)‖ / ‖P‖
    time_constants: np.ndarray  # (45)
    eigenvalues: np.ndarray


def reference_model(lam1, lam2, gam1, gam2) -> ReferenceModel:
    """Build (39)-(45) from the diagonals of A_1, A_2, Γ_1, Γ_2."""
    from scipy import linalg

    l1, l2, g1, g2 = (np.asarray(x, dtype=float) for x in (lam1, lam2, gam1, gam2))
    k = l1.size
    A1, A2, G1, G2 = np.diag(l1), np.diag(l2), np.diag(g1), np.diag(g2)
    iA1, iA2 = np.diag(1 / l1), np.diag(1 / l2)
    A_M = np.block([[np.zeros((k, k)), np.eye(k)], [-A1, -A2]])
    P = np.block([[iA2 @ G1 + A2 @ G1 @ iA1 + iA2 @ G2 @ A1, G1 @ iA1], [iA1 @ G1, iA2 @ G1 @ iA1 + iA2 @ G2]])
    Q = 2 * linalg.block_diag(G1, G2)
    P_lyap = linalg.solve_continuous_lyapunov(A_M.T, -Q)
    res = np.linalg.norm(A_M.T @ P + P @ A_M + Q) / np.linalg.norm(P)
    return ReferenceModel(
        lam1=l1,
        lam2=l2,
        gam1=g1,
        gam2=g2,
        A_M=A_M,
        P=P,
        P_lyapunov=P_lyap,
        residual_42=float(res),
        time_constants=(g1 + l1 * g2) / (l2 * g1),
        eigenvalues=np.sort_complex(np.linalg.eigvals(A_M)),
    )
