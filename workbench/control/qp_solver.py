"""The feedforward QP posed at a tip mass and solved exactly: Goldfarb–Idnani's dual active set.

The QP of :mod:`workbench.control.qp_feedforward`,

    min ½·uᵀP·u + qᵀu   subject to   E·u = e,   |u_k| ≤ motor_max,   |u_k − u_{k−1}| ≤ rate,

has N = 100–200 variables and an ill-conditioned P (its smallest eigenvalue comes from the
effort weight alone). OSQP's answer matches the optimal cost to its tolerance, but at an
effort weight of 1e-6 it lay 5.8e-4 rad from the optimal u (the cost cannot tell in those
flat directions; docs/explanation/decisions.md, "The QP feedforward"). This module computes the exact optimum: the
point where the KKT conditions hold on an active set, found by the dual method of Goldfarb
and Idnani (Math. Programming 27, 1983) — the method of embedded QP solvers: no feasible
start needed, one violated constraint added at a time, the multipliers of the active ones
kept ≥ 0, the cost rising at every step (so it ends).

Warm start: from a guessed active set (OSQP's at design time; the nominal optimum's when the
payload estimate re-poses the QP), the constraints of negative multiplier dropped first.
After each full step x and the multipliers are recomputed from the working set (the
equality-constrained minimum on it, by the Schur complement of P); the final solve, on the
sorted working set, is refined three times with residuals in double-double arithmetic, so
it is the KKT solution to working precision.

One implementation, two languages: these kernels are the exported C's
(``workbench/export/c/arm/wb.c``, its QP section) line for line — the same loops in the same order, plain IEEE
double (no fused multiply-add, no reassociation) — so on the same data the engine's phase-3
commands and the C's are the same numbers; across CPUs their data (the estimate) carry other
last bits of numpy's sums, and they agree to the QP's conditioning, 1e-11 rad (tests/test_export.py). :func:`qp_build` poses the QP
at a tip mass as the C does (the ZOH of (14) by a Taylor series with scaling and squaring;
:func:`~workbench.control.qp_feedforward.qp_problem`, with scipy, agrees to rounding).

Inequality j (0 ≤ j < 4N) is one side of row i = j mod 2N of [I; Δ]: the lower bound for
j < 2N, the upper for j ≥ 2N; Δ's first row is u_0 − 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

__all__ = ["ExactQP", "dual_active_set", "qp_build", "TOL", "DEPENDENT", "REFINE", "MAX_STEPS_PER_VARIABLE", "SUBSTEPS"]

#: A constraint is violated when it is below its bound by more than this (rad).
TOL = 1e-10
#: n_p lies in the span of the working rows when zᵀn_p ≤ this × n_pᵀP⁻¹n_p.
DEPENDENT = 1e-12
#: Rounds of iterative refinement of the final KKT solve.
REFINE = 3
#: Steps allowed per variable before the solve is given up.
MAX_STEPS_PER_VARIABLE = 10
#: The tracking instants within a period, in periods: the QP tracks the tip at each (so that
#: it cannot buy exact samples with wild motion between them); the last is the period's end.
SUBSTEPS = (0.25, 0.5, 0.75, 1.0)


@dataclass(frozen=True, eq=False)
class ExactQP:
    """The exact optimum: ``u``, its active inequalities (ids as in the module doc), their
    multipliers, the steps taken."""

    u: np.ndarray
    active: tuple[int, ...]
    multipliers: np.ndarray
    steps: int


# ---- double-double arithmetic (Dekker, Knuth): the refinement's residuals -------------------
@njit(cache=True)
def _two_sum(a, b):
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


@njit(cache=True)
def _split(a):
    c = 134217729.0 * a
    hi = c - (c - a)
    return hi, a - hi


@njit(cache=True)
def _two_prod(a, b):
    p = a * b
    ah, al = _split(a)
    bh, bl = _split(b)
    return p, ((ah * bh - p) + ah * bl + al * bh) + al * bl


@njit(cache=True)
def _dd_add(h, lo, a):
    s, e = _two_sum(h, a)
    e = e + lo
    t = s + e
    return t, e - (t - s)


@njit(cache=True)
def _dd_add_prod(h, lo, a, b):
    p, pe = _two_prod(a, b)
    s, e = _two_sum(h, p)
    e = e + (lo + pe)
    t = s + e
    return t, e - (t - s)


# ---- linear algebra, as in the C ------------------------------------------------------------
@njit(cache=True)
def _expm(d, A):
    """exp(A), d × d: scaling and squaring with the Taylor series (|A|₁ ≤ ½ after scaling)."""
    nrm = 0.0
    for j in range(d):
        c = 0.0
        for i in range(d):
            c += abs(A[i, j])
        if c > nrm:
            nrm = c
    s = 0
    while nrm > 0.5:
        nrm *= 0.5
        s += 1
    scale = 1.0
    for _ in range(s):
        scale *= 0.5
    E = np.zeros((d, d))
    T = np.zeros((d, d))
    U = np.zeros((d, d))
    for i in range(d):
        for j in range(d):
            A[i, j] = A[i, j] * scale
    for i in range(d):
        E[i, i] = 1.0
        T[i, i] = 1.0
    for k in range(1, 41):
        tn = 0.0
        for i in range(d):
            for j in range(d):
                acc = 0.0
                for l in range(d):
                    acc += T[i, l] * A[l, j]
                U[i, j] = acc / k
        for i in range(d):
            for j in range(d):
                T[i, j] = U[i, j]
                E[i, j] += U[i, j]
                if abs(U[i, j]) > tn:
                    tn = abs(U[i, j])
        if tn < 1e-18:
            break
    for _ in range(s):
        for i in range(d):
            for j in range(d):
                acc = 0.0
                for l in range(d):
                    acc += E[i, l] * E[l, j]
                U[i, j] = acc
        for i in range(d):
            for j in range(d):
                E[i, j] = U[i, j]
    return E


@njit(cache=True)
def _cholesky(A, n):
    """L·Lᵀ = A in place (lower); False if A is not positive definite."""
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d -= A[j, k] * A[j, k]
        if not d > 0:
            return False
        d = np.sqrt(d)
        A[j, j] = d
        for i in range(j + 1, n):
            v = A[i, j]
            for k in range(j):
                v -= A[i, k] * A[j, k]
            A[i, j] = v / d
    return True


@njit(cache=True)
def _chol_solve(L, n, b, x):
    for i in range(n):
        v = b[i]
        for k in range(i):
            v -= L[i, k] * x[k]
        x[i] = v / L[i, i]
    for i in range(n - 1, -1, -1):
        v = x[i]
        for k in range(i + 1, n):
            v -= L[k, i] * x[k]
        x[i] = v / L[i, i]


@njit(cache=True)
def _advance(Phi, x, t, n2):
    """x ← Φ·x (t: scratch)."""
    for i in range(n2):
        t[i] = 0.0
        for l in range(n2):
            t[i] += Phi[i, l] * x[l]
    for i in range(n2):
        x[i] = t[i]


@njit(cache=True)
def qp_build(To, masses, stiffness, inp, m, D, w, r, qn):
    """The QP of qp_feedforward.qp_problem at tip mass ``m`` as the exported C poses it:
    (P, q, E, e). ``r``: P_p at the 4·qn tracking instants."""
    n = masses.size
    n2, d = 2 * n, 2 * n + 1
    Ph = np.zeros((4, n2, n2))
    Gm = np.zeros((4, n2))
    for f in range(4):  # (14) at m, sampled by the exact ZOH over SUBSTEPS[f] periods
        hh = SUBSTEPS[f] * To
        M = np.zeros((d, d))
        for i in range(n):
            mi = m if i == n - 1 else masses[i]
            M[i, n + i] = hh
            for j in range(n):
                M[n + i, j] = hh * (stiffness[i, j] / mi)
            M[n + i, n2] = hh * (inp[i] / mi)
        Ex = _expm(d, M)
        for i in range(n2):
            for j in range(n2):
                Ph[f, i, j] = Ex[i, j]
            Gm[f, i] = Ex[i, n2]
    h = np.zeros((4, qn))
    x = np.zeros(n2)
    t = np.zeros(n2)
    for f in range(4):  # the tip at k + SUBSTEPS[f] from u_j (sampled_response)
        for i in range(n2):
            x[i] = Gm[3, i]
        h[f, 0] = Gm[f, n - 1]
        for k in range(1, qn):
            acc = 0.0
            for l in range(n2):
                acc += Ph[f, n - 1, l] * x[l]
            h[f, k] = acc
            _advance(Ph[3], x, t, n2)
    E = np.zeros((d, qn))
    for i in range(n2):  # F: x_N from u_j is Φ^(N−1−j)·Γ
        x[i] = Gm[3, i]
    for j in range(qn - 1, -1, -1):
        for i in range(n2):
            E[i, j] = x[i]
        _advance(Ph[3], x, t, n2)
    E[n2, qn - 1] = 1.0
    e = np.zeros(d)
    for i in range(n):
        e[i] = D
    e[n2] = D
    P = np.zeros((qn, qn))
    q = np.zeros(qn)
    for i in range(qn):  # P = 2 (GᵀG + w·ΔᵀΔ), q = −2·Gᵀr
        for j in range(i, qn):
            acc = 0.0
            for f in range(4):
                for k in range(j, qn):
                    acc += h[f, k - i] * h[f, k - j]
            dd = (2.0 if i < qn - 1 else 1.0) if j == i else (-1.0 if j == i + 1 else 0.0)
            P[i, j] = 2 * (acc + w * dd)
            P[j, i] = P[i, j]
        acc = 0.0
        for f in range(4):
            for k in range(i, qn):
                acc += h[f, k - i] * r[k * 4 + f]
        q[i] = -2 * acc
    return P, q, E, e


# ---- the dual active-set method ----------------------------------------------------------------
@njit(cache=True)
def _lo(qn, motor_max, rate, i):
    return -motor_max if i < qn else -rate


@njit(cache=True)
def _dot(qn, j, v):
    i = j % (2 * qn)
    s = 1.0 if j < 2 * qn else -1.0
    if i < qn:
        return s * v[i]
    i -= qn
    return s * (v[i] - v[i - 1] if i > 0 else v[i])


@njit(cache=True)
def _dense(qn, j, v):
    i = j % (2 * qn)
    s = 1.0 if j < 2 * qn else -1.0
    v[:] = 0.0
    if i < qn:
        v[i] = s
        return
    i -= qn
    v[i] = s
    if i > 0:
        v[i - 1] = -s


@njit(cache=True)
def _row_dot(E, W, qn, a, v):
    QM = E.shape[0]
    if a < QM:
        acc = 0.0
        for i in range(qn):
            acc += E[a, i] * v[i]
        return acc
    return _dot(qn, W[a - QM], v)


@njit(cache=True)
def _row_b(e, W, qn, motor_max, rate, a):
    QM = e.size
    if a < QM:
        return e[a]
    return _lo(qn, motor_max, rate, W[a - QM] % (2 * qn))  # b_j = lo_i below, −hi_i = lo_i above


@njit(cache=True)
def _y_row(L, E, W, qn, a, Y, v):
    QM = E.shape[0]
    if a < QM:
        for i in range(qn):
            v[i] = E[a, i]
    else:
        _dense(qn, W[a - QM], v)
    _chol_solve(L, qn, v, Y[a])


@njit(cache=True)
def _factor(E, W, nW, qn, Y, S):
    k = E.shape[0] + nW
    for a in range(k):
        for b in range(a + 1):
            v = _row_dot(E, W, qn, a, Y[b])
            S[a, b] = v
            S[b, a] = v
    return _cholesky(S, k)


@njit(cache=True)
def _minimum(E, e, W, nW, qn, motor_max, rate, Y, S, x0, x, lam):
    k = E.shape[0] + nW
    if not _factor(E, W, nW, qn, Y, S):
        return False
    rhs = np.zeros(k)
    for a in range(k):
        rhs[a] = _row_b(e, W, qn, motor_max, rate, a) - _row_dot(E, W, qn, a, x0)
    _chol_solve(S, k, rhs, lam)
    for i in range(qn):
        x[i] = x0[i]
    for a in range(k):
        for i in range(qn):
            x[i] += Y[a, i] * lam[a]
    return True


@njit(cache=True)
def _drop(W, nW, lam, Y, QM, qn, a):
    for b in range(a, nW - 1):
        W[b] = W[b + 1]
        lam[QM + b] = lam[QM + b + 1]
        for i in range(qn):
            Y[QM + b, i] = Y[QM + b + 1, i]
    return nW - 1


@njit(cache=True)
def _solve(P, q, E, e, motor_max, rate, start):
    """(ok, x, W[:nW], lam, steps): the kernel of :func:`dual_active_set`, the C's qp_solve."""
    qn = q.size
    QM = E.shape[0]
    QK = qn + QM
    L = P.copy()
    Y = np.zeros((QK, qn))
    S = np.zeros((QK, QK))
    W = np.zeros(QK, dtype=np.int64)
    lam = np.zeros(QK)
    r = np.zeros(QK)
    x0 = np.zeros(qn)
    x = np.zeros(qn)
    y = np.zeros(qn)
    z = np.zeros(qn)
    v = np.zeros(qn)
    npv = np.zeros(qn)
    steps = 0
    if not _cholesky(L, qn):
        return False, x, W[:0], lam[:0], steps
    _chol_solve(L, qn, q, x0)
    for i in range(qn):
        x0[i] = -x0[i]
    for a in range(QM):
        _y_row(L, E, W, qn, a, Y, v)
    nW = 0
    for a in range(start.size):
        j = start[a]
        if np.isinf(_lo(qn, motor_max, rate, j % (2 * qn))):
            continue
        W[nW] = j
        nW += 1
        _y_row(L, E, W, qn, QM + nW - 1, Y, v)
    if not _minimum(E, e, W, nW, qn, motor_max, rate, Y, S, x0, x, lam):  # dependent here: start cold
        nW = 0
        if not _minimum(E, e, W, nW, qn, motor_max, rate, Y, S, x0, x, lam):
            return False, x, W[:0], lam[:0], steps
    while nW > 0:  # a dual-feasible start
        worst = 0
        for a in range(1, nW):
            if lam[QM + a] < lam[QM + worst]:
                worst = a
        if lam[QM + worst] >= 0:
            break
        nW = _drop(W, nW, lam, Y, QM, qn, worst)
        if not _minimum(E, e, W, nW, qn, motor_max, rate, Y, S, x0, x, lam):
            return False, x, W[:0], lam[:0], steps
    while True:
        pj = -1
        smin = np.inf
        for j in range(4 * qn):
            lo = _lo(qn, motor_max, rate, j % (2 * qn))
            if np.isinf(lo):
                continue
            inw = False
            for a in range(nW):
                if W[a] == j:
                    inw = True
                    break
            if inw:
                continue
            val = _dot(qn, j, x) - lo
            if val < smin:
                smin = val
                pj = j
        if pj < 0 or not smin < -TOL:
            break
        bp = _lo(qn, motor_max, rate, pj % (2 * qn))
        _dense(qn, pj, npv)
        while True:
            k = QM + nW
            steps += 1
            if steps > MAX_STEPS_PER_VARIABLE * qn:
                return False, x, W[:0], lam[:0], steps
            _chol_solve(L, qn, npv, y)
            rhs = np.zeros(k)
            for a in range(k):
                rhs[a] = _row_dot(E, W, qn, a, y)
            _chol_solve(S, k, rhs, r)
            for i in range(qn):
                vv = y[i]
                for a in range(k):
                    vv -= Y[a, i] * r[a]
                z[i] = vv
            t1, kb = np.inf, -1
            for a in range(nW):
                if r[QM + a] > 0:
                    ratio = (lam[QM + a] if lam[QM + a] > 0 else 0.0) / r[QM + a]
                    if ratio < t1:
                        t1, kb = ratio, a
            zn, yn = 0.0, 0.0
            for i in range(qn):
                zn += z[i] * npv[i]
                yn += npv[i] * y[i]
            t2 = np.inf
            if zn > DEPENDENT * yn:
                t2 = -(_dot(qn, pj, x) - bp) / zn
            t = t1 if t1 < t2 else t2
            if np.isinf(t):
                return False, x, W[:0], lam[:0], steps
            for a in range(k):
                lam[a] -= t * r[a]
            if not np.isinf(t2):
                for i in range(qn):
                    x[i] += t * z[i]
            if t2 <= t1:  # a full step: pj joins; x, lam from the working set
                if QM + nW >= QK:
                    return False, x, W[:0], lam[:0], steps
                W[nW] = pj
                nW += 1
                for i in range(qn):
                    Y[QM + nW - 1, i] = y[i]
                if not _minimum(E, e, W, nW, qn, motor_max, rate, Y, S, x0, x, lam):
                    return False, x, W[:0], lam[:0], steps
                break
            nW = _drop(W, nW, lam, Y, QM, qn, kb)  # a partial step: the blocking constraint leaves
            if not _factor(E, W, nW, qn, Y, S):
                return False, x, W[:0], lam[:0], steps
    for a in range(1, nW):  # the final solve on the sorted working set, refined
        val = W[a]
        b = a
        while b > 0 and W[b - 1] > val:
            W[b] = W[b - 1]
            b -= 1
        W[b] = val
    for a in range(nW):
        _y_row(L, E, W, qn, QM + a, Y, v)
    if not _minimum(E, e, W, nW, qn, motor_max, rate, Y, S, x0, x, lam):
        return False, x, W[:0], lam[:0], steps
    k = QM + nW
    r1 = np.zeros(qn)
    hi1 = np.zeros(qn)
    lo1 = np.zeros(qn)
    dl = np.zeros(k)
    for _ in range(REFINE):
        for i in range(qn):  # r1 = N_Wᵀλ − P·x − q, r2 = b − N_W·x, in double-double
            h_, l_ = -q[i], 0.0
            for b in range(qn):
                h_, l_ = _dd_add_prod(h_, l_, -P[i, b], x[b])
            for a in range(QM):
                h_, l_ = _dd_add_prod(h_, l_, E[a, i], lam[a])
            hi1[i], lo1[i] = h_, l_
        for a in range(nW):
            jj = W[a]
            ii = jj % (2 * qn)
            sl = (1.0 if jj < 2 * qn else -1.0) * lam[QM + a]
            if ii < qn:
                hi1[ii], lo1[ii] = _dd_add(hi1[ii], lo1[ii], sl)
            else:
                ii -= qn
                hi1[ii], lo1[ii] = _dd_add(hi1[ii], lo1[ii], sl)
                if ii > 0:
                    hi1[ii - 1], lo1[ii - 1] = _dd_add(hi1[ii - 1], lo1[ii - 1], -sl)
        for i in range(qn):
            r1[i] = hi1[i] + lo1[i]
        _chol_solve(L, qn, r1, y)
        rhs = np.zeros(k)
        for a in range(k):
            h_, l_ = _row_b(e, W, qn, motor_max, rate, a), 0.0
            if a < QM:
                for i in range(qn):
                    h_, l_ = _dd_add_prod(h_, l_, -E[a, i], x[i])
            else:
                h_, l_ = _dd_add(h_, l_, -_dot(qn, W[a - QM], x))
            rhs[a] = (h_ + l_) - _row_dot(E, W, qn, a, y)
        _chol_solve(S, k, rhs, dl)
        for i in range(qn):
            vv = y[i]
            for a in range(k):
                vv += Y[a, i] * dl[a]
            x[i] += vv
        for a in range(k):
            lam[a] += dl[a]
    return True, x, W[:nW].copy(), lam[QM:k].copy(), steps


def dual_active_set(P, q, E, e, motor_max: float, rate: float, start=()) -> ExactQP | None:
    """The exact minimiser of the module doc's QP (bounds ``motor_max`` on |u_k|, ``rate`` on
    |u_k − u_{k−1}|, either may be inf), warm-started from the inequalities ``start``.

    Returns
    -------
    ExactQP, or None when no optimum was found (no feasible point, or the steps ran out).
    """
    ok, x, W, lam, steps = _solve(
        np.ascontiguousarray(P, dtype=float), np.ascontiguousarray(q, dtype=float), np.ascontiguousarray(E, dtype=float),
        np.ascontiguousarray(e, dtype=float), float(motor_max), float(rate), np.asarray(start, dtype=np.int64),
    )  # fmt: skip
    if not ok:
        return None
    return ExactQP(u=x.copy(), active=tuple(int(j) for j in W), multipliers=lam, steps=int(steps))
