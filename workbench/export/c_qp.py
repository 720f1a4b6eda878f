"""The QP feedforward's re-solve at the estimate, in C: what a four-phase scenario with
``feedforward = "qp"`` runs at its tuning tick.

The same two steps as the engine (:func:`workbench.control.qp_feedforward.retuned_qp`):
the QP of :func:`~workbench.control.qp_feedforward.qp_problem` posed at the estimated tip
mass (the sampled beam (14) by the exact ZOH — a Taylor series with scaling and squaring
here, scipy's Padé in the engine: both exact to rounding —, the tip's impulse responses at
the four tracking instants of each period, P = 2(GᵀG + w·ΔᵀΔ), q = −2Gᵀr, the rest
conditions), then solved exactly by Goldfarb–Idnani's dual active-set method from the
nominal optimum's active set (:mod:`workbench.control.qp_solver`, step for step: the same
violated constraint, the same ratio test, the state recomputed from the working set after
each full step), and the final KKT solve refined with double-double residuals: the same
loops in the same order as the engine's kernels: on the same data, the same bits; the data (the
estimate, the model at it) carry the last bits of sums that move with the CPU, so the commands
agree with the engine's to the QP's conditioning (tests/test_export.py). Always in double (a
float library's QP too: its KKT system has a condition number near 1e5).

Fixed-size workspace in the state (no malloc): P, its Cholesky factor, P⁻¹ times each
working row, the Schur complement: about 4·QN² doubles (QN the longest horizon).
"""

from __future__ import annotations

import numpy as np

from workbench.control.qp_solver import DEPENDENT, MAX_STEPS_PER_VARIABLE, REFINE, SUBSTEPS, TOL

__all__ = ["QP_HEADER", "qp_source", "c_real"]


def c_real(x: float) -> str:
    """A C constant for ``x`` (INFINITY for an unbounded bound)."""
    x = float(x)
    if np.isinf(x):
        return "INFINITY" if x > 0 else "-INFINITY"
    return repr(x)


#: The workspace type (in the header when a scenario exports the QP).
QP_HEADER = """
/* The QP feedforward's workspace (see {prefix}.c, "The QP feedforward"): in double whatever the
   library's precision. */
#define {PREFIX}_QP_M (2 * {PREFIX}_N + 1)   /* equality rows: x_N = (D 1, 0) and u_(N-1) = D */
#define {PREFIX}_QP_K ({PREFIX}_QP_N + {PREFIX}_QP_M)  /* working rows at most */
typedef struct {{
    double P[{PREFIX}_QP_N * {PREFIX}_QP_N], L[{PREFIX}_QP_N * {PREFIX}_QP_N];  /* Hessian, its Cholesky factor */
    double E[{PREFIX}_QP_M * {PREFIX}_QP_N], e[{PREFIX}_QP_M], q[{PREFIX}_QP_N];
    double x0[{PREFIX}_QP_N], x[{PREFIX}_QP_N], y[{PREFIX}_QP_N], z[{PREFIX}_QP_N], h[4 * {PREFIX}_QP_N];
    double Y[{PREFIX}_QP_K * {PREFIX}_QP_N];   /* P^-1 n_a for each working row a */
    double S[{PREFIX}_QP_K * {PREFIX}_QP_K];   /* the Schur complement N_W P^-1 N_W', factored */
    double lam[{PREFIX}_QP_K], r[{PREFIX}_QP_K];
    int W[{PREFIX}_QP_K], nW, n;               /* the working inequalities; the horizon */
}} {prefix}_qp_work;
"""

_C = r"""
/* ---- The QP feedforward re-posed at the estimate and solved exactly (workbench's
   qp_feedforward.qp_problem and qp_solver.dual_active_set, step for step). ---- */
#define QN PREFIX_QP_N
#define QM PREFIX_QP_M
#define QK PREFIX_QP_K
#define QD (2 * N + 1)
#define QP_TOL @TOL@
#define QP_DEPENDENT @DEPENDENT@
#define QP_REFINE @REFINE@
#define QP_STEPS @STEPS@
static const double qp_sub[4] = {@SUB@};

/* double-double arithmetic (Dekker, Knuth) for the refinement's residuals: no long double, the
   engine's kernels' operations (compile without contraction: -std=c99 or -ffp-contract=off) */
static void dd_two_sum(double a, double b, double *s, double *e) {
    double bb;
    *s = a + b;
    bb = *s - a;
    *e = (a - (*s - bb)) + (b - bb);
}
static void dd_split(double a, double *hi, double *lo) {
    double c = 134217729.0 * a;
    *hi = c - (c - a);
    *lo = a - *hi;
}
static void dd_add(double *h, double *l, double a) {
    double s, e, t;
    dd_two_sum(*h, a, &s, &e);
    e = e + *l;
    t = s + e;
    *l = e - (t - s);
    *h = t;
}
static void dd_add_prod(double *h, double *l, double a, double b) {
    double p = a * b, ah, al, bh, bl, pe, s, e, t;
    dd_split(a, &ah, &al);
    dd_split(b, &bh, &bl);
    pe = ((ah * bh - p) + ah * bl + al * bh) + al * bl;
    dd_two_sum(*h, p, &s, &e);
    e = e + (*l + pe);
    t = s + e;
    *l = e - (t - s);
    *h = t;
}

/* exp(A) of a d x d matrix (row-major, overwritten by its scaled copy): scaling and squaring
   with the Taylor series (|A|_1 <= 1/2 after scaling: the terms fall below 1e-18). */
static void qp_expm(int d, double *A, double *E) {
    double T[QD * QD], U[QD * QD], nrm = 0, scale = 1;
    int i, j, l, k, s = 0;
    for (j = 0; j < d; j++) {
        double c = 0;
        for (i = 0; i < d; i++) c += fabs(A[i * d + j]);
        if (c > nrm) nrm = c;
    }
    while (nrm > 0.5) { nrm *= 0.5; s++; }
    for (k = 0; k < s; k++) scale *= 0.5;
    for (i = 0; i < d * d; i++) { E[i] = 0; T[i] = 0; U[i] = 0; }
    for (i = 0; i < d * d; i++) A[i] = A[i] * scale;
    for (i = 0; i < d; i++) { E[i * d + i] = 1; T[i * d + i] = 1; }
    for (k = 1; k <= 40; k++) {
        double tn = 0;
        for (i = 0; i < d; i++)
            for (j = 0; j < d; j++) {
                double acc = 0;
                for (l = 0; l < d; l++) acc += T[i * d + l] * A[l * d + j];
                U[i * d + j] = acc / k;
            }
        for (i = 0; i < d * d; i++) { T[i] = U[i]; E[i] += U[i]; if (fabs(U[i]) > tn) tn = fabs(U[i]); }
        if (tn < 1e-18) break;
    }
    for (k = 0; k < s; k++) {
        for (i = 0; i < d; i++)
            for (j = 0; j < d; j++) {
                double acc = 0;
                for (l = 0; l < d; l++) acc += E[i * d + l] * E[l * d + j];
                U[i * d + j] = acc;
            }
        for (i = 0; i < d * d; i++) E[i] = U[i];
    }
}

/* L L' = P (lower, row-major with stride QN); 0 if P is not positive definite */
static int qp_cholesky(double *A, int n, int stride) {
    int i, j, k;
    for (j = 0; j < n; j++) {
        double d = A[j * stride + j];
        for (k = 0; k < j; k++) d -= A[j * stride + k] * A[j * stride + k];
        if (!(d > 0)) return 0;
        d = sqrt(d);
        A[j * stride + j] = d;
        for (i = j + 1; i < n; i++) {
            double v = A[i * stride + j];
            for (k = 0; k < j; k++) v -= A[i * stride + k] * A[j * stride + k];
            A[i * stride + j] = v / d;
        }
    }
    return 1;
}

static void qp_chol_solve(const double *L, int n, int stride, const double *b, double *x) {
    int i, k;
    for (i = 0; i < n; i++) {
        double v = b[i];
        for (k = 0; k < i; k++) v -= L[i * stride + k] * x[k];
        x[i] = v / L[i * stride + i];
    }
    for (i = n - 1; i >= 0; i--) {
        double v = x[i];
        for (k = i + 1; k < n; k++) v -= L[k * stride + i] * x[k];
        x[i] = v / L[i * stride + i];
    }
}

/* inequality j: one side of row i = j mod 2n of [I; Delta] (module doc of qp_solver) */
static double qp_dot(int qn, int j, const double *v) {
    int i = j % (2 * qn);
    double s = j < 2 * qn ? 1 : -1;
    if (i < qn) return s * v[i];
    i -= qn;
    return s * (i > 0 ? v[i] - v[i - 1] : v[i]);
}

static void qp_dense(int qn, int j, double *v) {
    int i = j % (2 * qn);
    double s = j < 2 * qn ? 1 : -1;
    memset(v, 0, sizeof(double) * (size_t)qn);
    if (i < qn) { v[i] = s; return; }
    i -= qn;
    v[i] = s;
    if (i > 0) v[i - 1] = -s;
}

static double qp_lo(const prefix_params *p, int i) { return i < p->qp_n ? -p->qp_motor_max : -p->qp_rate; }

/* b_j: lo_i below, -hi_i above; the bounds are symmetric (hi = -lo), so both are lo_i */
static double qp_b(const prefix_params *p, int j) { return qp_lo(p, j % (2 * p->qp_n)); }

/* n_a . v for working row a (the equalities first) */
static double qp_row_dot(const prefix_params *p, const prefix_qp_work *w, int a, const double *v) {
    int i;
    if (a < QM) {
        double acc = 0;
        for (i = 0; i < w->n; i++) acc += w->E[a * QN + i] * v[i];
        return acc;
    }
    return qp_dot(p->qp_n, w->W[a - QM], v);
}

static double qp_row_b(const prefix_params *p, const prefix_qp_work *w, int a) {
    return a < QM ? w->e[a] : qp_b(p, w->W[a - QM]);
}

/* Y row a = P^-1 n_a */
static void qp_y_row(const prefix_params *p, prefix_qp_work *w, int a) {
    double v[QN];
    int i;
    if (a < QM) for (i = 0; i < w->n; i++) v[i] = w->E[a * QN + i];
    else qp_dense(p->qp_n, w->W[a - QM], v);
    qp_chol_solve(w->L, w->n, QN, v, &w->Y[a * QN]);
}

/* S = N_W Y', factored; 0 if the working rows are dependent */
static int qp_factor(const prefix_params *p, prefix_qp_work *w) {
    int k = QM + w->nW, a, b;
    for (a = 0; a < k; a++)
        for (b = 0; b <= a; b++) {
            double v = qp_row_dot(p, w, a, &w->Y[b * QN]);
            w->S[a * QK + b] = v;
            w->S[b * QK + a] = v;
        }
    return qp_cholesky(w->S, k, QK);
}

/* the minimum on the working set: lam = S^-1 (b - N_W x0), x = x0 + Y' lam */
static int qp_minimum(const prefix_params *p, prefix_qp_work *w) {
    int k = QM + w->nW, a, i;
    double rhs[QK] = {0};
    if (!qp_factor(p, w)) return 0;
    for (a = 0; a < k; a++) rhs[a] = qp_row_b(p, w, a) - qp_row_dot(p, w, a, w->x0);
    qp_chol_solve(w->S, k, QK, rhs, w->lam);
    for (i = 0; i < w->n; i++) w->x[i] = w->x0[i];
    for (a = 0; a < k; a++)
        for (i = 0; i < w->n; i++) w->x[i] += w->Y[a * QN + i] * w->lam[a];
    return 1;
}

static void qp_drop(prefix_qp_work *w, int a) {  /* working inequality a leaves (its Y row, its multiplier) */
    int b;
    for (b = a; b < w->nW - 1; b++) {
        w->W[b] = w->W[b + 1];
        w->lam[QM + b] = w->lam[QM + b + 1];
        memcpy(&w->Y[(QM + b) * QN], &w->Y[(QM + b + 1) * QN], sizeof(double) * (size_t)w->n);
    }
    w->nW--;
}

/* x <- Phi x over one period */
static void qp_advance(const double *Phi, double *x) {
    double t[2 * N];
    int i, l;
    for (i = 0; i < 2 * N; i++) { t[i] = 0; for (l = 0; l < 2 * N; l++) t[i] += Phi[i * 2 * N + l] * x[l]; }
    for (i = 0; i < 2 * N; i++) x[i] = t[i];
}

/* the QP of qp_feedforward.qp_problem at tip mass m */
static void qp_build(prefix_state *s, double m) {
    const prefix_params *p = s->p;
    prefix_qp_work *w = &s->qp;
    enum { n2 = 2 * N, d = 2 * N + 1 };
    double Ph[4][n2 * n2], Gm[4][n2], M[d * d], Ex[d * d], x[n2];
    int qn = p->qp_n, f, i, j, k, l;
    w->n = qn;
    for (f = 0; f < 4; f++) {  /* (14) at m, sampled by the exact ZOH over qp_sub[f] periods */
        double hh = qp_sub[f] * p->To;
        for (i = 0; i < d * d; i++) M[i] = 0;
        for (i = 0; i < N; i++) {
            double mi = i == N - 1 ? m : p->masses[i];
            M[i * d + N + i] = hh;
            for (j = 0; j < N; j++) M[(N + i) * d + j] = hh * (p->stiffness[i * N + j] / mi);
            M[(N + i) * d + n2] = hh * (p->input[i] / mi);
        }
        qp_expm(d, M, Ex);
        for (i = 0; i < n2; i++) {
            for (j = 0; j < n2; j++) Ph[f][i * n2 + j] = Ex[i * d + j];
            Gm[f][i] = Ex[i * d + n2];
        }
    }
    for (f = 0; f < 4; f++) {  /* the tip at k + sub[f] from u_j (sampled_response) */
        for (i = 0; i < n2; i++) x[i] = Gm[3][i];
        w->h[f * QN] = Gm[f][N - 1];
        for (k = 1; k < qn; k++) {
            double acc = 0;
            for (l = 0; l < n2; l++) acc += Ph[f][(N - 1) * n2 + l] * x[l];
            w->h[f * QN + k] = acc;
            qp_advance(Ph[3], x);
        }
    }
    for (i = 0; i < n2; i++) x[i] = Gm[3][i];  /* F: x_N from u_j is Phi^(N-1-j) Gamma */
    for (j = qn - 1; j >= 0; j--) {
        for (i = 0; i < n2; i++) w->E[i * QN + j] = x[i];
        qp_advance(Ph[3], x);
    }
    for (j = 0; j < qn; j++) w->E[n2 * QN + j] = j == qn - 1 ? 1 : 0;
    for (i = 0; i < N; i++) { w->e[i] = p->D; w->e[N + i] = 0; }
    w->e[n2] = p->D;
    for (i = 0; i < qn; i++) {  /* P = 2 (G'G + w D'D), q = -2 G'r */
        for (j = i; j < qn; j++) {
            double acc = 0;
            for (f = 0; f < 4; f++)
                for (k = j; k < qn; k++) acc += w->h[f * QN + k - i] * w->h[f * QN + k - j];
            double dd = j == i ? (i < qn - 1 ? 2 : 1) : (j == i + 1 ? -1 : 0);
            w->P[i * QN + j] = 2 * (acc + p->qp_w * dd);
            w->P[j * QN + i] = w->P[i * QN + j];
        }
        double acc = 0;
        for (f = 0; f < 4; f++)
            for (k = i; k < qn; k++) acc += w->h[f * QN + k - i] * p->qp_r[k * 4 + f];
        w->q[i] = -2 * acc;
    }
}

/* Goldfarb-Idnani from the nominal active set; 1 and s->qp3 = the optimum, or 0 */
static int qp_solve(prefix_state *s) {
    const prefix_params *p = s->p;
    prefix_qp_work *w = &s->qp;
    int qn = p->qp_n, a, b, i, j, steps = 0, k;
    for (i = 0; i < qn * QN; i++) w->L[i] = w->P[i];
    if (!qp_cholesky(w->L, qn, QN)) return 0;
    qp_chol_solve(w->L, qn, QN, w->q, w->x0);
    for (i = 0; i < qn; i++) w->x0[i] = -w->x0[i];
    for (a = 0; a < QM; a++) qp_y_row(p, w, a);
    w->nW = 0;
    for (a = 0; a < p->qp_n_active; a++) {
        j = p->qp_active[a];
        if (isinf(qp_lo(p, j % (2 * qn)))) continue;
        w->W[w->nW++] = j;
        qp_y_row(p, w, QM + w->nW - 1);
    }
    if (!qp_minimum(p, w)) {  /* the guessed rows are dependent here: start cold */
        w->nW = 0;
        if (!qp_minimum(p, w)) return 0;
    }
    while (w->nW > 0) {  /* a dual-feasible start */
        int worst = 0;
        for (a = 1; a < w->nW; a++) if (w->lam[QM + a] < w->lam[QM + worst]) worst = a;
        if (w->lam[QM + worst] >= 0) break;
        qp_drop(w, worst);
        if (!qp_minimum(p, w)) return 0;
    }
    for (;;) {
        int pj = -1;
        double smin = INFINITY;
        for (j = 0; j < 4 * qn; j++) {
            double lo = qp_lo(p, j % (2 * qn)), v;
            int in = 0;
            if (isinf(lo)) continue;
            for (a = 0; a < w->nW; a++) if (w->W[a] == j) { in = 1; break; }
            if (in) continue;
            v = qp_dot(qn, j, w->x) - qp_b(p, j);
            if (v < smin) { smin = v; pj = j; }
        }
        if (pj < 0 || !(smin < -QP_TOL)) break;
        double np[QN], bp = qp_b(p, pj), up = 0;
        qp_dense(qn, pj, np);
        for (;;) {
            double t1 = INFINITY, t2 = INFINITY, t, zn = 0, yn = 0, rhs[QK];
            int kb = -1;
            k = QM + w->nW;
            if (++steps > QP_STEPS * qn) return 0;
            qp_chol_solve(w->L, qn, QN, np, w->y);
            for (a = 0; a < k; a++) rhs[a] = qp_row_dot(p, w, a, w->y);
            qp_chol_solve(w->S, k, QK, rhs, w->r);
            for (i = 0; i < qn; i++) {
                double v = w->y[i];
                for (a = 0; a < k; a++) v -= w->Y[a * QN + i] * w->r[a];
                w->z[i] = v;
            }
            for (a = 0; a < w->nW; a++)
                if (w->r[QM + a] > 0) {
                    double ratio = (w->lam[QM + a] > 0 ? w->lam[QM + a] : 0) / w->r[QM + a];
                    if (ratio < t1) { t1 = ratio; kb = a; }
                }
            for (i = 0; i < qn; i++) { zn += w->z[i] * np[i]; yn += np[i] * w->y[i]; }
            if (zn > QP_DEPENDENT * yn) t2 = -(qp_dot(qn, pj, w->x) - bp) / zn;
            t = t1 < t2 ? t1 : t2;
            if (isinf(t)) return 0;
            for (a = 0; a < k; a++) w->lam[a] -= t * w->r[a];
            up += t;
            if (!isinf(t2)) for (i = 0; i < qn; i++) w->x[i] += t * w->z[i];
            if (t2 <= t1) {  /* a full step: pj joins; x, lam from the working set */
                if (QM + w->nW >= QK) return 0;
                w->W[w->nW++] = pj;
                memcpy(&w->Y[(QM + w->nW - 1) * QN], w->y, sizeof(double) * (size_t)qn);
                if (!qp_minimum(p, w)) return 0;
                break;
            }
            qp_drop(w, kb);  /* a partial step: the blocking constraint leaves */
            if (!qp_factor(p, w)) return 0;
        }
    }
    for (a = 1; a < w->nW; a++) {  /* the final solve on the sorted working set, refined */
        int v = w->W[a];
        for (b = a; b > 0 && w->W[b - 1] > v; b--) w->W[b] = w->W[b - 1];
        w->W[b] = v;
    }
    for (a = 0; a < w->nW; a++) qp_y_row(p, w, QM + a);
    if (!qp_minimum(p, w)) return 0;
    k = QM + w->nW;
    for (j = 0; j < QP_REFINE; j++) {
        double r1[QN], hi1[QN], lo1[QN], rhs[QK] = {0}, dl[QK] = {0};
        for (i = 0; i < qn; i++) {  /* r1 = N_W' lam - P x - q, r2 = b - N_W x, in double-double */
            double hh = -w->q[i], ll = 0;
            for (b = 0; b < qn; b++) dd_add_prod(&hh, &ll, -w->P[i * QN + b], w->x[b]);
            for (a = 0; a < QM; a++) dd_add_prod(&hh, &ll, w->E[a * QN + i], w->lam[a]);
            hi1[i] = hh;
            lo1[i] = ll;
        }
        for (a = 0; a < w->nW; a++) {
            int jj = w->W[a], ii = jj % (2 * qn);
            double sl = (jj < 2 * qn ? 1.0 : -1.0) * w->lam[QM + a];
            if (ii < qn) dd_add(&hi1[ii], &lo1[ii], sl);
            else {
                ii -= qn;
                dd_add(&hi1[ii], &lo1[ii], sl);
                if (ii > 0) dd_add(&hi1[ii - 1], &lo1[ii - 1], -sl);
            }
        }
        for (i = 0; i < qn; i++) r1[i] = hi1[i] + lo1[i];
        qp_chol_solve(w->L, qn, QN, r1, w->y);
        for (a = 0; a < k; a++) {
            double hh = qp_row_b(p, w, a), ll = 0;
            if (a < QM) for (i = 0; i < qn; i++) dd_add_prod(&hh, &ll, -w->E[a * QN + i], w->x[i]);
            else dd_add(&hh, &ll, -qp_dot(qn, w->W[a - QM], w->x));
            rhs[a] = (hh + ll) - qp_row_dot(p, w, a, w->y);
        }
        qp_chol_solve(w->S, k, QK, rhs, dl);
        for (i = 0; i < qn; i++) {
            double v = w->y[i];
            for (a = 0; a < k; a++) v += w->Y[a * QN + i] * dl[a];
            w->x[i] += v;
        }
        for (a = 0; a < k; a++) w->lam[a] += dl[a];
    }
    for (i = 0; i < qn; i++) s->qp3[i] = w->x[i];
    s->qp_steps = steps;
    return 1;
}
"""


def qp_source(prefix: str) -> str:
    """The C of the module doc for the library ``prefix``."""
    P = prefix.upper()
    text = _C.replace("@TOL@", repr(TOL)).replace("@DEPENDENT@", repr(DEPENDENT)).replace("@REFINE@", str(REFINE))
    text = text.replace("@STEPS@", str(MAX_STEPS_PER_VARIABLE)).replace("@SUB@", ", ".join(repr(float(f)) for f in SUBSTEPS))
    return text.replace("PREFIX_", f"{P}_").replace("prefix_", f"{prefix}_")
