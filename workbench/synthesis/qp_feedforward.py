"""Constraint-aware feedforward: a finite-horizon QP at the outer period (OSQP).

The analytic optimum (11)/(12) ignores the motor's limits. Here the motor-angle
sequence u_0..u_{N−1} (held by a zero-order hold at the outer period T, the
inner loop taken as 1 as in Sec. 4) minimises

    Σ_j (θ_n(t_j) − P_p(t_j))²·(T/4) + w·Σ_k (u_k − u_{k−1})²   (t_j every T/4)

subject to the sampled beam (14), |u_k| ≤ ``motor_max``, |u_k − u_{k−1}| ≤
``rate_max``·T (what the inner loop can follow), and rest at the end
(x_N = (D·1, 0), u_{N−1} = D). Condensed: θ_n = G·u with G the sampled impulse
response, so the QP has N variables. OSQP solves it, warm-started from the
analytic filter sampled (and, when re-solved for a new payload, from the previous
solution). The analytic filter, sampled and run through the same sampled beam,
is reported beside it on the same cost.

The two answer different questions: (11) is the optimal LTI filter for the
parabola P_p = 2/s³ (whose optimal motor command even holds an impulse at t = 0,
which no sampled sequence reproduces); the QP is the optimal command for the
actual move. So with bounds that do not bind the QP tracks better than the
analytic filter (about 25× lower cost on the two-mass move) with a livelier
command, and they do not coincide; with binding bounds the QP is the feasible one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse

from workbench.errors import DesignError, SolverError
from workbench.plants.motor import zoh
from workbench.sim.profiles import Profile, filter_profile
from workbench.synthesis.adaptation import state_matrices

__all__ = ["QPFeedforward", "qp_feedforward", "sampled_response", "unconstrained_solution", "SUB"]

#: Fractions of the period at which the tip is also tracked (so the QP cannot
#: buy exact samples with wild motion between them).
SUB = (0.25, 0.5, 0.75)


@dataclass(frozen=True, eq=False)
class QPFeedforward:
    """The QP optimum beside the analytic filter sampled, on the same sampled beam."""

    t: np.ndarray
    u: np.ndarray  # QP motor-angle sequence
    tip: np.ndarray
    u_analytic: np.ndarray
    tip_analytic: np.ndarray
    reference: np.ndarray
    cost: float  # Σ e²·T, the discrete counterpart of (10)
    cost_analytic: float
    peak_motor: float
    peak_rate: float
    peak_motor_analytic: float
    peak_rate_analytic: float
    analytic_violates: bool
    binding: bool
    status: str
    iterations: int

    def to_dict(self) -> dict:
        return {
            "cost": self.cost,
            "cost_analytic": self.cost_analytic,
            "peak_motor": self.peak_motor,
            "peak_rate": self.peak_rate,
            "peak_motor_analytic": self.peak_motor_analytic,
            "peak_rate_analytic": self.peak_rate_analytic,
            "analytic_violates_bounds": self.analytic_violates,
            "bounds_bind": self.binding,
            "max_difference_from_analytic": float(np.max(np.abs(self.u - self.u_analytic))),
            "status": self.status,
            "iterations": self.iterations,
        }


def _sampled(arm, tip_mass: float, T: float):
    A, B = state_matrices(arm, tip_mass)
    Phi, Gam = zoh(A, B, T)
    return Phi, Gam[:, 0]


def sampled_response(Phi, Gam, n: int, N: int, sub: tuple = ()) -> tuple[np.ndarray, np.ndarray]:
    """G: the tip at k + 1 (and at the fractions ``sub`` of each period, given as
    (Φ_f, Γ_f) pairs) from u_0..u_k, rows ordered in time; F (2n×N): x_N from u."""
    maps = [*sub, (Phi, Gam)]
    rows = []
    for Pf, Gf in maps:
        # tip at k + f from u_j (j ≤ k): C·Pf·Φ^(k−j)·Γ for j < k, C·Gf for j = k
        x = Gam.copy()
        h = np.empty(N)
        h[0] = Gf[n - 1]
        for k in range(1, N):
            h[k] = (Pf @ x)[n - 1]
            x = Phi @ x
        Gk = np.zeros((N, N))
        for k in range(N):
            Gk[k, : k + 1] = h[k::-1]
        rows.append(Gk)
    G = np.stack(rows, axis=1).reshape(N * len(maps), N)
    F = np.zeros((2 * n, N))
    x = Gam.copy()
    for j in range(N - 1, -1, -1):
        F[:, j] = x
        x = Phi @ x
    return G, F


def unconstrained_solution(G, F, r, x_final, D, w, N):
    """The equality-constrained least squares in closed form (KKT), for tests."""
    Dm = np.eye(N) - np.eye(N, k=-1)
    H = G.T @ G + w * Dm.T @ Dm
    Aeq = np.vstack([F, np.eye(N)[-1:]])
    beq = np.concatenate([x_final, [D]])
    K = np.block([[2 * H, Aeq.T], [Aeq, np.zeros((Aeq.shape[0], Aeq.shape[0]))]])
    rhs = np.concatenate([2 * G.T @ r, beq])
    return np.linalg.solve(K, rhs)[:N]


def qp_feedforward(
    result,
    profile: Profile,
    *,
    tip_mass: float | None = None,
    motor_max: float,
    rate_max: float,
    effort_weight: float = 1e-6,
    tail: float = 0.3,
    warm: np.ndarray | None = None,
    file: str | None = None,
) -> QPFeedforward:
    """Solve the QP of the module doc for ``profile`` (see there)."""
    import osqp

    spec = result.spec
    arm = spec.arm
    n = arm.n
    T = spec.outer.period
    m = float(arm.masses[-1]) if tip_mass is None else tip_mass
    N = int(round((profile.duration + tail) / T))
    t = np.arange(N + 1) * T
    D = profile.distance
    Phi, Gam = _sampled(arm, m, T)
    sub = [_sampled(arm, m, T * f) for f in SUB]
    G, F = sampled_response(Phi, Gam, n, N, tuple(sub))
    t_fine = (np.arange(N)[:, None] + np.array([*SUB, 1.0])[None, :]).ravel() * T
    r = profile.derivatives(t_fine)[0]
    x_final = np.concatenate([np.full(n, D), np.zeros(n)])
    # the analytic filter sampled (at the nominal mass split (21) with this m)
    ff = result.feedforward
    ta = np.arange(N) * T
    ua = filter_profile(ff.g_hat_prime.num, ff.g_hat_prime.den, profile, ta) + m * filter_profile(
        ff.g_hat_second.num, ff.g_hat_second.den, profile, ta
    )
    Dm = sparse.eye(N, format="csc") - sparse.eye(N, k=-1, format="csc")
    P = 2 * (sparse.csc_matrix(G.T @ G) + effort_weight * (Dm.T @ Dm))
    q = -2 * G.T @ r
    A = sparse.vstack([sparse.eye(N), Dm, sparse.csc_matrix(F), sparse.csc_matrix(np.eye(N)[-1:])], format="csc")
    big = motor_max
    rate = rate_max * T
    lo = np.concatenate([np.full(N, -big), np.full(N, -rate), x_final, [D]])
    hi = np.concatenate([np.full(N, big), np.full(N, rate), x_final, [D]])
    lo[N] = hi[N] = 0.0  # the first rate row is u_0 − 0: start from rest at 0 ...
    lo[N], hi[N] = -rate, rate  # ... within the rate limit
    prob = osqp.OSQP()
    prob.setup(
        P=sparse.triu(P, format="csc"),
        q=q,
        A=A,
        l=lo,
        u=hi,
        verbose=False,
        eps_abs=1e-9,
        eps_rel=1e-9,
        max_iter=200000,
        polishing=True,
        warm_starting=True,
    )
    x0 = warm if warm is not None and len(warm) == N else np.clip(ua, -big, big)
    prob.warm_start(x=x0)
    sol = prob.solve(raise_error=False)
    status = sol.info.status
    if status == "interrupted":  # OSQP catches Ctrl-C itself during the solve: it is an interrupt, not a failure
        raise KeyboardInterrupt
    if status not in ("solved", "solved inaccurate") or sol.x is None or not np.all(np.isfinite(sol.x)):
        if "infeasible" in status:
            raise DesignError(
                f"no motor command within |θ_m| ≤ {big:g} rad and {rate_max:g} rad/s brings the arm to rest at {D:g} rad in {N * T:.3g} s",
                file=file,
                key="feedforward.rate_max",
                expected="looser bounds or a longer move",
            )
        raise SolverError(
            f"OSQP did not solve the feedforward QP ({status}); no optimum is reported", file=file, key="feedforward.method"
        )
    if status != "solved":
        raise SolverError(f"OSQP stopped at '{status}'; no optimum is reported", file=file, key="feedforward.method")
    u = sol.x
    tip = G @ u
    tip_a = G @ ua
    w_pts = T / (len(SUB) + 1)
    du = np.diff(np.concatenate([[0.0], u]))
    dua = np.diff(np.concatenate([[0.0], ua]))
    tol = 1e-6
    binding = bool(np.any(np.abs(u) >= big * (1 - tol)) or np.any(np.abs(du) >= rate * (1 - tol)))
    return QPFeedforward(
        t=t,
        u=u,
        tip=tip,
        u_analytic=ua,
        tip_analytic=tip_a,
        reference=r,
        cost=float(np.sum((tip - r) ** 2) * w_pts),
        cost_analytic=float(np.sum((tip_a - r) ** 2) * w_pts),
        peak_motor=float(np.max(np.abs(u))),
        peak_rate=float(np.max(np.abs(du)) / T),
        peak_motor_analytic=float(np.max(np.abs(ua))),
        peak_rate_analytic=float(np.max(np.abs(dua)) / T),
        analytic_violates=bool(np.max(np.abs(ua)) > big or np.max(np.abs(dua)) > rate),
        binding=binding,
        status=status,
        iterations=int(sol.info.iter),
    )
