"""The tip loop designed on the loop that runs: Λ minimising (13)'s cost on the whole sampled loop.

``[outer] method = "sampled"``. The paper's LQR (13) is continuous and sees the arm alone; the
controller runs every T_o on samples, through the inner loop of Fig. 3 with its computation
delay and the compensation (4), behind its own delay, and with velocities by the backward
difference (17). Here Λ keeps the controller's structure and meaning — θ_mr = −Λ·x̂ with
x̂ = (Θ, (Θ − Θ(p−1))/T_o) — and minimises the same cost, ∫ (xᵀR1x + R2·θ_mr²) dt, evaluated
exactly on that loop (:func:`workbench.analysis.period_map.outer_design_model`: the ZOH arm, Fig. 3,
the linear part of (4), both delays as states):

    J(Λ) = tr(P·Σ0),  P = Φᵀ·P·Φ + W(Λ),  Φ = F − G·Λ·S,
    W(Λ) = T_i·Σ_j C_jᵀ·PxᵀR1Px·C_j + T_o·R2·(ΛS)ᵀ(ΛS),  C_j = M_j − N_j·Λ·S,

the cost summed at every inner step of the period (so between outer samples too), with
Σ0 = E·Eᵀ: a unit initial state of the arm, at rest in the controller's memories.

Why a structured gain and not ``dlqr`` on the augmented model: the augmented state holds ω_m,
Θ̇ and the inner loop's memories, and a full-state gain on it needs an observer for what the arm
does not measure; with this structure the controller, the engine, the retuning (35)/(36),
the payload estimator and the exported C are unchanged: only Λ's numbers move. The solve is
the classical optimal output-feedback problem (Levine & Athans 1970): J and its exact
gradient from two discrete Lyapunov equations (P above and Y = Φ·Y·Φᵀ + Σ0),

    ∂J/∂Λ = 2·(T_o·R2·Λ·S·Y·Sᵀ − T_i·Σ_j N_jᵀ·PxᵀR1Px·C_j·Y·Sᵀ − Gᵀ·P·Φ·Y·Sᵀ),

minimised by BFGS from a stabilising start (the continuous Λ of (13) when it stabilises the
sampled loop, else the Λ nearest it, by Nelder–Mead on the spectral radius, that does). J is
finite only where the loop is stable, so every iterate is. A solve that does not converge is
an error (no iterate is reported as an optimum).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.arrays import readonly
from workbench.errors import SolverError
from workbench.synthesis.lqr import LQRResult, _sort_poles

__all__ = ["SampledLQRResult", "sampled_cost", "sampled_lqr"]


@dataclass(frozen=True, eq=False)
class SampledLQRResult(LQRResult):
    """Λ of the sampled design, with the continuous design (13) it started from.

    The inherited fields keep their meaning on the arm alone: ``closed_loop_poles`` are the
    eigenvalues of A − B·Λ of (14) with this Λ; ``riccati``, ``riccati_residual`` are the
    continuous design's (13).

    Attributes
    ----------
    method
        ``"sampled"``.
    continuous
        The continuous design (13) with the same R1, R2.
    cost, cost_continuous
        J of this Λ and of the continuous Λ on the sampled loop (inf: that Λ does not stabilise it).
    spectral_radius, spectral_radius_continuous
        |z|max of the loop the design sees (nominal arm, no friction) with each Λ.
    start
        ``"continuous"`` (the continuous Λ stabilised the loop) or ``"stabilised"``.
    iterations, gradient_norm
        BFGS's iterations and the final relative gradient ‖∂J/∂Λ·Λ‖/J.
    """

    method: str = "sampled"
    continuous: LQRResult | None = None
    cost: float = float("nan")
    cost_continuous: float = float("inf")
    spectral_radius: float = float("nan")
    spectral_radius_continuous: float = float("nan")
    start: str = "continuous"
    iterations: int = 0
    gradient_norm: float = float("nan")

    @property
    def sampled(self) -> dict:
        return {
            "method": self.method,
            "cost": self.cost,
            "cost_continuous": self.cost_continuous,
            "spectral_radius": self.spectral_radius,
            "spectral_radius_continuous": self.spectral_radius_continuous,
            "start": self.start,
            "iterations": self.iterations,
            "gradient_norm": self.gradient_norm,
            "continuous_gain": None if self.continuous is None else self.continuous.gain,
        }


def _lyap(A: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """X = A·X·Aᵀ + Q."""
    from scipy import linalg

    X = linalg.solve_discrete_lyapunov(A, Q)
    return 0.5 * (X + X.T)


def sampled_cost(model, R1: np.ndarray, R2: float, gain, *, gradient: bool = False):
    """J(Λ) of the module doc on ``model`` (:class:`~workbench.analysis.period_map.OuterDesignModel`);
    inf where Λ does not stabilise the loop. With ``gradient``: (J, ∂J/∂Λ)."""
    L = np.asarray(gain, dtype=float)
    Phi = model.closed(L)
    if np.max(np.abs(np.linalg.eigvals(Phi))) >= 1.0:
        return (np.inf, np.full(L.size, np.nan)) if gradient else np.inf
    Qx = model.Px.T @ np.asarray(R1, dtype=float) @ model.Px
    LS = L @ model.S
    C = model.M - model.N[:, :, None] * LS[None, None, :]  # C_j = M_j − N_j·Λ·S
    W = model.inner_period * np.einsum("jab,bc,jcd->ad", C.transpose(0, 2, 1), Qx, C) + model.period * R2 * np.outer(LS, LS)
    W = 0.5 * (W + W.T)
    Sigma0 = model.E @ model.E.T
    P = _lyap(Phi.T, W)
    J = float(np.trace(P @ Sigma0))
    if not gradient:
        return J
    Y = _lyap(Phi, Sigma0)
    YS = Y @ model.S.T
    g = model.period * R2 * LS @ YS
    g -= model.inner_period * np.einsum("ja,ab,jbc,cd->d", model.N, Qx, C, YS)
    g -= model.G @ P @ Phi @ YS
    return J, 2.0 * g


#: Stationarity: ‖∂J/∂ ln Λ‖ / J below this (a Λ off the optimum by δ relative costs ~δ² more; BFGS then
#: Newton on the exact gradient reach ~1e-10 on the shipped arms).
GRADIENT_TOL = 1e-7


def _newton(f, v: np.ndarray, steps: int = 6) -> np.ndarray:
    """Polish BFGS's point by Newton steps on the exact gradient (the Hessian by central differences
    of it), each kept only if it lowers the gradient and not the cost: BFGS stops where its line search loses precision."""
    J, g = f(v)
    for _ in range(steps):
        h = 1e-5 * np.maximum(np.abs(v), 1.0)
        H = np.array([(f(v + hi * e)[1] - f(v - hi * e)[1]) / (2 * hi) for hi, e in zip(h, np.eye(v.size), strict=True)])
        H = 0.5 * (H + H.T)
        try:
            step = np.linalg.solve(H, g)
        except np.linalg.LinAlgError:
            break
        J1, g1 = f(v - step)
        # J's own round-off: the Lyapunov solves lose ~1/(1 − ρ²) of double precision (ρ ≈ 0.99: ~1e-13·100)
        if not (J1 <= J * (1 + 1e-9) and np.linalg.norm(g1) < np.linalg.norm(g)):
            break
        v, J, g = v - step, J1, g1
    return v


def _radius(model, gain) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(model.closed(gain)))))


def sampled_lqr(model, continuous: LQRResult, plant, file: str | None = None) -> SampledLQRResult:
    """Λ minimising the cost of (13) on the sampled loop ``model`` (module doc), from the
    continuous design ``continuous`` (its R1, R2); ``plant``: the beam (14), for the poles of
    A − B·Λ.

    Raises
    ------
    SolverError
        No Λ of this structure near the continuous one stabilises the loop, or BFGS does not converge.
    """
    from scipy import optimize

    R1, R2 = np.asarray(continuous.R1, dtype=float), float(continuous.R2)
    L0 = np.asarray(continuous.gain, dtype=float)
    rho_c = _radius(model, L0)
    J_c = sampled_cost(model, R1, R2, L0)
    start = "continuous"
    if not np.isfinite(J_c):
        start = "stabilised"
        scale = np.maximum(np.abs(L0), 1e-3 * np.max(np.abs(L0)))
        best = optimize.minimize(
            lambda v: _radius(model, v * scale), L0 / scale, method="Nelder-Mead",
            options={"xatol": 1e-6, "fatol": 1e-9, "maxiter": 4000 * L0.size},
        )  # fmt: skip
        L0 = best.x * scale
        if _radius(model, L0) >= 1.0 - 1e-6:
            raise SolverError(
                f"no Λ of the controller's structure near the continuous one stabilises the sampled loop "
                f"(the least |z|max found is {best.fun:.6g}; the continuous Λ gives {rho_c:.6g})",
                key="outer.method",
                file=file,
            )
    scale = np.maximum(np.abs(L0), 1e-3 * np.max(np.abs(L0)))
    J0 = sampled_cost(model, R1, R2, L0)

    def f(v):
        J, g = sampled_cost(model, R1, R2, v * scale, gradient=True)
        if not np.isfinite(J):
            return 1e6 * J0, np.zeros_like(v)  # outside the stable set: the line search steps back
        return J / J0, g * scale / J0

    res = optimize.minimize(f, L0 / scale, jac=True, method="BFGS", options={"gtol": 1e-9, "maxiter": 2000})
    v = _newton(f, res.x)
    L = v * scale
    J, g = sampled_cost(model, R1, R2, L, gradient=True)
    gnorm = float(np.linalg.norm(g * scale) / J) if np.isfinite(J) else float("inf")
    if not np.isfinite(J) or gnorm > GRADIENT_TOL:
        raise SolverError(
            f"the sampled design of Λ did not converge ({res.message}; relative gradient {gnorm:.3g} after "
            f"{res.nit} iterations); no Λ is reported",
            key="outer.method",
            file=file,
        )
    A, B = np.asarray(plant.A), np.asarray(plant.B)
    return SampledLQRResult(
        gain=readonly(L),
        closed_loop_poles=_sort_poles(np.linalg.eigvals(A - B @ L[None, :])),
        riccati=continuous.riccati,
        riccati_residual=continuous.riccati_residual,
        R1=continuous.R1,
        R2=continuous.R2,
        continuous=continuous,
        cost=float(J),
        cost_continuous=float(J_c),
        spectral_radius=_radius(model, L),
        spectral_radius_continuous=rho_c,
        start=start,
        iterations=int(res.nit),
        gradient_norm=gnorm,
    )
