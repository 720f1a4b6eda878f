/* The closed loop of Sec. 6 with W members in lockstep, one per SIMD lane.
 *
 * The same loop as workbench/sim/kernels.py's run_members, step by step and in its order (see
 * workbench/sim/loop_lanes.py for what is the same and what is not): W members of a batch advance
 * together through the steps k0..k1, the member index innermost. Every branch of the loop that depends
 * on the step alone (the outer sample, the experiment's phase, the estimator's window, the residual's
 * windows) is taken once for all lanes; what differs between members (the friction mode, the
 * amplifier's limit, the compensation's sign) is arithmetic on every lane. A lane whose step crosses a
 * friction surface has its events located by the scalar code below (the same as kernels.py's
 * _events), lane by lane, after the common step of the whole group.
 *
 * Compiled with -ffp-contract=off and no -ffast-math: every lane's numbers are IEEE operations in the
 * order written, whatever the vector width, so they are the same bits on every x86-64 and arm64 CPU.
 */
#include <math.h>
#ifdef __AVX512F__
#include <immintrin.h>
#endif
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#ifndef W
#define W 4
#endif
#define LANES for (int l = 0; l < W; l++)

typedef struct {
    int64_t n, ko, lead, k_est, k2, k3, experiment, minphase, est_kind, comp_delayed, k_window, window;
    int64_t p, fit, nd_outer, nd_inner, N, T, Ts, L3, Nd, Ns, levels, max_events, law;
    double D, Ti, To, a_lp, current_limit, blowup, encoder, strain_noise, acceleration_noise, K, h;
    const double *pd, *theta_gains, *w2, *w1, *f_row, *A_in, *B_in, *comp, *obs_code, *obs_A, *obs_b, *obs_C,
        *obs_D, *obs_L;
    const double *ref_p, *ref_s, *Th_p, *Th_s, *cmd1, *p0, *p2;
    const double *use_m, *gain, *qp3, *noise, *draws, *sensor_draws, *CF;
    const double *row, *Em, *Es, *Pm, *Ps, *Mm, *Ms;
    double *z, *mode, *Th_e, *th_e, *tip_hist, *force_hist, *sums, *Th_prev, *th_m_prev, *outer_line, *theta_mr,
        *ctl, *inner_line, *pdst, *blow_t, *est_at, *peak_cmd, *saturated, *residual, *xh, *i_prev, *est_err;
    uint8_t *blown;
    double *o_tip, *o_motor, *o_motor_ref, *o_current, *o_estimate, *o_masses, *o_estimated, *o_sensed;
} Loop;

enum { MOVE = 0, FOUR_PHASE = 1, IDENTIFICATION = 2 };
enum { F1, F2, F_PREV, NUM, DEN };

static inline double sgn(double x) { return x > 0 ? 1.0 : (x < 0 ? -1.0 : 0.0); }
/* Python's max(a, b) and min(a, b), which the compiled loop uses: the first argument unless the second
 * is strictly larger (smaller); a NaN first argument is kept. */
static inline double pmax(double a, double b) { return b > a ? b : a; }
static inline double pmin(double a, double b) { return b < a ? b : a; }

/* ---- the friction events of one member (kernels.py's _events, _event_time, _flow_t, _switch) ---- */

typedef struct {
    int d, D, levels;
    double K, h, cf, i;
    const double *row, *Mm, *Ms;         /* this member's: the coupling row, the generators (rows) */
    const double *PmT, *PsT, *MmT, *MsT; /* its binary powers and generators by columns (transposed) */
} Arm1;

typedef double v8 __attribute__((vector_size(64))); /* eight doubles: a 2-mass arm's flow input */
typedef int64_t i8 __attribute__((vector_size(64))); /* eight comparisons of v8s */
typedef double v16 __attribute__((vector_size(128))); /* the flow of an arm of three to six masses */
/* v8 is passed between static functions only, always inlined or within this library: no ABI is crossed
 * (GCC notes the AVX-512 vector's calling convention on narrower builds). */
#pragma GCC diagnostic ignored "-Wpsabi"

/* out[:rows] = A[:rows, :cols]·v from A by columns (AT[c·cols + r] = A[r, c]): each row summed over
 * c = 0, 1, … as kernels.py's _mv sums it (the same bits), all the rows at once: a column is one vector
 * operation, the rows' chains of additions independent. */
static inline void mvt(const double *restrict AT, const double *restrict v, double *restrict out, int rows, int cols) {
    double acc[cols]; /* up to six masses (cols <= 16) the products run in registers: mv8, mv16 */
    for (int r = 0; r < cols; r++) acc[r] = 0.0;
    for (int c = 0; c < cols; c++) {
        const double vc = v[c];
        const double *col = AT + (size_t)c * cols;
        for (int r = 0; r < cols; r++) acc[r] += col[r] * vc;
    }
    for (int r = 0; r < rows; r++) out[r] = acc[r];
}

/* mvt's product with the vector v and the result in registers (D <= 8 in a v8, D <= 16 in a v16): each
 * element of v broadcast from its register, none stored and loaded back between the products of a chain
 * (flow_t's digits, then its Taylor step; event_time's two products). The same products, summed in the
 * same order: the same bits. A column is read as a whole vector, so the lanes past D hold the next
 * column's numbers (the tables' buffer is padded at its end): they never reach lanes below D. Measured on
 * the 2-mass arm: 55.5 → 51.5–52.3 ns a member-step for flow_t's chain, about the same again with
 * event_time's products. */
#define MV_IN_REGISTERS(V, S)                                                                             \
    static inline __attribute__((always_inline)) V mv##S(const double *restrict AT, V v, int D) {        \
        V acc = {0};                                                                                      \
        for (int c = 0; c < D; c++) {                                                                     \
            V col;                                                                                        \
            memcpy(&col, AT + (size_t)c * D, sizeof col);                                                 \
            acc += col * v[c]; /* v[c] from its register: GCC broadcasts it without a store */            \
        }                                                                                                 \
        return acc;                                                                                       \
    }
MV_IN_REGISTERS(v8, 8)
MV_IN_REGISTERS(v16, 16)
#undef MV_IN_REGISTERS

/* The square D × D matrices ``A`` (``count`` of them, one after the other) by columns into ``AT``. */
static void transpose(const double *A, double *AT, int count, int D) {
    for (int m = 0; m < count; m++)
        for (int r = 0; r < D; r++)
            for (int q = 0; q < D; q++) AT[((size_t)m * D + q) * D + r] = A[((size_t)m * D + r) * D + q];
}

/* The levels of a flow over tau in [0, h] and what is left below them: the digits of tau/h (clipped to
 * [0, 1]) as bits L - k of the result, the rest (a fraction of the step) in *rest. */
static inline uint64_t fraction_digits(const Arm1 *a, double tau, double *rest_out) {
    double rest = pmin(pmax(tau / a->h, 0.0), 1.0);
    /* kernels.py takes level k (2^-k of the step) where rest >= 2^-k and then subtracts it, k = 0, 1, …:
     * every subtraction is exact (Sterbenz: 2^-k <= rest < 2^(1-k) there), so the levels taken are the
     * binary digits of rest, and what is left is rest's fraction below 2^-levels, both exact. They are
     * read here from the integer part of rest·2^levels, the set bits from the top down: the same products
     * in the same order (the same bits), without the branch on each digit, a coin toss the predictor
     * loses. A NaN takes no level, as there. */
    const int L = a->levels;
    const double scale = (double)(1ull << L);
    const double scaled = rest * scale; /* exact: a power of two */
    uint64_t digits = scaled >= 1.0 ? (uint64_t)scaled : 0;
    *rest_out = (scaled - (double)digits) / scale; /* exact: the fraction of a double, then a power of two */
    return digits;
}

/* flow_t's arithmetic in registers: from v (the state and the two inputs), the binary powers P of the
 * fraction's digits from the top, then the second-order Taylor step over dl with the generator M (both by
 * columns); the state in lanes 0..d-1. Each lane v[r] + dl·Mv[r] + (0.5·dl·dl)·w[r], as flow_t sums it. */
#define FLOW_IN_REGISTERS(V, S)                                                                           \
    static inline __attribute__((always_inline)) V flow##S(const double *P, const double *M, int L, V v,   \
                                                           uint64_t digits, double dl, int D) {           \
        while (digits) {                                                                                  \
            const int top = 63 - __builtin_clzll(digits); /* bit L - k: level k */                        \
            v = mv##S(P + (size_t)(L - top) * D * D, v, D);                                               \
            digits &= ~(1ull << top);                                                                     \
        }                                                                                                 \
        const V m1 = mv##S(M, v, D), m2 = mv##S(M, m1, D);                                                \
        return v + dl * m1 + 0.5 * dl * dl * m2;                                                          \
    }                                                                                                     \
    /* The flow from z (into out[0..d-1]); with MMv, also event_time's products of the flow's end:        \
     * v = (the flow, i, md·cf), Mv = M·v, MMv = M·Mv, each into 16 doubles. */                           \
    static inline __attribute__((always_inline)) void flows##S(const Arm1 *a, const double *z, double md, \
                                                               double tau, double *out, double *Mv,       \
                                                               double *MMv, int D) {                     \
        const int d = D - 2;                                                                              \
        const double *P = md == 0.0 ? a->PsT : a->PmT, *M = md == 0.0 ? a->MsT : a->MmT;                  \
        double rest;                                                                                      \
        const uint64_t digits = fraction_digits(a, tau, &rest);                                           \
        V v = {0};                                                                                        \
        for (int j = 0; j < d; j++) v[j] = z[j];                                                          \
        v[d] = a->i;                                                                                      \
        v[d + 1] = md * a->cf;                                                                            \
        v = flow##S(P, M, a->levels, v, digits, rest * a->h, D);                                          \
        if (MMv == NULL) {                                                                                \
            double o[S];                                                                                  \
            memcpy(o, &v, sizeof o);                                                                      \
            for (int r = 0; r < d; r++) out[r] = o[r];                                                    \
            return;                                                                                       \
        }                                                                                                 \
        v[d] = a->i;                                                                                      \
        v[d + 1] = md * a->cf;                                                                            \
        const V m1 = mv##S(M, v, D), m2 = mv##S(M, m1, D);                                                \
        memcpy(out, &v, sizeof v);                                                                        \
        memcpy(Mv, &m1, sizeof m1);                                                                       \
        memcpy(MMv, &m2, sizeof m2);                                                                      \
    }
FLOW_IN_REGISTERS(v8, 8)
FLOW_IN_REGISTERS(v16, 16)
#undef FLOW_IN_REGISTERS

/* The flow from z over tau (into out[0..d-1]) and, with MMv, event_time's products (module comment above),
 * in registers for every arm of up to six masses (D <= 16); the 2-mass arm's D a constant. False where
 * the caller computes them with mvt. */
static inline __attribute__((always_inline)) int flows_in_registers(const Arm1 *a, const double *z, double md,
                                                                    double tau, double *out, double *Mv,
                                                                    double *MMv) {
    const int D = a->D;
    if (D == 8)
        flows8(a, z, md, tau, out, Mv, MMv, 8);
    else if (D < 8)
        flows8(a, z, md, tau, out, Mv, MMv, D);
    else if (D <= 16)
        flows16(a, z, md, tau, out, Mv, MMv, D);
    else
        return 0;
    return 1;
}

/* Flow over tau in [0, h] from z in mode md, into out (d): the binary powers, then a second-order
 * Taylor step (kernels.py's _flow_t). */
static void flow_t(const Arm1 *a, const double *z, double md, double tau, double *out) {
    int d = a->d, D = a->D;
    const double *P = md == 0.0 ? a->PsT : a->PmT, *M = md == 0.0 ? a->MsT : a->MmT;
    double rest;
    uint64_t digits = fraction_digits(a, tau, &rest);
    const int L = a->levels;
    if (flows_in_registers(a, z, md, tau, out, NULL, NULL)) return;
    double v[D], w[D], Mv[D];
    for (int j = 0; j < d; j++) v[j] = z[j];
    v[d] = a->i;
    v[d + 1] = md * a->cf;
    while (digits) {
        const int top = 63 - __builtin_clzll(digits); /* bit L - k: level k */
        mvt(P + (size_t)(L - top) * D * D, v, w, D, D);
        for (int r = 0; r < D; r++) v[r] = w[r];
        digits &= ~(1ull << top);
    }
    mvt(M, v, Mv, D, D);
    mvt(M, Mv, w, D - 2, D);
    double dl = rest * a->h;
    for (int r = 0; r < d; r++) out[r] = v[r] + dl * Mv[r] + 0.5 * dl * dl * w[r];
}

static void sw(const Arm1 *a, const double *z, double md, double *g, double *dg) {
    int d = a->d, D = a->D;
    const double *M = md == 0.0 ? a->Ms : a->Mm;
    if (md != 0.0) {
        double w1 = M[1 * D + d] * a->i + M[1 * D + d + 1] * md * a->cf;
        for (int c = 0; c < d; c++) w1 += M[1 * D + c] * z[c];
        *g = z[1];
        *dg = w1;
        return;
    }
    double net = a->K * a->i, dnet = 0.0;
    for (int r = 0; r < d; r++) {
        double acc = M[r * D + d] * a->i + M[r * D + d + 1] * md * a->cf;
        for (int c = 0; c < d; c++) acc += M[r * D + c] * z[c];
        net -= a->row[r] * z[r];
        dnet -= a->row[r] * acc;
    }
    *g = fabs(net) - a->cf;
    *dg = sgn(net) * dnet;
}

#ifdef __AVX512F__
/* Bit l set where sign(h[l]) is s0 (the generic path's ((h < 0) - (h > 0)) == s0): h > 0, h < 0, or h zero
 * or NaN (ordered comparisons are false for NaN, as there). */
static inline __attribute__((always_inline)) uint32_t start_sign_mask(v8 h, int s0) {
    const __m512d x = (__m512d)h, zero = _mm512_setzero_pd();
    if (s0 > 0) return _mm512_cmp_pd_mask(x, zero, _CMP_GT_OQ);
    if (s0 < 0) return _mm512_cmp_pd_mask(x, zero, _CMP_LT_OQ);
    return _mm512_cmp_pd_mask(x, zero, _CMP_EQ_UQ);
}
#endif

static double event_time(const Arm1 *a, const double *z0, const double *z1, double md, double hh, double *ze) {
    int d = a->d, D = a->D;
    const double *MT = md == 0.0 ? a->MsT : a->MmT;
    double g0, d0, g1, d1;
    sw(a, z0, md, &g0, &d0);
    sw(a, z1, md, &g1, &d1);
    const int s0 = (g0 > 0) - (g0 < 0);
    /* kernels.py's _event_time halves [lo, hi] = [0, 1] sixteen times at the cubic Hermite fit's sign:
     * u = (lo + hi)/2, then lo = u where the fit's sign is the start's, else hi = u. After k halvings
     * lo = m 2^-k and hi = (m + 1) 2^-k, so every midpoint is a dyadic number, exact, and the halvings are
     * the bits of m. Here four levels go at once: the fifteen midpoints of the next four, (16m + j)
     * 2^-(k+4) for j = 1..15, are fitted in two vectors (each lane the same operations as the scalar fit,
     * no fused multiply-add), and the path through them is read off their signs. The midpoints the
     * halvings visit and the signs they see are the same, so m, tau0 and every bit after are the same
     * (tests/test_loop_lanes.py). The sixteen dependent fits were a chain of about 40 cycles each, now
     * four (measured: 57.4-61.3 → 53.8-56.3 ns a member-step; three levels at once gave 54.8 → 51.6 in
     * another hour, a quarter less). A select per halving, by a jump or by the bits, was no faster than
     * the chain it sits in. */
    int64_t m = 0;
    double scale = 0.0625; /* 2^-(k+4) */
    const v8 JA = {1, 2, 3, 4, 5, 6, 7, 8}, JB = {9, 10, 11, 12, 13, 14, 15, 0};
    for (int round = 0; round < 4; round++) {
        const v8 ua = ((double)(16 * m) + JA) * scale, ua2 = ua * ua, ua3 = ua2 * ua;
        const v8 ub = ((double)(16 * m) + JB) * scale, ub2 = ub * ub, ub3 = ub2 * ub;
        const v8 ha = (2 * ua3 - 3 * ua2 + 1) * g0 + (ua3 - 2 * ua2 + ua) * hh * d0 + (-2 * ua3 + 3 * ua2) * g1 +
                      (ua3 - ua2) * hh * d1;
        const v8 hb = (2 * ub3 - 3 * ub2 + 1) * g0 + (ub3 - 2 * ub2 + ub) * hh * d0 + (-2 * ub3 + 3 * ub2) * g1 +
                      (ub3 - ub2) * hh * d1;
#ifdef __AVX512F__ /* the comparisons as a mask of bits, the path read off it by shifts (3.5 % of the loop) */
        const uint32_t bits = start_sign_mask(ha, s0) | start_sign_mask(hb, s0) << 8; /* bit j - 1: midpoint j */
        const int64_t b1 = (bits >> 7) & 1;                           /* j = 8: the next level's midpoint */
        const int64_t b2 = (bits >> (8 * b1 + 3)) & 1;                /* j = 4 or 12 */
        const int64_t b3 = (bits >> (8 * b1 + 4 * b2 + 1)) & 1;       /* j = 2, 6, 10 or 14 */
        const int64_t b4 = (bits >> (8 * b1 + 4 * b2 + 2 * b3)) & 1;  /* j odd */
#else
        int64_t same[16]; /* lane j - 1: -1 where the fit at midpoint j has the start's sign */
        const i8 sa = ((ha < 0) - (ha > 0)) == s0, sb = ((hb < 0) - (hb > 0)) == s0; /* -1 where true */
        memcpy(same, &sa, sizeof sa);
        memcpy(same + 8, &sb, sizeof sb);
        const int64_t b1 = -same[7];                           /* j = 8: the next level's midpoint */
        const int64_t b2 = -same[8 * b1 + 3];                  /* j = 4 or 12 */
        const int64_t b3 = -same[8 * b1 + 4 * b2 + 1];         /* j = 2, 6, 10 or 14 */
        const int64_t b4 = -same[8 * b1 + 4 * b2 + 2 * b3];    /* j odd */
#endif
        m = 16 * m + 8 * b1 + 4 * b2 + 2 * b3 + b4;
        scale *= 0.0625;
    }
    double tau0 = (double)(2 * m + 1) * (8.0 * scale) * hh; /* (lo + hi)/2 after sixteen: (2m + 1) 2^-17 */
    double v[D > 16 ? D : 16], Mv[D > 16 ? D : 16], MMv[D > 16 ? D : 16];
    if (!flows_in_registers(a, z0, md, tau0, v, Mv, MMv)) {
        flow_t(a, z0, md, tau0, v);
        v[d] = a->i;
        v[d + 1] = md * a->cf;
        mvt(MT, v, Mv, D, D);
        mvt(MT, Mv, MMv, D - 2, D);
    }
    double dl = 0.0;
    for (int it = 0; it < 2; it++) {
        for (int r = 0; r < d; r++) ze[r] = v[r] + dl * Mv[r] + 0.5 * dl * dl * MMv[r];
        double g, dg;
        sw(a, ze, md, &g, &dg);
        double step = fabs(dg) > 0 ? g / dg : 0.0;
        dl = pmin(pmax(tau0 + dl - step, 0.0), hh) - tau0;
    }
    double tau = tau0 + dl;
    if (fabs(dl) > hh * 0x1p-10) {
        flow_t(a, z0, md, tau, ze);
        return tau;
    }
    for (int r = 0; r < d; r++) ze[r] = v[r] + dl * Mv[r] + 0.5 * dl * dl * MMv[r];
    return tau;
}

/* The events of a step from z0 whose flow z1 crossed a switching surface; z1 becomes the step's end. */
static double events(const Arm1 *a, const double *zstart, double *z1, double md, int max_events) {
    int d = a->d;
    double z0[d], ze[d];
    for (int j = 0; j < d; j++) z0[j] = zstart[j];
    double rem = a->h;
    for (int it = 0; it < max_events; it++) {
        double net1 = a->K * a->i;
        for (int j = 0; j < d; j++) net1 -= a->row[j] * z1[j];
        int crossed = md != 0.0 && md * z1[1] < 0.0;
        int breakaway = md == 0.0 && fabs(net1) > a->cf;
        if (!(crossed || breakaway)) break;
        double tau = event_time(a, z0, z1, md, rem, ze);
        if (md != 0.0) ze[1] = 0.0;
        double net_e = a->K * a->i;
        for (int j = 0; j < d; j++) net_e -= a->row[j] * ze[j];
        double nw = md != 0.0 ? (fabs(net_e) > a->cf ? sgn(net_e) : 0.0) : sgn(net_e);
        rem = rem - tau;
        for (int j = 0; j < d; j++) z0[j] = ze[j];
        flow_t(a, ze, nw, rem, z1);
        md = nw;
    }
    if (md != 0.0 && md * z1[1] < 0.0) {
        z1[1] = 0.0;
        md = 0.0;
    }
    return md;
}

/* ---- the loop ---- */

static inline double encoder(double x, double q) { return q > 0.0 ? q * floor(x / q + 0.5) : x; }

/* Copy lane l's state between the batch (member b) and the group's lanes (to_lanes: batch -> lanes). */
#define MOVE1(dst, src) (to_lanes ? ((dst) = (src)) : ((src) = (dst)))

typedef struct {
    int n, d, fit, nd_o, nd_i, dx; /* the widths of a member's state (STATE_ROWS) */
} Dims;

/* The group's state, lanes innermost: one W-wide row per scalar of a member's state. */
#define STATE_ROWS(x)                                                                                     \
    x(z, dm.d) x(mode, 1) x(Th_e, dm.n) x(th_e, 1) x(tip_hist, dm.fit) x(force_hist, dm.fit) x(sums, 5)   \
        x(Th_prev, dm.n) x(th_m_prev, 1) x(outer_line, dm.nd_o) x(theta_mr, 1) x(ctl, 2)                  \
            x(inner_line, dm.nd_i) x(pdst, 2) x(blow_t, 1) x(est_at, 1) x(peak_cmd, 1) x(saturated, 1)    \
                x(residual, 8) x(xh, dm.dx) x(i_prev, 1) x(est_err, 1)

static void move_lane(const Loop *c, const Dims dm, double *lanes, int l, int64_t b, int to_lanes) {
    double *at = lanes;
#define X(name, width)                                                                                    \
    for (int j = 0; j < (width); j++) MOVE1(at[(size_t)j * W + l], c->name[b * (width) + j]);            \
    at += (size_t)(width)*W;
    STATE_ROWS(X)
#undef X
}

static size_t state_rows(const Dims dm) {
    size_t r = 0;
#define X(name, width) r += (size_t)(width);
    STATE_ROWS(X)
#undef X
    return r;
}

/* The size of the record the caller fills (loop_lanes.py checks it against its own before the first run). */
int64_t wb_loop_size(void) { return (int64_t)sizeof(Loop); }

/* Advance members b0..b1-1 over steps k0..k1-1 (kernels.py's run_members: pre_first, pre_end the same). */
int wb_run(const Loop *c, int64_t b0, int64_t b1, int64_t k0, int64_t k1, int pre_first, int pre_end) {
    const int n = (int)c->n, d = 2 + 2 * n, D = d + 2, fit = (int)c->fit, p = (int)c->p;
    const int nd_o = (int)c->nd_outer, nd_i = (int)c->nd_inner, observer = p > 0;
    const Dims dm = {n, d, fit, nd_o, nd_i, observer ? d : 0};
    const double *cp = c->comp;
    const double lim = c->current_limit;
    const size_t rows = state_rows(dm);
    double lanes[rows * W];
    double Em[d][D][W], Es[d][D][W], row[d][W], CF[W], use_m[W], gain[2 * n + 1][W], noise[W];
    double Mrs[D][W], Mrm[D][W]; /* the tip acceleration's row of each mode's generator (the filter's sensor) */
    double Th_f[n][W], vel[n][W], zc[d][W], z1[d][W], zu[D][W];
    int64_t bl[W];
    int alive[W], transposed[W];
    /* each lane's binary powers and generators of both modes by columns, for its events */
    const int lev = (int)c->levels;
    const size_t per_lane = (size_t)(2 * (lev + 1) + 2) * D * D;
    /* padded by 16 zeros: mv8 and mv16 read a column of a lane's last matrix as a whole vector */
    double *tables = calloc(W * per_lane + 16, sizeof(double));
    if (tables == NULL) return -1;
    for (int64_t g = b0; g < b1; g += W) {
        const int nl = (int)(b1 - g < W ? b1 - g : W);
        int any = 0;
        LANES {
            bl[l] = g + (l < nl ? l : nl - 1);
            alive[l] = l < nl && !c->blown[bl[l]];
            any |= alive[l];
            const int64_t b = bl[l];
            move_lane(c, dm, lanes, l, b, 1);
            for (int r = 0; r < d; r++)
                for (int q = 0; q < D; q++) {
                    Em[r][q][l] = c->Em[(b * D + r) * D + q]; /* (B, d+2, d+2): the flow's first d rows */
                    Es[r][q][l] = c->Es[(b * D + r) * D + q];
                }
            for (int j = 0; j < d; j++) row[j][l] = c->row[b * d + j];
            for (int q = 0; q < D; q++) {
                Mrs[q][l] = c->Ms[(b * D + 1 + 2 * n) * D + q];
                Mrm[q][l] = c->Mm[(b * D + 1 + 2 * n) * D + q];
            }
            CF[l] = c->CF[b];
            use_m[l] = c->use_m[b];
            noise[l] = c->noise[b];
            for (int j = 0; j < 2 * n; j++) gain[j][l] = c->gain[b * 2 * n + j];
            transposed[l] = 0; /* at the lane's first event (a member without friction has none) */
        }
        if (!any) continue;
        /* the lanes' state rows, named as the batch's fields */
        double *at = lanes;
#define X(name, width)                                                                                    \
    double(*name)[W] = (double(*)[W])at;                                                                  \
    at += (size_t)(width)*W;
        STATE_ROWS(X)
#undef X
        int64_t phase = k0 % c->ko, pos = k0 % fit;
        for (int64_t k = k0; k < k1 + (pre_end ? 1 : 0); k++) {
            int live = 0;
            LANES live |= alive[l];
            if (!live) break;
            if (k > k0 || pre_first) { /* pre: sensors and the estimator */
                if (observer) {
                    for (int j = 0; j < n; j++) LANES Th_f[j][l] = xh[2 + j][l];
                } else if (c->Nd) {
                    for (int j = 0; j < n; j++)
                        LANES Th_f[j][l] = z[2 + j][l] + noise[l] * c->draws[(bl[l] * c->Nd + k) * n + j];
                } else {
                    for (int j = 0; j < n; j++) LANES Th_f[j][l] = z[2 + j][l] + 0.0;
                }
                const double a = c->a_lp;
                double th_m[W];
                LANES th_m[l] = encoder(z[0][l], c->encoder);
                if (a > 0.0 && k > 0) {
                    for (int j = 0; j < n; j++) LANES Th_e[j][l] = a * Th_e[j][l] + (1 - a) * Th_f[j][l];
                    LANES th_e[0][l] = a * th_e[0][l] + (1 - a) * th_m[l];
                } else {
                    for (int j = 0; j < n; j++) LANES Th_e[j][l] = Th_f[j][l];
                    LANES th_e[0][l] = th_m[l];
                }
                double force[W], tip[W];
                LANES force[l] = c->f_row[n] * th_e[0][l];
                for (int j = 0; j < n; j++) LANES force[l] += c->f_row[j] * Th_e[j][l];
                LANES tip[l] = Th_e[n - 1][l];
                /* the estimator (kernels.py's estimator_member_update): count = k, column pos */
                const double T = c->Ti;
                LANES {
                    tip_hist[pos][l] = tip[l];
                    force_hist[pos][l] = force[l];
                }
                if (k) LANES {
                        double f1_old = sums[F1][l];
                        sums[F1][l] = f1_old + 0.5 * T * (sums[F_PREV][l] + force[l]);
                        sums[F2][l] = sums[F2][l] + 0.5 * T * (f1_old + sums[F1][l]);
                    }
                LANES sums[F_PREV][l] = force[l];
                if (k + 1 >= fit) {
                    const int cc = fit / 2;
                    const int old = pos + 1 < fit ? (int)pos + 1 : 0;
                    const int mid = old + cc < fit ? old + cc : old + cc - fit;
                    if (c->est_kind == 0) {
                        double acc[W] = {0};
                        int col = old;
                        for (int j = 0; j < fit; j++) {
                            LANES acc[l] += c->w2[j] * tip_hist[col][l];
                            col = col + 1 < fit ? col + 1 : 0;
                        }
                        LANES {
                            double fc = force_hist[mid][l];
                            sums[NUM][l] += fc * acc[l];
                            sums[DEN][l] += acc[l] * acc[l];
                        }
                    } else if (c->est_kind == 1) {
                        double v[W] = {0}, tail[W] = {0};
                        int col = old;
                        for (int j = 0; j < fit; j++) {
                            LANES v[l] += c->w1[j] * tip_hist[col][l];
                            col = col + 1 < fit ? col + 1 : 0;
                        }
                        col = mid;
                        for (int j = cc; j < fit; j++) {
                            LANES tail[l] += force_hist[col][l];
                            col = col + 1 < fit ? col + 1 : 0;
                        }
                        LANES {
                            double tl = T * (tail[l] - 0.5 * (force_hist[mid][l] + force_hist[pos][l]));
                            double F1c = sums[F1][l] - tl;
                            sums[NUM][l] += F1c * v[l];
                            sums[DEN][l] += v[l] * v[l];
                        }
                    }
                }
                if (c->est_kind == 2) LANES {
                        sums[NUM][l] += sums[F2][l] * tip[l];
                        sums[DEN][l] += tip[l] * tip[l];
                    }
                if (k == c->k_est)
                    LANES est_at[0][l] = sums[DEN][l] > 0 ? sums[NUM][l] / sums[DEN][l] : NAN;
                if (c->T)
                    LANES if (alive[l]) c->o_estimate[bl[l] * c->T + k] =
                        sums[DEN][l] > 0 ? sums[NUM][l] / sums[DEN][l] : NAN;
            }
            if (k == k1) break;
            /* post: controllers, amplifier, arm */
            double th_m[W];
            if (c->Nd) {
                for (int j = 0; j < n; j++)
                    LANES Th_f[j][l] = z[2 + j][l] + noise[l] * c->draws[(bl[l] * c->Nd + k) * n + j];
            } else {
                for (int j = 0; j < n; j++) LANES Th_f[j][l] = z[2 + j][l] + 0.0;
            }
            LANES th_m[l] = encoder(z[0][l], c->encoder);
            if (observer) { /* the Kalman filter's estimate (kernels.py's _observe) */
                double innov[p][W];
                for (int r = 0; r < p; r++) {
                    const double code = c->obs_code[r];
                    double y[W];
                    if (code == 0.0) {
                        LANES y[l] = th_m[l];
                    } else if (code == 2.0) {
                        LANES y[l] = 0.0;
                        for (int j = 0; j < d; j++) LANES y[l] += row[j][l] * z[j][l];
                        if (c->Ns) LANES y[l] += c->strain_noise * c->sensor_draws[(bl[l] * c->Ns + k) * 2 + 0];
                    } else {
                        LANES {
                            const int stuck = mode[0][l] == 0.0 && CF[l] > 0.0;
                            const double ip = i_prev[0][l];
                            double acc;
                            if (stuck) {
                                acc = Mrs[d][l] * ip;
                                for (int j = 0; j < d; j++) acc += Mrs[j][l] * z[j][l];
                            } else {
                                acc = Mrm[d][l] * ip + Mrm[d + 1][l] * mode[0][l] * CF[l];
                                for (int j = 0; j < d; j++) acc += Mrm[j][l] * z[j][l];
                            }
                            y[l] = acc;
                        }
                        if (c->Ns)
                            LANES y[l] += c->acceleration_noise * c->sensor_draws[(bl[l] * c->Ns + k) * 2 + 1];
                    }
                    if (c->Ts)
                        LANES if (alive[l]) c->o_sensed[(bl[l] * c->Ts + k) * p + r] = y[l];
                    LANES {
                        double acc = y[l] - c->obs_D[r] * i_prev[0][l];
                        for (int j = 0; j < d; j++) acc -= c->obs_C[r * d + j] * xh[j][l];
                        innov[r][l] = acc;
                    }
                }
                for (int j = 0; j < d; j++) LANES {
                        double acc = xh[j][l];
                        for (int r = 0; r < p; r++) acc += c->obs_L[j * p + r] * innov[r][l];
                        zc[j][l] = acc;
                    }
                for (int j = 0; j < n; j++) LANES {
                        Th_f[j][l] = zc[2 + j][l];
                        vel[j][l] = zc[2 + n + j][l];
                    }
                LANES {
                    double err = fabs(zc[1 + n][l] - z[1 + n][l]);
                    if (err > est_err[0][l]) est_err[0][l] = err;
                }
            }
            if (phase == 0) { /* the tip controller (kernels.py's _outer) */
                const int64_t kl = k + c->lead;
                double cmd[W];
                if (!observer)
                    for (int j = 0; j < n; j++) LANES vel[j][l] = k > 0 ? (Th_f[j][l] - Th_prev[j][l]) / c->To : 0.0;
                for (int j = 0; j < n; j++) LANES Th_prev[j][l] = Th_f[j][l];
                if (c->experiment == IDENTIFICATION) {
                    LANES cmd[l] = c->cmd1[kl];
                } else if (c->minphase) {
                    const double K = c->pd[0], z0 = c->pd[1], zp = c->pd[2], eta = c->pd[3];
                    LANES {
                        double e = c->p0[k] - Th_f[n - 1][l];
                        double y = k > 0 ? K * e - K * z0 * pdst[0][l] + zp * pdst[1][l] : K * e;
                        pdst[0][l] = e;
                        pdst[1][l] = y;
                        double v = eta * (use_m[l] * (c->p2[kl] + y));
                        for (int j = 0; j < n; j++) v += Th_f[j][l] * c->theta_gains[j];
                        cmd[l] = v;
                    }
                } else if (c->experiment == FOUR_PHASE) {
                    if (k < c->k_est) {
                        LANES cmd[l] = c->cmd1[kl];
                    } else if (k < c->k2) {
                        LANES {
                            double v = 0.0;
                            for (int j = 0; j < n; j++) v -= gain[j][l] * Th_f[j][l] + gain[n + j][l] * vel[j][l];
                            cmd[l] = v;
                        }
                    } else if (k < c->k3) {
                        const int64_t i = kl - c->k2;
                        if (c->L3 == 0) {
                            LANES cmd[l] = c->ref_p[i] + use_m[l] * c->ref_s[i];
                        } else {
                            const int64_t q = i / c->ko;
                            LANES cmd[l] = q < c->L3 ? c->qp3[bl[l] * c->L3 + q] : c->D;
                        }
                    } else {
                        LANES {
                            double v = c->D;
                            for (int j = 0; j < n; j++)
                                v += gain[j][l] * (c->D - Th_f[j][l]) - gain[n + j][l] * vel[j][l];
                            cmd[l] = v;
                        }
                    }
                } else { /* a move: feedforward (21) and Λ(x_r − x̂) */
                    const int64_t kp = kl - c->ko > 0 ? kl - c->ko : 0;
                    LANES {
                        const double m = use_m[l];
                        double v = c->ref_p[kl] + m * c->ref_s[kl];
                        for (int j = 0; j < n; j++) {
                            double r = c->Th_p[kl * n + j] + m * c->Th_s[kl * n + j];
                            double r_prev = c->Th_p[kp * n + j] + m * c->Th_s[kp * n + j];
                            v += gain[j][l] * (r - Th_f[j][l]) + gain[n + j][l] * ((r - r_prev) / c->To - vel[j][l]);
                        }
                        cmd[l] = v;
                    }
                }
                if (nd_o) {
                    LANES {
                        theta_mr[0][l] = outer_line[0][l];
                        for (int j = 0; j < nd_o - 1; j++) outer_line[j][l] = outer_line[j + 1][l];
                        outer_line[nd_o - 1][l] = cmd[l];
                    }
                } else {
                    LANES theta_mr[0][l] = cmd[l];
                }
            }
            /* the compensation (4), the inner loop of Fig. 3, its delay, the amplifier */
            double current[W], sg[W];
            LANES {
                double w_hat = (th_m[l] - th_m_prev[0][l]) / c->Ti;
                th_m_prev[0][l] = th_m[l];
                double s = (w_hat > 0) * 1.0 - (w_hat < 0) * 1.0;
                if (c->law == 1) {
                    s = s * (fabs(w_hat) > cp[n + 4]);
                } else if (c->law == 3) {
                    double x = (theta_mr[0][l] - th_m[l]) / cp[n + 5];
                    double near = 0.5 * (fabs(x + 1.0) - fabs(x - 1.0));
                    double moving = fabs(w_hat) > cp[n + 4];
                    s = s * moving + near * (1.0 - moving);
                } else if (c->law != 0) {
                    double x = w_hat / cp[n + 4];
                    s = 0.5 * (fabs(x + 1.0) - fabs(x - 1.0));
                }
                sg[l] = s;
            }
            double icv[W];
            LANES icv[l] = cp[n] * th_m[l] + cp[n + 1] * sg[l];
            for (int j = 0; j < n; j++) LANES icv[l] += Th_f[j][l] * cp[j];
            LANES {
                const double ic = icv[l];
                double e = theta_mr[0][l] - (c->B_in[0] * th_m[l] + c->B_in[1] * ctl[0][l]);
                double v = c->A_in[0] * e + c->A_in[1] * ctl[1][l];
                ctl[0][l] = th_m[l];
                ctl[1][l] = e;
                if (c->comp_delayed) v = v + ic / cp[n + 2];
                if (nd_i) {
                    double vd = inner_line[0][l];
                    for (int j = 0; j < nd_i - 1; j++) inner_line[j][l] = inner_line[j + 1][l];
                    inner_line[nd_i - 1][l] = v;
                    v = vd;
                }
                double i_cmd = c->comp_delayed ? v : v + ic / cp[n + 2];
                if (fabs(i_cmd) > peak_cmd[0][l]) peak_cmd[0][l] = fabs(i_cmd);
                if (fabs(i_cmd) > lim) saturated[0][l] += 1;
                current[l] = pmin(pmax(i_cmd, -lim), lim);
            }
            if (observer) { /* the filter's prediction (kernels.py's _predict) */
                LANES {
                    double u = current[l] - cp[n + 1] * sg[l] / cp[n + 2];
                    for (int r = 0; r < d; r++) {
                        double acc = c->obs_b[r] * u;
                        for (int q = 0; q < d; q++) acc += c->obs_A[r * d + q] * zc[q][l];
                        xh[r][l] = acc;
                    }
                    i_prev[0][l] = current[l];
                }
            }
            if (k >= c->k_window) {
                const int w = k < c->k_window + c->window ? 0 : 4;
                LANES {
                    if (th_m[l] < residual[w][l]) residual[w][l] = th_m[l];
                    if (th_m[l] > residual[w + 1][l]) residual[w + 1][l] = th_m[l];
                    if (current[l] < residual[w + 2][l]) residual[w + 2][l] = current[l];
                    if (current[l] > residual[w + 3][l]) residual[w + 3][l] = current[l];
                }
            }
            LANES if (alive[l]) c->o_tip[bl[l] * c->N + k] = z[1 + n][l];
            if (c->T)
                LANES if (alive[l]) {
                        const int64_t b = bl[l];
                        c->o_motor[b * c->T + k] = th_m[l];
                        c->o_motor_ref[b * c->T + k] = theta_mr[0][l];
                        c->o_current[b * c->T + k] = current[l];
                        for (int j = 0; j < n; j++) {
                            c->o_masses[(b * c->T + k) * n + j] = z[2 + j][l];
                            c->o_estimated[(b * c->T + k) * n + j] = Th_f[j][l];
                        }
                    }
            /* the arm over the step (kernels.py's arm_member_step): the mode at the start, the exact flow of
             * its mode, then a lane whose flow crossed a switching surface takes its events */
            /* (the lanes' loops innermost, so that each is one vector operation; a lane's sums keep their order) */
            double md[W], net[W];
            int stuck = 0, moving = 0;
            LANES net[l] = c->K * current[l];
            for (int j = 0; j < d; j++) LANES net[l] -= row[j][l] * z[j][l];
            LANES {
                double m = mode[0][l];
                if (m == 0.0 && fabs(net[l]) > CF[l]) m = sgn(net[l]);
                if (!(CF[l] > 0.0)) m = 1.0;
                md[l] = m;
            }
            LANES {
                stuck |= md[l] == 0.0;
                moving |= md[l] != 0.0;
            }
            for (int j = 0; j < d; j++) LANES zu[j][l] = z[j][l];
            LANES {
                zu[d][l] = current[l];
                zu[d + 1][l] = md[l] * CF[l];
            }
            if (moving)
                for (int r = 0; r < d; r++) {
                    double acc[W] = {0};
                    for (int q = 0; q < D; q++) LANES acc[l] += Em[r][q][l] * zu[q][l];
                    LANES z1[r][l] = acc[l];
                }
            if (stuck)
                for (int r = 0; r < d; r++) {
                    double acc[W] = {0};
                    for (int q = 0; q < D; q++) LANES acc[l] += Es[r][q][l] * zu[q][l];
                    LANES if (md[l] == 0.0) z1[r][l] = acc[l];
                }
            int event[W], any_event = 0;
            LANES net[l] = c->K * current[l];
            for (int j = 0; j < d; j++) LANES net[l] -= row[j][l] * z1[j][l];
            LANES event[l] = CF[l] > 0.0 && ((md[l] != 0.0 && md[l] * z1[1][l] < 0.0) ||
                                             (md[l] == 0.0 && fabs(net[l]) > CF[l]));
            LANES any_event |= event[l] & alive[l];
            if (any_event)
                LANES if (event[l] && alive[l]) {
                        const int64_t b = bl[l];
                        double *T = tables + (size_t)l * per_lane;
                        if (!transposed[l]) {
                            const size_t pw = (size_t)(lev + 1) * D * D;
                            transpose(c->Pm + b * pw, T, lev + 1, D);
                            transpose(c->Ps + b * pw, T + pw, lev + 1, D);
                            transpose(c->Mm + (size_t)b * D * D, T + 2 * pw, 1, D);
                            transpose(c->Ms + (size_t)b * D * D, T + 2 * pw + (size_t)D * D, 1, D);
                            transposed[l] = 1;
                        }
                        Arm1 a = {d, D, lev, c->K, c->h, CF[l], current[l], c->row + b * d,
                                  c->Mm + (size_t)b * D * D, c->Ms + (size_t)b * D * D,
                                  T, T + (size_t)(lev + 1) * D * D, T + (size_t)2 * (lev + 1) * D * D,
                                  T + (size_t)(2 * lev + 3) * D * D};
                        double zs[d], ze[d];
                        for (int j = 0; j < d; j++) {
                            zs[j] = z[j][l];
                            ze[j] = z1[j][l];
                        }
                        md[l] = events(&a, zs, ze, md[l], (int)c->max_events);
                        for (int j = 0; j < d; j++) z1[j][l] = ze[j];
                    }
            /* kernels.py's test: max_j |z_j| (NaN if one is) not <= blowup, that is some |z_j| not <= blowup */
            int inside[W];
            LANES inside[l] = 1;
            for (int j = 0; j < d; j++) LANES inside[l] &= fabs(z1[j][l]) <= c->blowup;
            LANES {
                if (alive[l] && !inside[l]) { /* blown: frozen at this step, z not advanced */
                    blow_t[0][l] = (k + 1) * c->Ti;
                    c->blown[bl[l]] = 1;
                    move_lane(c, dm, lanes, l, bl[l], 0);
                    alive[l] = 0;
                }
            }
            LANES mode[0][l] = md[l];
            for (int j = 0; j < d; j++) LANES z[j][l] = z1[j][l];
            phase = phase + 1 < c->ko ? phase + 1 : 0;
            pos = pos + 1 < fit ? pos + 1 : 0;
        }
        LANES if (alive[l]) move_lane(c, dm, lanes, l, bl[l], 0);
    }
    free(tables);
    return 0;
}
