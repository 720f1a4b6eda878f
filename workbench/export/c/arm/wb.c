/* wb.c: the controllers' logic (see wb.h). workbench's fixed source (in workbench/export/c/arm/) with its
 * prefix "wb" replaced; the design's numbers are in wb_config.h and wb_data.c. Do not edit. */
#include <math.h>
#include <string.h>
#include "wb.h"

#define N WB_N
typedef wb_real real;

static real estimate_of(const wb_state *s) { return s->sums[4] > 0 ? s->sums[3] / s->sums[4] : (real)NAN; }

/* a table index held at the table's last entry: after a scenario's end the references hold */
static long at(const wb_params *p, long i) { return i < 0 ? 0 : (i < p->L ? i : p->L - 1); }

static int check(const wb_state *s, const wb_inputs *in);

static void gen_output(wb_state *s);
static void gen_advance(wb_state *s);

void wb_init(wb_state *s, const wb_params *p, const wb_inputs *first) {
    memset(s, 0, sizeof *s);
    s->p = p;
    if (first) { s->origin = *first; s->th_in_prev = first->theta_m; s->fault = check(s, first); }
    s->est_at = (real)NAN;
    s->use_m = p->m_nom;
    memcpy(s->gain, p->gain, sizeof s->gain);
    if (p->qp) { int i; for (i = 0; i < p->qp_n; i++) s->qp3[i] = (wb_real)p->qp_u_nom[i]; }
    if (p->online) {  /* at rest at the origin, the generator run ahead by the outer delay */
        long l;
        gen_output(s);
        for (l = 0; l < p->lead; l++) gen_advance(s);
    }
}

/* ---- run-time moves: the generator of workbench.control.moves, step for step ---- */

/* the references at index gen_i from the profile's state and each filter's (module doc of control/moves.py) */
static void gen_output(wb_state *s) {
    const wb_params *p = s->p;
    real *o = s->ring[s->gen_i % WB_RING];
    int f, a, r = p->profile;
    for (f = 0; f < WB_GEN_F; f++) {
        real acc = 0, h = 0;
        for (a = 0; a < r; a++) acc += p->gen_g[f * WB_GEN_R + a] * s->gen_c[a];
        for (a = p->gen_off[f]; a < p->gen_off[f + 1]; a++) h += p->gen_C[a] * s->gen_x[a];
        o[f] = acc + h + p->gen_d[f] * s->gen_u;
    }
    o[2 + 2 * N] = s->gen_c[0];
    o[3 + 2 * N] = r > 2 ? s->gen_c[2] : s->gen_u;
}

/* one tick on: x <- Phi x + gam u per filter, c by Taylor; at the move's end c = (goal, 0, ...) exactly */
static void gen_advance(wb_state *s) {
    const wb_params *p = s->p;
    real x[WB_GEN_M > 0 ? WB_GEN_M : 1] = {0}, c[WB_GEN_R] = {0};
    int f, a, b, r = p->profile;
    for (f = 0; f < WB_GEN_F; f++) {
        int o = p->gen_off[f], m = p->gen_off[f + 1] - o;
        for (a = 0; a < m; a++) {
            real acc = 0;
            for (b = 0; b < m; b++) acc += p->gen_Phi[p->gen_phi_off[f] + a * m + b] * s->gen_x[o + b];
            x[o + a] = acc + p->gen_gam[o + a] * s->gen_u;
        }
    }
    for (a = 0; a < p->gen_off[WB_GEN_F]; a++) s->gen_x[a] = x[a];
    for (a = 0; a < r; a++) {
        real acc = 0;
        for (b = 0; b < r; b++) acc += p->taylor[a * WB_GEN_R + b] * s->gen_c[b];
        c[a] = acc + p->taylor_u[a] * s->gen_u;
    }
    for (a = 0; a < r; a++) s->gen_c[a] = c[a];
    if (s->gen_running) {
        s->gen_j += 1;
        if (s->gen_j >= s->gen_ticks[s->gen_pieces]) {  /* at rest at the goal, exactly */
            for (a = 0; a < r; a++) s->gen_c[a] = 0;
            s->gen_c[0] = s->gen_goal;
            s->gen_running = 0;
        } else if (s->gen_j >= s->gen_ticks[s->gen_piece + 1]) {
            s->gen_piece += 1;
        }
    }
    s->gen_u = s->gen_running ? s->gen_top[s->gen_piece] : 0;
    s->gen_i += 1;
    gen_output(s);
}

/* x rounded to the grid, at least one grid step (Python's round: half to even, as nearbyint) */
static double snap(double x, double grid) { double v = nearbyint(x / grid) * grid; return v > grid ? v : grid; }

/* P_p of a unit profile at its end, piece by piece (control/profiles.py's derivatives) */
static double profile_end(const double *b, const double *top, int pieces, int r) {
    double st[WB_GEN_R + 1] = {0};
    int k, j, m;
    for (k = 0; k < pieces; k++) {
        double dt = b[k + 1] - b[k], nx[WB_GEN_R + 1];
        st[r] = top[k];
        for (j = 0; j <= r; j++) {
            double acc = 0, f = 1;
            for (m = j; m <= r; m++) { acc += st[m] * pow(dt, m - j) / f; f *= (double)(m - j + 1); }
            nx[j] = acc;
        }
        for (j = 0; j <= r; j++) st[j] = nx[j];
    }
    return st[0];
}

int wb_move(wb_state *s, double goal, double move_time) {
    const wb_params *p = s->p;
    double b[WB_GEN_PIECES + 1], top[WB_GEN_PIECES], T, dist;
    int k, pieces;
    if (!p->online) return WB_MOVE_TABLES;
    if (s->fault) return WB_MOVE_FAULTED;
    if (s->gen_running) return WB_MOVE_BUSY;
    if (!isfinite(goal) || !isfinite(move_time) || !(move_time > 0) || move_time > WB_MOVE_TIME_MAX
        || fabs(goal) > 0.5 * (double)p->angle_range) return WB_MOVE_BAD;
    dist = goal - (double)s->gen_c[0];
    T = snap(move_time, 2 * (double)p->To);
    if (p->profile == 2) {  /* parabolic: +a, then -a */
        double h = T / 2, a = dist / (h * h);
        b[0] = 0; b[1] = h; b[2] = T; top[0] = a; top[1] = -a; pieces = 2;
    } else {  /* quasi-parabolic (Fig. 6): C1 ramps of the acceleration, the snap piecewise constant */
        static const double pattern[10] = {1, -1, 0, -1, 1, -1, 1, 0, 1, -1};
        double To = (double)p->To, tr = snap((double)p->transition * T / 2, To), u, end;
        if (4 * tr >= T / 2) tr = snap(T / 16, To);
        b[0] = 0; b[1] = tr; b[2] = 2 * tr; b[3] = T / 2 - 2 * tr; b[4] = T / 2 - tr; b[5] = T / 2;
        b[6] = T / 2 + tr; b[7] = T / 2 + 2 * tr; b[8] = T - 2 * tr; b[9] = T - tr; b[10] = T;
        u = 1.0 / (tr * tr);
        for (k = 0; k < 10; k++) top[k] = pattern[k] * u;
        end = profile_end(b, top, 10, 4);
        for (k = 0; k < 10; k++) top[k] = top[k] * dist / end;
        pieces = 10;
    }
    for (k = 0; k <= pieces; k++) s->gen_ticks[k] = (long)nearbyint(b[k] / (double)p->Ti);
    for (k = 0; k < pieces; k++) s->gen_top[k] = (real)top[k];
    s->gen_pieces = pieces;
    s->gen_piece = 0;
    s->gen_j = 0;
    s->gen_goal = (real)goal;
    s->gen_running = 1;
    s->gen_u = s->gen_top[0];
    gen_output(s);  /* the move starts at this index: its first piece's top enters the references now */
    return WB_MOVE_STARTED;
}

void wb_hold(wb_state *s) {
    int a;
    if (!s->gen_running) return;
    for (a = 1; a < WB_GEN_R; a++) s->gen_c[a] = 0;
    s->gen_goal = s->gen_c[0];
    s->gen_running = 0;
    s->gen_u = 0;
    gen_output(s);
}

int wb_moving(const wb_state *s) { return s->gen_running; }

int wb_play_scenario(wb_state *s) {
    const wb_params *p = s->p;
    int i, code = 0;
    for (i = 0; i < p->n_moves; i++)
        if (p->move_tick[i] == s->k) code = wb_move(s, (double)p->move_goal[i], (double)p->move_time[i]);
    return code;
}

/* the references at index i: the generator's (online), or a table's entry held after its end */
static real ref(const wb_state *s, long i, int c) {
    const wb_params *p = s->p;
    if (p->online) return s->ring[(i < 0 ? 0 : i) % WB_RING][c];
    i = at(p, i);
    if (c == 0) return p->ref_p[i];
    if (c == 1) return p->ref_s[i];
    if (c < 2 + N) return p->Th_p[i * N + c - 2];
    if (c < 2 + 2 * N) return p->Th_s[i * N + c - 2 - N];
    return c == 2 + 2 * N ? p->p0[i] : p->p2[i];
}

void wb_reset(wb_state *s, const wb_inputs *now) { wb_init(s, s->p, now); }

/* the sensors' check (a fault code, 0: all good) */
static int check(const wb_state *s, const wb_inputs *in) {
    const wb_params *p = s->p;
    int j;
    (void)j;
    if (!isfinite(in->theta_m)) return WB_FAULT_NOT_FINITE;
#if WB_SENSORS == 0
    for (j = 0; j < WB_N; j++) if (!isfinite(in->Theta[j])) return WB_FAULT_NOT_FINITE;
#endif
#if WB_HAS_ROOT_STRAIN
    if (!isfinite(in->root_strain)) return WB_FAULT_NOT_FINITE;
#endif
#if WB_HAS_TIP_ACCELERATION
    if (!isfinite(in->tip_acceleration)) return WB_FAULT_NOT_FINITE;
#endif
    if (fabs((double)(in->theta_m - s->origin.theta_m)) > (double)p->angle_range) return WB_FAULT_RANGE;
#if WB_SENSORS == 0
    for (j = 0; j < WB_N; j++) if (fabs((double)(in->Theta[j] - s->origin.Theta[j])) > (double)p->angle_range) return WB_FAULT_RANGE;
#endif
#if WB_HAS_ROOT_STRAIN
    if (fabs((double)(in->root_strain - s->origin.root_strain)) > (double)p->sensor_range[0]) return WB_FAULT_RANGE;
#endif
#if WB_HAS_TIP_ACCELERATION
    if (fabs((double)(in->tip_acceleration - s->origin.tip_acceleration)) > (double)p->sensor_range[1]) return WB_FAULT_RANGE;
#endif
    if (fabs((double)(in->theta_m - s->th_in_prev)) > (double)p->jump_max) return WB_FAULT_JUMP;
    return WB_OK;
}

/* sensors' low-pass and the estimator of Sec. 5.1 at tick k (kernels._pre) */
static void pre(wb_state *s, const real *Theta, real theta_m) {
    const wb_params *p = s->p;
    long k = s->k;
    int j, fit = p->fit;
    if (p->a_lp > 0 && k > 0) {
        for (j = 0; j < N; j++) s->Th_e[j] = p->a_lp * s->Th_e[j] + (1 - p->a_lp) * Theta[j];
        s->th_e = p->a_lp * s->th_e + (1 - p->a_lp) * theta_m;
    } else {
        for (j = 0; j < N; j++) s->Th_e[j] = Theta[j];
        s->th_e = theta_m;
    }
    real force = p->f_row[N] * s->th_e;
    for (j = 0; j < N; j++) force += p->f_row[j] * s->Th_e[j];
    real tip = s->Th_e[N - 1];
    int pos = s->pos;
    s->tip_hist[pos] = tip;
    s->force_hist[pos] = force;
    if (k) {
        real f1_old = s->sums[0];
        s->sums[0] = f1_old + 0.5 * p->Ti * (s->sums[2] + force);
        s->sums[1] = s->sums[1] + 0.5 * p->Ti * (f1_old + s->sums[0]);
    }
    s->sums[2] = force;
    if (k + 1 >= fit) {
        int c = fit / 2;
        int old = pos + 1 < fit ? pos + 1 : 0;
        int mid = old + c < fit ? old + c : old + c - fit;
        int col, i;
        if (p->est_kind == 0) {
            real acc = 0;
            for (col = old, i = 0; i < fit; i++) { acc += p->w2[i] * s->tip_hist[col]; col = col + 1 < fit ? col + 1 : 0; }
            real fc = s->force_hist[mid];
            s->sums[3] += fc * acc;
            s->sums[4] += acc * acc;
        } else if (p->est_kind == 1) {
            real vel = 0, tail = 0;
            for (col = old, i = 0; i < fit; i++) { vel += p->w1[i] * s->tip_hist[col]; col = col + 1 < fit ? col + 1 : 0; }
            for (col = mid, i = c; i < fit; i++) { tail += s->force_hist[col]; col = col + 1 < fit ? col + 1 : 0; }
            tail = p->Ti * (tail - 0.5 * (s->force_hist[mid] + s->force_hist[pos]));
            real F1c = s->sums[0] - tail;
            s->sums[3] += F1c * vel;
            s->sums[4] += vel * vel;
        }
    }
    if (p->est_kind == 2) {
        s->sums[3] += s->sums[1] * tip;
        s->sums[4] += tip * tip;
    }
    if (k == p->k_est) s->est_at = estimate_of(s);
}

#if WB_QP_N > 0
/* ---- The QP feedforward re-posed at the estimate and solved exactly (workbench's
   qp_feedforward.qp_problem and qp_solver.dual_active_set, step for step). ---- */
#define QN WB_QP_N
#define QM WB_QP_M
#define QK WB_QP_K
#define QD (2 * N + 1)
#define QP_TOL WB_QP_TOL      /* these five: the engine's own (control/qp_solver.py), in wb_config.h */
#define QP_DEPENDENT WB_QP_DEPENDENT
#define QP_REFINE WB_QP_REFINE
#define QP_STEPS WB_QP_STEPS
static const double qp_sub[4] = {WB_QP_SUBSTEPS};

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

static double qp_lo(const wb_params *p, int i) { return i < p->qp_n ? -p->qp_motor_max : -p->qp_rate; }

/* b_j: lo_i below, -hi_i above; the bounds are symmetric (hi = -lo), so both are lo_i */
static double qp_b(const wb_params *p, int j) { return qp_lo(p, j % (2 * p->qp_n)); }

/* n_a . v for working row a (the equalities first) */
static double qp_row_dot(const wb_params *p, const wb_qp_work *w, int a, const double *v) {
    int i;
    if (a < QM) {
        double acc = 0;
        for (i = 0; i < w->n; i++) acc += w->E[a * QN + i] * v[i];
        return acc;
    }
    return qp_dot(p->qp_n, w->W[a - QM], v);
}

static double qp_row_b(const wb_params *p, const wb_qp_work *w, int a) {
    return a < QM ? w->e[a] : qp_b(p, w->W[a - QM]);
}

/* Y row a = P^-1 n_a */
static void qp_y_row(const wb_params *p, wb_qp_work *w, int a) {
    double v[QN];
    int i;
    if (a < QM) for (i = 0; i < w->n; i++) v[i] = w->E[a * QN + i];
    else qp_dense(p->qp_n, w->W[a - QM], v);
    qp_chol_solve(w->L, w->n, QN, v, &w->Y[a * QN]);
}

/* S = N_W Y', factored; 0 if the working rows are dependent */
static int qp_factor(const wb_params *p, wb_qp_work *w) {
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
static int qp_minimum(const wb_params *p, wb_qp_work *w) {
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

static void qp_drop(wb_qp_work *w, int a) {  /* working inequality a leaves (its Y row, its multiplier) */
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
static void qp_build(wb_state *s, double m) {
    const wb_params *p = s->p;
    wb_qp_work *w = &s->qp;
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
static int qp_solve(wb_state *s) {
    const wb_params *p = s->p;
    wb_qp_work *w = &s->qp;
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
#endif  /* WB_QP_N > 0 */
/* the tuning of Sec. 5.2 after the estimate at k_est (scenario.run_scenario) */
/* Retune 3 (the last bullet of Sec. 5.2.2): re-place the 2n poles of (14) with the tip mass m at the
   nominal ones, by Ackermann's formula Lambda = e_2n' C^-1 p(A), C = [B, AB, ..., A^(2n-1) B]
   (agrees with python-control's place to ~1e-13 on the shipped arm). Once, at the tuning tick;
   nothing changes if C is singular. */
static void place_poles(wb_state *s, real m) {
    const wb_params *p = s->p;
    enum { D = 2 * N };
    real A[D][D], C[D][D], P[D][D], T[D][D], col[D], y[D];
    int i, j, l;
    for (i = 0; i < D; i++) for (j = 0; j < D; j++) A[i][j] = 0;
    for (i = 0; i < N; i++) {
        real mi = i == N - 1 ? m : p->masses[i];
        A[i][N + i] = 1;
        for (j = 0; j < N; j++) A[N + i][j] = p->stiffness[i * N + j] / mi;
        col[i] = 0;
        col[N + i] = p->input[i] / mi;
    }
    for (j = 0; j < D; j++) {  /* the controllability matrix, column by column */
        for (i = 0; i < D; i++) C[i][j] = col[i];
        for (i = 0; i < D; i++) { y[i] = 0; for (l = 0; l < D; l++) y[i] += A[i][l] * col[l]; }
        for (i = 0; i < D; i++) col[i] = y[i];
    }
    for (i = 0; i < D; i++) for (j = 0; j < D; j++) P[i][j] = i == j ? p->charpoly[0] : 0;  /* Horner: p(A) */
    for (l = 1; l <= D; l++) {
        for (i = 0; i < D; i++) for (j = 0; j < D; j++) {
            real acc = 0; int q;
            for (q = 0; q < D; q++) acc += A[i][q] * P[q][j];
            T[i][j] = acc + (i == j ? p->charpoly[l] : 0);
        }
        for (i = 0; i < D; i++) for (j = 0; j < D; j++) P[i][j] = T[i][j];
    }
    /* y' C = e_D': solve C' y = e_D by Gaussian elimination with partial pivoting */
    for (i = 0; i < D; i++) { for (j = 0; j < D; j++) T[i][j] = C[j][i]; y[i] = i == D - 1 ? 1 : 0; }
    for (j = 0; j < D; j++) {
        int best = j;
        for (i = j + 1; i < D; i++) if (fabs((double)T[i][j]) > fabs((double)T[best][j])) best = i;
        if (T[best][j] == 0) return;
        if (best != j) {
            for (l = 0; l < D; l++) { real t = T[j][l]; T[j][l] = T[best][l]; T[best][l] = t; }
            { real t = y[j]; y[j] = y[best]; y[best] = t; }
        }
        for (i = j + 1; i < D; i++) {
            real f = T[i][j] / T[j][j];
            for (l = j; l < D; l++) T[i][l] -= f * T[j][l];
            y[i] -= f * y[j];
        }
    }
    for (j = D - 1; j >= 0; j--) {
        for (l = j + 1; l < D; l++) y[j] -= T[j][l] * y[l];
        y[j] /= T[j][j];
    }
    for (j = 0; j < D; j++) { real acc = 0; for (i = 0; i < D; i++) acc += y[i] * P[i][j]; s->gain[j] = acc; }
}

static void tune(wb_state *s) {
    const wb_params *p = s->p;
    int j;
    if (!p->adaptive) return;
    /* an estimate outside [m_nom / R, R m_nom] (R = WB_ESTIMATE_RANGE) tunes nothing: the nominal is kept, the
       tuning's work (the QP at m_hat) stays that of a real payload; out.estimate_refused says so */
    int usable = isfinite(s->est_at) && s->est_at >= p->m_nom / WB_ESTIMATE_RANGE && s->est_at <= p->m_nom * WB_ESTIMATE_RANGE;
    real m_hat = usable ? s->est_at : p->m_nom;
    s->estimate_refused = !usable && isfinite(s->est_at);
    s->use_m = m_hat;
    if (!p->minphase && p->retune == 1) {  /* (35), (36) with rho = m_hat / m_nom */
        real r = m_hat / p->m_nom;
        for (j = 0; j < N; j++) s->gain[j] = r * (1 + p->gain[j]) - 1;
        for (j = N; j < 2 * N; j++) s->gain[j] = r * p->gain[j];
    }
    if (!p->minphase && p->retune == 2) {  /* (35), (36) on the tip's gains only */
        real r = m_hat / p->m_nom;
        s->gain[N - 1] = r * (1 + p->gain[N - 1]) - 1;
        s->gain[2 * N - 1] = r * p->gain[2 * N - 1];
    }
    if (!p->minphase && p->retune == 3) place_poles(s, (m_hat / p->m_nom) * p->m_nom);
#if WB_QP_N > 0
    if (p->qp) {  /* the QP re-posed at m_hat and solved exactly (qp_feedforward.retuned_qp) */
        qp_build(s, (double)m_hat);
        s->qp_status = qp_solve(s) ? 1 : -1;
        if (s->qp_status < 0) for (j = 0; j < p->qp_n; j++) s->qp3[j] = (wb_real)p->qp_u_nom[j];
    }
#endif
}

/* the tip controller at an outer sample (kernels._outer) */
/* the tip controller at an outer sample (kernels._outer); vel: the filter's Theta-dot, or NULL (the difference (17)) */
static real outer(wb_state *s, const real *Theta, const real *vel_in) {
    const wb_params *p = s->p;
    long k = s->k, kl = at(p, k + p->lead);
    real vel[N], m = s->use_m, cmd;
    int j;
    for (j = 0; j < N; j++) vel[j] = vel_in ? vel_in[j] : (k > 0 ? (Theta[j] - s->Th_prev[j]) / p->To : 0);
    for (j = 0; j < N; j++) s->Th_prev[j] = Theta[j];
    if (p->minphase) {
        real K = p->pd[0], z0 = p->pd[1], zp = p->pd[2], eta = p->pd[3];
        real e = ref(s, k, 2 + 2 * N) - Theta[N - 1];
        real y = k > 0 ? K * e - K * z0 * s->pdst[0] + zp * s->pdst[1] : K * e;
        s->pdst[0] = e;
        s->pdst[1] = y;
        cmd = eta * (m * (ref(s, k + p->lead, 3 + 2 * N) + y));
        for (j = 0; j < N; j++) cmd += Theta[j] * p->theta_gains[j];
        return cmd;
    }
    if (p->four_phase) {
        if (k < p->k_est) return p->cmd1[kl];
        if (k < p->k2) {
            cmd = 0;
            for (j = 0; j < N; j++) cmd -= s->gain[j] * Theta[j] + s->gain[N + j] * vel[j];
            return cmd;
        }
        if (k < p->k3) {
            long i = at(p, k + p->lead - p->k2);
            if (p->qp) { long q = i / p->ko; return q < p->qp_n ? s->qp3[q] : p->D; }
            return p->ref_p[i] + m * p->ref_s[i];
        }
        cmd = p->D;
        for (j = 0; j < N; j++) cmd += s->gain[j] * (p->D - Theta[j]) - s->gain[N + j] * vel[j];
        return cmd;
    }
    {
        long ka = k + p->lead, kp = k + p->lead - p->ko;
        cmd = ref(s, ka, 0) + m * ref(s, ka, 1);
        for (j = 0; j < N; j++) {
            real r = ref(s, ka, 2 + j) + m * ref(s, ka, 2 + N + j);
            real r_prev = ref(s, kp, 2 + j) + m * ref(s, kp, 2 + N + j);
            cmd += s->gain[j] * (r - Theta[j]) + s->gain[N + j] * ((r - r_prev) / p->To - vel[j]);
        }
        return cmd;
    }
}

#if WB_SENSORS
/* the Kalman filter's estimate of the arm from the sensors (kernels._observe): zc = xh + L (y - D i_prev - C xh) */
static void observe(const wb_state *s, const real *y, real *zc) {
    const wb_params *p = s->p;
    real innov[WB_SENSORS];
    int r, j;
    for (r = 0; r < WB_SENSORS; r++) {
        real acc = y[r] - p->obs_Dc[r] * s->i_prev;
        for (j = 0; j < WB_D; j++) acc -= p->obs_C[r * WB_D + j] * s->xh[j];
        innov[r] = acc;
    }
    for (j = 0; j < WB_D; j++) {
        real acc = s->xh[j];
        for (r = 0; r < WB_SENSORS; r++) acc += p->obs_L[j * WB_SENSORS + r] * innov[r];
        zc[j] = acc;
    }
}
#endif

static void stopped(wb_state *s, wb_outputs *out) {
    real e = estimate_of(s);
    out->current = 0;
    out->command = 0;
    out->theta_mr = isfinite(s->theta_mr) ? s->theta_mr : 0;
    out->estimate_valid = isfinite(e) ? 1 : 0;
    out->estimate = out->estimate_valid ? e : 0;
    out->estimate_refused = s->estimate_refused;
    out->fault = s->fault;
}

void wb_step(wb_state *s, const wb_inputs *in, wb_outputs *out) {
    const wb_params *p = s->p;
    int j;
    real Theta[N];
    if (!s->fault) s->fault = check(s, in);
    if (s->fault) { stopped(s, out); return; }
    s->th_in_prev = in->theta_m;
    real th_m = in->theta_m - s->origin.theta_m;
#if WB_SENSORS
    real y[WB_SENSORS], zc[WB_D];
    for (j = 0; j < WB_SENSORS; j++) {  /* each filter row's sensor (p->obs_code), from the origin */
        y[j] = th_m;
#if WB_HAS_ROOT_STRAIN
        if (p->obs_code[j] == 2) y[j] = in->root_strain - s->origin.root_strain;
#endif
#if WB_HAS_TIP_ACCELERATION
        if (p->obs_code[j] == 3) y[j] = in->tip_acceleration - s->origin.tip_acceleration;
#endif
    }
    for (j = 0; j < N; j++) Theta[j] = s->xh[2 + j];  /* the estimator reads the filter's prediction */
    pre(s, Theta, th_m);
    observe(s, y, zc);
    for (j = 0; j < N; j++) Theta[j] = zc[2 + j];
    const real *vel = zc + 2 + N;
#else
    for (j = 0; j < N; j++) Theta[j] = in->Theta[j] - s->origin.Theta[j];
    pre(s, Theta, th_m);
    const real *vel = 0;
#endif
    {
        real e = estimate_of(s);
        out->estimate_valid = isfinite(e) ? 1 : 0;
        out->estimate = out->estimate_valid ? e : 0;
    }
    if (s->k == p->k_est) tune(s);
    if (s->phase == 0) {
        real cmd = outer(s, Theta, vel);
#if WB_OUTER_DELAY
        s->theta_mr = s->outer_line[0];
        for (j = 0; j < WB_OUTER_DELAY - 1; j++) s->outer_line[j] = s->outer_line[j + 1];
        s->outer_line[WB_OUTER_DELAY - 1] = cmd;
#else
        s->theta_mr = cmd;
#endif
    }
    /* (4) from the nominal model, omega-hat by the backward difference */
    real w_hat = (th_m - s->th_m_prev) / p->Ti;
    s->th_m_prev = th_m;
    real sg = w_hat > 0 ? 1 : (w_hat < 0 ? -1 : 0);
    if (p->comp[N + 3] == 1 && !(fabs((double)w_hat) > (double)p->comp[N + 4])) sg = 0;  /* a deadband */
    if (p->comp[N + 3] == 2) {                                                          /* saturated linear */
        real x = w_hat / p->comp[N + 4];
        sg = (real)(0.5 * (fabs((double)(x + 1)) - fabs((double)(x - 1))));
    }
    if (p->comp[N + 3] == 3 && !(fabs((double)w_hat) > (double)p->comp[N + 4])) {  /* near rest: the loop's position error */
        real x = (s->theta_mr - th_m) / p->comp[N + 5];
        sg = (real)(0.5 * (fabs((double)(x + 1)) - fabs((double)(x - 1))));
    }
    real ic = p->comp[N] * th_m + p->comp[N + 1] * sg;
    for (j = 0; j < N; j++) ic += Theta[j] * p->comp[j];
    /* Fig. 3: e = theta_mr - B(z) theta_m, v = A(z) e, then the computation delay: on v + i_c
       (WB_COMPENSATION_DELAYED, Sec. 6.1.1) or on v alone, i_c added after it */
    real e = s->theta_mr - (p->B[0] * th_m + p->B[1] * s->ctl[0]);
    real v = p->A[0] * e + p->A[1] * s->ctl[1];
    s->ctl[0] = th_m;
    s->ctl[1] = e;
#if WB_COMPENSATION_DELAYED
    v = v + ic / p->comp[N + 2];
#endif
#if WB_INNER_DELAY
    {
        real vd = s->inner_line[0];
        for (j = 0; j < WB_INNER_DELAY - 1; j++) s->inner_line[j] = s->inner_line[j + 1];
        s->inner_line[WB_INNER_DELAY - 1] = v;
        v = vd;
    }
#endif
#if WB_COMPENSATION_DELAYED
    real i_cmd = v;
#else
    real i_cmd = v + ic / p->comp[N + 2];
#endif
    if (!isfinite(i_cmd)) { s->fault = WB_FAULT_NUMERIC; stopped(s, out); return; }  /* never a NaN to the amplifier */
    out->command = i_cmd;
    out->current = i_cmd < -p->current_limit ? -p->current_limit : (i_cmd > p->current_limit ? p->current_limit : i_cmd);
    out->theta_mr = s->theta_mr;
    out->fault = WB_OK;
    out->estimate_refused = s->estimate_refused;
#if WB_SENSORS
    {  /* the filter's prediction: the arm as (4) assumes it, friction cancelled */
        real u = out->current - p->comp[N + 1] * sg / p->comp[N + 2];
        int r, c;
        for (r = 0; r < WB_D; r++) {
            real acc = p->obs_b[r] * u;
            for (c = 0; c < WB_D; c++) acc += p->obs_A[r * WB_D + c] * zc[c];
            s->xh[r] = acc;
        }
        s->i_prev = out->current;
    }
#endif
    if (p->online) gen_advance(s);
    s->k += 1;
    s->phase = s->phase + 1 < p->ko ? s->phase + 1 : 0;
    s->pos = s->pos + 1 < p->fit ? s->pos + 1 : 0;
}

/* the scenarios of wb_config.h's WB_SCENARIOS, by name */
const wb_params *wb_scenario(const char *name) {
#define WB_FIND_SCENARIO(cname, sname) if (strcmp(name, sname) == 0) return &wb_scenario_##cname;
    WB_SCENARIOS(WB_FIND_SCENARIO)
#undef WB_FIND_SCENARIO
    return 0;
}
