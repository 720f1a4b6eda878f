"""The outer-loop LQR (13) on the state model (14) → Λ = (Λ_1 Λ_2).

A continuous-time design with the motor angle as the input (see docs/papers.md):
python-control's ``lqr`` with Q = R1, R = R2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.arrays import readonly
from workbench.errors import DesignError
from workbench.plants.beam import BeamModel

__all__ = ["LQRResult", "outer_lqr", "riccati_residual", "check_stabilisable"]


@dataclass(frozen=True, eq=False)
class LQRResult:
    """Result of (13).

    Attributes
    ----------
    gain
        Λ, 2n numbers: θ_mr = −Λ·x (Λ_1 on positions, Λ_2 on velocities).
    closed_loop_poles
        Eigenvalues of A − B·Λ, sorted by real then imaginary part.
    riccati
        The stabilising solution X of AᵀX + XA − XBR2⁻¹BᵀX + R1 = 0.
    riccati_residual
        ‖AᵀX + XA − XBR2⁻¹BᵀX + R1‖_F / ‖X‖_F.
    R1, R2
        The weights used.
    """

    gain: np.ndarray
    closed_loop_poles: np.ndarray
    riccati: np.ndarray
    riccati_residual: float
    R1: np.ndarray
    R2: float

    @property
    def sampled(self) -> dict | None:
        """What the sampled design adds (:class:`workbench.synthesis.sampled_lqr.SampledLQRResult`); None here."""
        return None

    def feedback(self, model: BeamModel):
        """The closed loop ẋ = (A − BΛ)x + Bv, θ_m = v − Λx, as a python-control ``StateSpace``
        (input ``v``, outputs the state ``theta1 … dthetan``).

        Notes
        -----
        At rest the beam is straight (Θ_j = θ_m, the rows of [EI·𝒜 | EI·ℬ] summing to zero), so
        θ_m = v − (Σ_j Λ_θj)·θ_m: the DC gain from v to every Θ_j is 1/(1 + Σ_j Λ_θj) — 0.5 for Λ
        of (34), whose position gains sum to 1. The general scheme does not drive v: the
        feedforward (21) gives θ_mr and Λ acts on x_r − x̂ (13), (21).
        """
        import control as ct

        n = len(self.gain) // 2
        states = [f"theta{i + 1}" for i in range(n)] + [f"dtheta{i + 1}" for i in range(n)]
        return ct.ss(
            model.A - model.B @ self.gain[None, :], model.B, np.eye(len(self.gain)), 0,
            inputs=["v"], outputs=states, states=states, name="lqr_loop",
        )  # fmt: skip


def _sort_poles(p: np.ndarray) -> np.ndarray:
    p = np.asarray(p, dtype=complex)
    return p[np.lexsort((np.round(p.imag, 9), np.round(p.real, 9)))]


def riccati_residual(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: float, X: np.ndarray) -> float:
    """Relative residual of the continuous algebraic Riccati equation."""
    res = A.T @ X + X @ A - X @ B @ B.T @ X / R + Q
    return float(np.linalg.norm(res) / max(np.linalg.norm(X), 1e-300))


def check_stabilisable(A: np.ndarray, B: np.ndarray, Q: np.ndarray, file: str | None = None) -> None:
    """PBH eigenvector tests: (A, B) stabilisable and (Q^½, A) detectable, else :class:`DesignError`.

    For every eigenvalue with Re ≥ 0: its left eigenvector must see B and its right
    eigenvector must be seen by Q^½, each relative to the vectors' norms (above 1e-14: an
    exactly unreachable mode gives ~1e-17, an ill-conditioned but real one ~1e-11; scale-free,
    so arms whose masses span decades are judged correctly; a rank test with a
    tolerance relative to ‖A‖ is not).
    """
    from scipy import linalg

    eig, W, V = linalg.eig(A, left=True, right=True)
    scale = max(1.0, float(np.max(np.abs(eig))))
    w, U = np.linalg.eigh(Q)
    Qh = (U * np.sqrt(np.clip(w, 0, None))) @ U.T
    bn = max(np.linalg.norm(B), 1e-300)
    qn = max(np.linalg.norm(Qh), 1e-300)
    for k, lam in enumerate(eig):
        if lam.real < -1e-9 * scale:
            continue
        wl, vr = W[:, k], V[:, k]
        if np.linalg.norm(wl.conj() @ B) / (np.linalg.norm(wl) * bn) < 1e-14:
            raise DesignError(
                f"the pair (A, B) of (14) is not stabilisable: the mode at {lam.real:.6g}{lam.imag:+.6g}j cannot be moved by θ_m",
                file=file,
                key="arm.input",
                expected="an input EI·B that reaches every mode",
            )
        if np.linalg.norm(Qh @ vr) / (np.linalg.norm(vr) * qn) < 1e-14:
            raise DesignError(
                f"R1 does not see the mode at {lam.real:.6g}{lam.imag:+.6g}j, so (13) has no stabilising solution",
                file=file,
                key="outer.R1",
                expected="R1 weighting every mode of (14), e.g. a positive weight on the tip position",
            )


def outer_lqr(model: BeamModel, R1: np.ndarray, R2: float, file: str | None = None) -> LQRResult:
    """Solve the LQR (13) for the beam (14).

    Parameters
    ----------
    model
        The beam model.
    R1
        State weight, 2n×2n, positive semi-definite.
    R2
        Weight on the motor-angle input, > 0.

    Returns
    -------
    LQRResult

    Notes
    -----
    Minimises ∫ (xᵀR1x + R2·θ_mr²) dt subject to (14); the gain is
    Λ = R2⁻¹BᵀX with X the stabilising solution of the Riccati equation.
    """
    from scipy import linalg

    A, B = np.asarray(model.A), np.asarray(model.B)
    check_stabilisable(A, B, np.asarray(R1), file)
    R = np.array([[R2]], dtype=float)
    try:  # python-control's lqr without slycot, written out: a design does not import python-control
        X = linalg.solve_continuous_are(A, B, np.asarray(R1, dtype=float), R)
        K = np.linalg.solve(R, B.T @ X)
    except Exception as exc:  # scipy raises various types for ill-posed problems
        raise DesignError(f"the Riccati equation of (13) has no stabilising solution: {exc}", file=file, key="outer.R1") from None
    K = np.asarray(K, dtype=float).ravel()
    X = np.asarray(X, dtype=float)
    poles = _sort_poles(np.linalg.eigvals(A - B @ K[None, :]))
    if not np.all(poles.real < 0):
        raise DesignError("the LQR closed loop is not stable", file=file, key="outer.R1")
    return LQRResult(
        gain=readonly(K),
        closed_loop_poles=poles,
        riccati=readonly(X),
        riccati_residual=riccati_residual(A, B, np.asarray(R1), R2, X),
        R1=R1,
        R2=R2,
    )
