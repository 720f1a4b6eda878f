"""The inner motor-position loop (Sec. 6.1.1): the optimisation of A(z), B(z), the floor, and the
optimum's disk cache (the analysis is :mod:`workbench.synthesis.inner`).

Optimisation ("an optimization program ... minimised the settling time ... the
saturation limit of the current amplifier was taken into account"): choose
a0, a1, b0 (b1 = 1 − b0, so B(1) = 1) to minimise the settling time of the
response to a step of ``[inner] step`` rad with overshoot ≤ ``max_overshoot``
and |i| ≤ ``current_limit`` (so the loop stays linear). The cost is not smooth,
so the solve is:

1. a deterministic global grid over a box of controllers, all simulated in one
   batch; the feasible ones rank the starts;
2. bisection on the settling instant t*: "is there a controller inside the band
   from t* on?" is a smooth feasibility problem (maximise the least slack of
   the band, overshoot and current inequalities; scipy SLSQP, Jacobians by
   finite differences of the same batched simulation), tried from the best
   grid starts; every point it returns is re-simulated and kept only if it
   really meets the specification.

Termination: the bisection bracket is one fine-grid step (period/substeps)
wide, or 40 bisection steps. The reported controller is the best verified one;
the floor (below) is a lower bound no controller can beat.

The floor: the fastest settling any current sequence within ±limit and the same
delay can reach without overshoot, a linear program over the input sequence
(scipy HiGHS), bisecting on the settling instant, with the motor at rest at the
end of the horizon.
"""

from __future__ import annotations

import numpy as np

from workbench.errors import DesignError, SolverError
from workbench.metrics import overshoot, settling_time
from workbench.plants.motor import motor_matrices, zoh
from workbench.sim.motor_loop import LIMIT_TOL
from workbench.spec.schema import DesignSpec, InnerSpec, MotorSpec
from workbench.synthesis.inner import (
    HORIZON,
    PAPER_A,
    SUBSTEPS,
    InnerDesign,
    InnerMetrics,
    analyse_inner,
    closed_loop_poles,
    step_responses,
)

__all__ = ["optimise_inner", "inner_loop_design", "settling_floor"]


def _params_to_AB(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(a0, a1, b0) → A = (a0, a1), B = (b0, 1 − b0): B(1) = 1 by construction."""
    P = np.atleast_2d(P)
    return P[:, :2], np.stack([P[:, 2], 1.0 - P[:, 2]], axis=1)


def _batch_figures(P, spec: InnerSpec, motor: MotorSpec):
    A, B = _params_to_AB(P)
    r = step_responses(A, B, spec, motor, compiled=True)
    ts = settling_time(r.t, r.theta, np.full(len(A), spec.step), band=spec.settle_band)
    os_ = overshoot(r.theta, np.full(len(A), spec.step))
    pk = np.max(np.abs(r.command), axis=1)  # what the loop asks for: within the limit, it stays linear
    rad = np.max(np.abs(closed_loop_poles(A, B, motor, spec.period, spec.delay)), axis=1)
    return ts, os_, pk, rad, r


#: Margin the feasibility solves keep inside each inequality, so that the verified
#: point is strictly inside the specification rather than on its edge.
MARGIN = 1e-6


def _feasible(os_, pk, rad, spec: InnerSpec, motor: MotorSpec):
    """The one test of the specification (overshoot, current limit, stability)."""
    return (os_ <= spec.max_overshoot + OVERSHOOT_TOL) & (pk <= motor.current_limit * (1 + LIMIT_TOL)) & (rad < 1.0)


#: Overshoot below this fraction counts as none (round-off of an exact response).
OVERSHOOT_TOL = 1e-9


def _slacks(P, j_star: int, spec: InnerSpec, motor: MotorSpec) -> np.ndarray:
    """Inequality slacks (≥ 0 when met), scaled to the step, for a batch of controllers."""
    A, B = _params_to_AB(P)
    r = step_responses(A, B, spec, motor, compiled=True)
    y = r.theta / spec.step
    band = spec.settle_band
    g_hi = (1 + band) - y[:, j_star:] - MARGIN
    g_lo = y[:, j_star:] - (1 - band) - MARGIN
    g_os = (1 + spec.max_overshoot) - y - MARGIN
    g_i = 1.0 - np.abs(r.command) / motor.current_limit - MARGIN
    g = np.concatenate([g_hi, g_lo, g_os, g_i], axis=1)
    return np.where(np.isfinite(g), g, -1e3)


def _feasibility_solve(p0: np.ndarray, j_star: int, spec: InnerSpec, motor: MotorSpec) -> np.ndarray:
    """Maximise the least slack s over (p, s) from p0 (SLSQP); return the p reached (the caller
    re-simulates it and keeps it only if it meets the specification)."""
    scale = np.maximum(np.abs(p0), 1.0)
    cache: dict[bytes, np.ndarray] = {}

    def values_and_jac(z):
        key = z.tobytes()
        if key not in cache:
            p = z[:3] * scale
            eps = 1e-6 * scale
            P = np.vstack([p, p + np.diag(eps)])
            G = _slacks(P, j_star, spec, motor)
            g0 = G[0]
            jac = ((G[1:] - g0) / (eps / scale)[:, None]).T
            cache.clear()
            cache[key] = (g0, jac)
        return cache[key]

    def cons(z):
        g0, _ = values_and_jac(z)
        return g0 - z[3]

    def cons_jac(z):
        _, jac = values_and_jac(z)
        return np.hstack([jac, -np.ones((jac.shape[0], 1))])

    g_init, _ = values_and_jac(np.r_[p0 / scale, 0.0])
    z0 = np.r_[p0 / scale, float(np.min(g_init))]
    from scipy import optimize  # here: a design that does not optimise does not pay its import (0.7 s)

    res = optimize.minimize(
        lambda z: -z[3],
        z0,
        jac=lambda z: np.r_[0.0, 0.0, 0.0, -1.0],
        constraints=[{"type": "ineq", "fun": cons, "jac": cons_jac}],
        method="SLSQP",
        options={"maxiter": 60, "ftol": 1e-10},
    )
    p = res.x[:3] * scale
    return p


def settling_floor(spec: InnerSpec, motor: MotorSpec) -> float:
    """Fastest settling of any current sequence within ±limit, same delay, no overshoot.

    A linear program in the held currents u(k) (HiGHS), bisecting on the settling
    instant of the fine grid; the motor must be at rest at the end of the horizon
    so that it stays in the band afterwards. Returns the settling time in s.

    Raises
    ------
    DesignError
        When no current sequence within the limit settles inside the horizon.
    """
    T, m, d = spec.period, SUBSTEPS, spec.delay
    n = int(round(HORIZON / T))
    Ac, Bc = motor_matrices(motor.inertia, motor.viscous, motor.torque_constant)
    Phi, Gam = zoh(Ac, Bc, T / m)
    # response on the fine grid to a unit current held over sample 0 (time invariance
    # gives the others by shifting), for k = d..n-1
    pulse = np.zeros((n * m + 1, 2))
    x = np.zeros(2)
    for j in range(n * m):
        x = Phi @ x + Gam[:, 0] * (1.0 if j < m else 0.0)
        pulse[j + 1] = x
    G = np.zeros((n * m + 1, n - d))
    w_end = np.zeros(n - d)
    for c, k in enumerate(range(d, n)):
        G[k * m :, c] = pulse[: n * m + 1 - k * m, 0]
        w_end[c] = pulse[n * m - k * m, 1]
    nu = G.shape[1]
    r, band, lim = spec.step, spec.settle_band, motor.current_limit

    def feasible(j_star: int) -> bool:
        rows, rhs = [G], [np.full(G.shape[0], r * (1 + spec.max_overshoot))]  # no overshoot
        rows.append(-G[j_star:])
        rhs.append(np.full(G.shape[0] - j_star, -(r * (1 - band))))  # inside the band from j*
        rows.append(G[j_star:])
        rhs.append(np.full(G.shape[0] - j_star, r * (1 + band)))
        from scipy import optimize

        res = optimize.linprog(
            np.zeros(nu),
            A_ub=np.vstack(rows),
            b_ub=np.concatenate(rhs),
            A_eq=w_end[None, :],
            b_eq=[0.0],
            bounds=[(-lim, lim)] * nu,
            method="highs",
        )
        return res.status == 0

    hi = G.shape[0] - 1
    if not feasible(hi):
        raise DesignError(
            f"no current sequence within ±{lim:g} A settles a {r:g} rad step within {HORIZON:g} s",
            key="motor.current_limit",
            expected="a larger current limit or a smaller inner.step",
        )
    lo = 0
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if feasible(mid):
            hi = mid
        else:
            lo = mid
    return float(hi * T / m)


def optimise_inner(
    spec: InnerSpec, motor: MotorSpec, paper: InnerMetrics, progress=None, floor: float | None = None
) -> tuple[InnerMetrics, dict]:
    """Minimise the settling time (see module doc). Returns the verified optimum and solver facts.

    ``floor``: :func:`settling_floor` of the same specification, when the caller has it (the
    bisection starts there); computed otherwise."""
    lim, r = motor.current_limit, spec.step
    if motor.current_limit <= motor.coulomb / motor.torque_constant:
        raise DesignError(
            f"{lim:g} A cannot overcome the Coulomb friction ({motor.coulomb / motor.torque_constant:.4g} A)",
            key="motor.current_limit",
            expected="a limit above CF/K",
        )
    a0_max = lim / r  # the first current is a0·r: beyond this the limit is hit at once
    grid = np.array(
        [
            [a0, a1f * a0, b0]
            for a0 in np.linspace(a0_max / 12, a0_max, 12)
            for a1f in np.linspace(-0.9, 0.5, 12)
            for b0 in np.linspace(1.0, 14.0, 14)
        ]
    )
    grid = np.vstack([grid, [paper.A[0], paper.A[1], paper.B[0]]])
    if progress:
        progress("inner loop: global grid", 0.0)
    ts, os_, pk, rad, _ = _batch_figures(grid, spec, motor)
    ok = _feasible(os_, pk, rad, spec, motor) & np.isfinite(ts)
    if not np.any(ok):
        raise DesignError(
            f"no controller on the search grid meets overshoot ≤ {spec.max_overshoot:g} and |i| ≤ {lim:g} A",
            key="inner.max_overshoot",
            expected="a looser specification",
        )
    order = np.argsort(np.where(ok, ts, np.inf))
    starts = grid[order[:8]]
    best_p, best_t = grid[order[0]], float(ts[order[0]])
    h = spec.period / SUBSTEPS
    t_grid = np.arange(int(round(HORIZON / spec.period)) * SUBSTEPS + 1) * h
    hi = int(np.searchsorted(t_grid, best_t))
    floor = settling_floor(spec, motor) if floor is None else floor
    lo = max(int(np.floor(floor / h)) - 1, 0)
    steps = 0
    tried = 0
    while hi - lo > 1 and steps < 40:
        steps += 1
        mid = (lo + hi) // 2
        found = None
        for p0 in [best_p, *starts]:
            tried += 1
            p = _feasibility_solve(np.array(p0, dtype=float), mid, spec, motor)
            t1, o1, k1, r1, _ = _batch_figures(p[None, :], spec, motor)
            if _feasible(o1, k1, r1, spec, motor)[0] and np.isfinite(t1[0]) and t1[0] <= t_grid[mid] + 1e-12:
                found = (p, float(t1[0]))
                break
        if found is not None:
            hi = mid
            if found[1] < best_t:
                best_p, best_t = found
        else:
            lo = mid
        if progress:
            progress("inner loop: bisection on the settling time", min(1.0, steps / 12))
    if hi - lo > 1:
        raise SolverError(
            f"the inner-loop optimisation did not close its bracket in {steps} bisection steps; no optimum is reported",
            key="inner.optimise",
        )
    A, B = _params_to_AB(best_p)
    best = analyse_inner(A[0], B[0], spec, motor)
    if best.current_limit_hit or not _feasible(
        np.array(best.overshoot), np.array(best.peak_current), np.array(best.max_pole_radius), spec, motor
    ):
        raise SolverError(
            "the optimiser's best point does not meet the specification; no optimum is reported", key="inner.optimise"
        )
    facts = {
        "method": "batched grid (2016 controllers) + bisection on the settling instant with SLSQP feasibility solves",
        "bisection_steps": steps,
        "feasibility_solves": tried,
        "resolution": h,
        "bracket": [lo * h, hi * h],
        "converged": True,
    }
    return best, facts


def inner_loop_design(spec: DesignSpec, *, optimise: bool, progress=None) -> InnerDesign:
    """Analyse the file's A(z), B(z); optimise and compute the floor when asked."""
    ins, mot = spec.inner, spec.motor
    paper = analyse_inner(ins.A, ins.B, ins, mot)
    opt = floor = facts = ratio = None
    if optimise:
        hit = _cached(ins, mot)
        if hit is not None:
            floor, opt, facts, ratio = hit
            return InnerDesign(
                spec=ins, motor=mot, paper=paper, optimised=opt, floor_settling_time=floor, solver=facts,
                at_paper_ratio=ratio, reused=True,
            )  # fmt: skip
        try:
            floor = settling_floor(ins, mot)  # solved once: the bisection's lower end, and reported
            opt, facts = optimise_inner(ins, mot, paper, progress, floor=floor)
            # the same problem with the current the printed A(z) asks on the design step (a0 = 17.442 A/rad,
            # Sec. 6.1.1): the paper's own current-to-step ratio, beside the file's limit
            per_rad = float(PAPER_A[0])
            limit = per_rad * ins.step
            if abs(limit - mot.current_limit) > 1e-12 * mot.current_limit:
                from dataclasses import replace

                m2 = replace(mot, current_limit=limit)
                ratio = {"current_per_rad": per_rad, "current_limit": limit, "optimised": None, "floor": None, "why": None}
                try:  # a comparison only: at this limit there may be no controller (another motor than the paper's)
                    ratio["floor"] = settling_floor(ins, m2)
                    ratio["optimised"], _ = optimise_inner(
                        ins, m2, analyse_inner(ins.A, ins.B, ins, m2), None, floor=ratio["floor"]
                    )
                except (DesignError, SolverError) as exc:
                    ratio["why"] = str(exc)
        except (DesignError, SolverError) as exc:
            raise exc.with_file(spec.path) from None
        _store(ins, mot, (floor, opt, facts, ratio))
    return InnerDesign(
        spec=ins, motor=mot, paper=paper, optimised=opt, floor_settling_time=floor, solver=facts, at_paper_ratio=ratio
    )


# ---- the optimisation's disk cache ---------------------------------------------------------

#: The files whose code computes the optimum: a change to any of them is a new cache key.
_OPTIMUM_SOURCES = (
    "synthesis/inner.py",
    "synthesis/inner_optimise.py",
    "control/inner.py",
    "control/laws.py",
    "plants/motor.py",
    "metrics.py",
)


def _cache_key(ins, mot) -> str:
    """SHA-256 of everything the optimum depends on: every value of ``[inner]`` (but ``use``) and
    ``[motor]``, the package's version, casadi's, and the code that computes it."""
    import dataclasses
    import hashlib
    from pathlib import Path

    import casadi

    import workbench

    h = hashlib.sha256()
    for spec in (ins, mot):
        for f in dataclasses.fields(spec):
            if f.name != "use":
                h.update(f"{f.name}={getattr(spec, f.name)!r};".encode())
    h.update(f"workbench {workbench.__version__}, casadi {casadi.__version__};".encode())
    root = Path(__file__).resolve().parent.parent
    for rel in _OPTIMUM_SOURCES:
        h.update((root / rel).read_bytes())
    return h.hexdigest()[:32]


def _cache_file(ins, mot):
    from workbench.cache import folder, results_cached

    base = folder("inner") if results_cached() else None
    return None if base is None else base / f"optimum-{_cache_key(ins, mot)}.pickle"


def _cached(ins, mot):
    """The optimisation's results (floor, optimum, solver facts, the paper's ratio) of these inputs, if a
    run on this machine stored them; None otherwise (or if the file cannot be read: then it is recomputed)."""
    from workbench.cache import load

    hit = load(_cache_file(ins, mot), tuple)
    return hit if hit is not None and len(hit) == 4 else None


def _store(ins, mot, results) -> None:
    """Store the results atomically (:func:`workbench.cache.store`); a cache that cannot be written is no cache."""
    from workbench.cache import store

    store(_cache_file(ins, mot), results)
