"""Constraint-aware feedforward: a finite-horizon QP at the outer period (OSQP).

The analytic optimum (11)/(12) ignores the motor's limits. Here the motor-angle
sequence u_0..u_{N−1} (held by a zero-order hold at the outer period T, the
inner loop taken as 1 as in Sec. 4) minimises

    Σ_j (θ_n(t_j) − P_p(t_j))²·(T/4) + w·Σ_k (u_k − u_{k−1})²   (t_j every T/4)

subject to the sampled beam (14), |u_k| ≤ ``motor_max``, |u_k − u_{k−1}| ≤
``rate_max``·T (what the inner loop can follow), and rest at the end
(x_N = (D·1, 0), u_{N−1} = D). Condensed: θ_n = G·u with G the sampled impulse
response, so the QP has N variables. OSQP solves it, warm-started from the
analytic filter sampled; the answer is the exact optimum from OSQP's active set
(:mod:`workbench.control.qp_solver`), and re-posed at a payload estimate it is
solved exactly from the nominal optimum's active set (:func:`retuned_qp`, what the
exported C runs). The analytic filter, sampled and run through the same sampled beam,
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

from workbench.control.profiles import Profile, filter_profile
from workbench.control.qp_solver import SUBSTEPS
from workbench.control.retune import state_matrices
from workbench.errors import DesignError, SolverError
from workbench.plants.motor import zoh

__all__ = [
    "QPFeedforward",
    "QPProblem",
    "qp_feedforward",
    "qp_problem",
    "qp_horizon",
    "reference_samples",
    "exact_optimum",
    "retuned_qp",
    "sampled_response",
    "unconstrained_solution",
    "SUB",
]

#: Fractions of the period at which the tip is also tracked, besides its end
#: (qp_solver.SUBSTEPS, which the engine's and the C's kernels use).
SUB = SUBSTEPS[:-1]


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
    active: tuple[int, ...] = ()  # the exact optimum's active inequalities (qp_solver's ids)
    exact_steps: int = 0
    osqp_distance: float = 0.0  # max |u_OSQP − u_exact|
    tail: float = 0.3
    distance: float = 0.0  # the move, rad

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
            "active_constraints": len(self.active),
            "exact_steps": self.exact_steps,
            "osqp_distance": self.osqp_distance,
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


@dataclass(frozen=True, eq=False)
class QPProblem:
    """The condensed QP of the module doc at one tip mass: min ½uᵀPu + qᵀu, E·u = e,
    lo ≤ [I; Δ]·u ≤ hi (box rows first, then the rate rows; Δ's first row is u_0 − 0)."""

    P: np.ndarray
    q: np.ndarray
    E: np.ndarray
    e: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    G: np.ndarray
    r: np.ndarray
    N: int
    T: float
    distance: float
    tip_mass: float
    motor_max: float  # |u_k| ≤ motor_max
    rate: float  # |u_k − u_{k−1}| ≤ rate (rate_max·T)


def qp_horizon(profile: Profile, T: float, tail: float = 0.3) -> int:
    """N: the QP's commands, one per outer period over the move and its tail."""
    return int(round((profile.duration + tail) / T))


def reference_samples(profile: Profile, T: float, N: int) -> np.ndarray:
    """P_p at the QP's tracking instants, (k + f)·T for f in SUB and 1, k < N, in G's row order."""
    t_fine = (np.arange(N)[:, None] + np.array([*SUB, 1.0])[None, :]).ravel() * T
    return profile.derivatives(t_fine)[0]


def qp_problem(arm, profile: Profile, T: float, tip_mass: float, *, motor_max: float, rate_max: float,
               effort_weight: float, tail: float = 0.3) -> QPProblem:  # fmt: skip
    """The QP of the module doc for ``profile`` with the tip mass ``tip_mass``."""
    n = arm.n
    N = qp_horizon(profile, T, tail)
    D = profile.distance
    Phi, Gam = _sampled(arm, tip_mass, T)
    sub = [_sampled(arm, tip_mass, T * f) for f in SUB]
    G, F = sampled_response(Phi, Gam, n, N, tuple(sub))
    r = reference_samples(profile, T, N)
    Dm = np.eye(N) - np.eye(N, k=-1)
    P = 2 * (G.T @ G + effort_weight * (Dm.T @ Dm))
    q = -2 * G.T @ r
    E = np.vstack([F, np.eye(N)[-1:]])
    e = np.concatenate([np.full(n, D), np.zeros(n), [D]])
    rate = rate_max * T
    lo = np.concatenate([np.full(N, -motor_max), np.full(N, -rate)])
    return QPProblem(P=P, q=q, E=E, e=e, lo=lo, hi=-lo, G=G, r=r, N=N, T=T, distance=D, tip_mass=tip_mass,
                     motor_max=motor_max, rate=rate)  # fmt: skip


def exact_optimum(prob: QPProblem, start=(), file: str | None = None):
    """The exact optimum of ``prob`` (:func:`workbench.control.qp_solver.dual_active_set`)
    from the active set ``start``; a problem with no feasible point is a SolverError."""
    from workbench.control.qp_solver import dual_active_set

    x = dual_active_set(prob.P, prob.q, prob.E, prob.e, prob.motor_max, prob.rate, start)
    if x is None:
        raise SolverError(
            f"the exact QP solve found no optimum at tip mass {prob.tip_mass:g}", file=file, key="feedforward.method"
        )
    return x


def retuned_qp(result, nominal: QPFeedforward, tip_mass: float, file: str | None = None) -> np.ndarray:
    """The phase-3 commands at the estimated tip mass: the QP re-posed there
    (:func:`workbench.control.qp_solver.qp_build`) and solved exactly from the nominal optimum's
    active set — the exported C's computation at its tuning tick, loop for loop."""
    from workbench.control.qp_solver import dual_active_set, qp_build

    spec = result.spec
    f, arm, T = spec.feedforward, spec.arm, spec.outer.period
    N = len(nominal.u)
    P, q, E, e = qp_build(T, np.asarray(arm.masses, dtype=float), np.asarray(arm.stiffness, dtype=float),
                          np.asarray(arm.input, dtype=float), float(tip_mass), float(nominal.distance),
                          float(f.effort_weight), np.ascontiguousarray(nominal.reference, dtype=float), N)  # fmt: skip
    x = dual_active_set(P, q, E, e, f.motor_max, f.rate_max * T, nominal.active)
    if x is None:
        raise SolverError(
            f"the exact re-solve of the QP feedforward at the estimate {tip_mass:g} found no optimum "
            "(the exported C keeps the nominal commands then)",
            file=file,
            key="feedforward.method",
        )
    return x.u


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
    """Solve the QP of the module doc for ``profile`` (see there): OSQP, then the exact optimum
    from OSQP's active set (:mod:`workbench.control.qp_solver`)."""
    import osqp
    from scipy import sparse

    spec = result.spec
    arm = spec.arm
    T = spec.outer.period
    m = float(arm.masses[-1]) if tip_mass is None else tip_mass
    prob = qp_problem(arm, profile, T, m, motor_max=motor_max, rate_max=rate_max, effort_weight=effort_weight, tail=tail)
    N, D, G, r = prob.N, prob.distance, prob.G, prob.r
    t = np.arange(N + 1) * T
    # the analytic filter sampled (at the nominal mass split (21) with this m)
    ff = result.feedforward
    ta = np.arange(N) * T
    ua = filter_profile(ff.g_hat_prime.num, ff.g_hat_prime.den, profile, ta) + m * filter_profile(
        ff.g_hat_second.num, ff.g_hat_second.den, profile, ta
    )
    Dm = sparse.eye(N, format="csc") - sparse.eye(N, k=-1, format="csc")
    A = sparse.vstack([sparse.eye(N), Dm, sparse.csc_matrix(prob.E)], format="csc")
    big = motor_max
    rate = rate_max * T
    lo = np.concatenate([prob.lo, prob.e])
    hi = np.concatenate([prob.hi, prob.e])
    osqp_solver = osqp.OSQP()
    osqp_solver.setup(
        P=sparse.triu(sparse.csc_matrix(prob.P), format="csc"),
        q=prob.q,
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
    osqp_solver.warm_start(x=x0)
    sol = osqp_solver.solve(raise_error=False)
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
    y = sol.y[: 2 * N] if sol.y is not None else np.zeros(2 * N)
    scale = max(float(np.max(np.abs(y))), 1e-300)
    guess = [i for i in range(2 * N) if y[i] < -1e-8 * scale] + [2 * N + i for i in range(2 * N) if y[i] > 1e-8 * scale]
    exact = exact_optimum(prob, guess, file=file)
    u = exact.u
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
        active=exact.active,
        exact_steps=exact.steps,
        osqp_distance=float(np.max(np.abs(sol.x - u))),
        tail=tail,
        distance=D,
    )
