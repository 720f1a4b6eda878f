/* A batch's figures from its tip traces (workbench/sim/scenario.py's _tip_figures), member by member, in
 * one read of each trace instead of numpy's dozen passes over (members, steps) temporaries.
 *
 * The arithmetic is numpy's, operation for operation (no fused multiply-add, -ffp-contract=off): the
 * same bits as scenario.py's numpy path (tests/test_engine.py compares them on shipped scenarios and on
 * traces with NaN, inf and empty windows). NaN rules are numpy's: nanmax skips a NaN (all NaN: NaN),
 * ptp's max and min propagate one, np.clip propagates one, and metrics.py's settling time, overshoot
 * and rise time read a non-finite sample as outside the band / +inf / never above a level.
 *
 * For member b, y = tip[b, :] (N samples), r = tip_ref, e_k = |y_k - r_k|, t_k = k·Ti - k_step·Ti:
 *   out[b, 0]  nanmax e over the last quarter [N-q, N), q = N/4        ("last")
 *   out[b, 1]  nanmax e over the quarter before, [N-2q, N-q)           ("prev")
 *   out[b, 2]  nanmax e over [k_eval, N)                               (max_tip_error)
 *   out[b, 3]  e_{N-1}                                                 (final_tip_error)
 *   out[b, 4]  settling time into 1 % of |D - y0| around D, from k_step (metrics.settling_time)
 *   out[b, 5]  overshoot past D as a fraction of D - y0, from k_step   (metrics.overshoot)
 *   out[b, 6]  10-90 % rise time from k_step                           (metrics.rise_time)
 *   out[b, 7]  ptp y over the last window [N-W, N) (0 when W = 0)      (residual_tip_pp)
 *   out[b, 8]  nanmax e over the last window (e_{N-1} when W = 0)      (residual_tip_error)
 *   out[b, 9]  ptp y over the window before, [N-2W, N-W)               (the limit cycle's test)
 */
#include <math.h>
#include <stdint.h>

enum { FIGURES = 10 };

/* nanmax of |y_k - r_k| over [a, z): NaN skipped (the comparison is false), NaN when every one is. Four
 * running maxima (the comparisons' chains are independent), merged at the end: a maximum's value does not
 * depend on the order it is taken in. */
static double nanmax_err(const double *y, const double *r, int64_t a, int64_t z) {
    double m[4] = {-INFINITY, -INFINITY, -INFINITY, -INFINITY};
    int64_t k = a;
    for (; k + 4 <= z; k += 4)
        for (int j = 0; j < 4; j++) {
            const double v = fabs(y[k + j] - r[k + j]);
            m[j] = v > m[j] ? v : m[j];
        }
    for (; k < z; k++) {
        const double v = fabs(y[k] - r[k]);
        m[0] = v > m[0] ? v : m[0];
    }
    for (int j = 1; j < 4; j++) m[0] = m[j] > m[0] ? m[j] : m[0];
    return m[0] == -INFINITY ? NAN : m[0]; /* |x| is never -inf: -inf means no number was seen */
}

/* max - min of y over [a, z), NaN if any sample is (numpy's max and min propagate it). */
static double ptp(const double *y, int64_t a, int64_t z) {
    double hi[4] = {-INFINITY, -INFINITY, -INFINITY, -INFINITY}, lo[4] = {INFINITY, INFINITY, INFINITY, INFINITY};
    int nan = 0;
    int64_t k = a;
    for (; k + 4 <= z; k += 4)
        for (int j = 0; j < 4; j++) {
            const double v = y[k + j];
            nan |= v != v;
            hi[j] = v > hi[j] ? v : hi[j];
            lo[j] = v < lo[j] ? v : lo[j];
        }
    for (; k < z; k++) {
        const double v = y[k];
        nan |= v != v;
        hi[0] = v > hi[0] ? v : hi[0];
        lo[0] = v < lo[0] ? v : lo[0];
    }
    for (int j = 1; j < 4; j++) {
        hi[0] = hi[j] > hi[0] ? hi[j] : hi[0];
        lo[0] = lo[j] < lo[0] ? lo[j] : lo[0];
    }
    return nan ? NAN : hi[0] - lo[0];
}

static inline double clip01(double w) { return w < 0.0 ? 0.0 : (w > 1.0 ? 1.0 : w); } /* NaN stays NaN */

static inline double t_at(int64_t k, int64_t k_step, double Ti) { return (double)k * Ti - (double)k_step * Ti; }

/* metrics.settling_time over y[k_step:] */
static double settling(const double *y, int64_t N, int64_t k_step, double Ti, double D, double y0) {
    const double scale = fabs(D - y0), band = 0.01 * scale;
    int64_t last = -1;
    double d0 = 0.0;
    for (int64_t k = N - 1; k >= k_step; k--) {
        double dev = fabs(y[k] - D) - band;
        if (!isfinite(dev)) dev = INFINITY;
        if (dev > 0) {
            last = k;
            d0 = dev;
            break;
        }
    }
    if (last < 0) return N > k_step ? t_at(k_step, k_step, Ti) : 0.0;
    if (last == N - 1) return INFINITY;
    double d1 = fabs(y[last + 1] - D) - band; /* inside the band: finite */
    const double frac = isfinite(d0) && d0 - d1 > 0 ? d0 / (d0 - d1) : 1.0;
    const double t0 = t_at(last, k_step, Ti), t1 = t_at(last + 1, k_step, Ti);
    return t0 + clip01(frac) * (t1 - t0);
}

/* metrics._first_crossing of frac = (y - y0)/(D - y0) over y[k_step:] */
static double crossing(const double *y, int64_t N, int64_t k_step, double Ti, double D, double y0, double level) {
    const double step = D - y0;
    for (int64_t k = k_step; k < N; k++) {
        const double f1 = (y[k] - y0) / step;
        if (isfinite(f1) && f1 >= level) {
            if (k == k_step) return t_at(k_step, k_step, Ti);
            const double f0 = (y[k - 1] - y0) / step;
            const double w = f1 != f0 ? (level - f0) / (f1 - f0) : 1.0;
            const double t0 = t_at(k - 1, k_step, Ti), t1 = t_at(k, k_step, Ti);
            return t0 + clip01(w) * (t1 - t0);
        }
    }
    return INFINITY;
}

/* metrics.overshoot over y[k_step:]: max (y - D)/(D - y0), a non-finite ratio counting as +inf, then
 * max(0, ·). A correctly rounded division by a fixed number is monotone, so the largest quotient is the
 * quotient of the largest difference (of the smallest, for a negative step): one division, the same bits.
 * Any non-finite difference, or a zero step, makes a ratio non-finite: +inf. */
static double overshoot(const double *y, int64_t N, int64_t k_step, double D, double y0) {
    const double step = D - y0, sign = step < 0.0 ? -1.0 : 1.0; /* -x is exact: the extreme by one max */
    double m[4] = {-INFINITY, -INFINITY, -INFINITY, -INFINITY};
    int bad = !(step != 0.0) || !isfinite(step);
    int64_t k = k_step;
    for (; k + 4 <= N; k += 4)
        for (int j = 0; j < 4; j++) {
            const double d = sign * (y[k + j] - D);
            bad |= !isfinite(d);
            m[j] = d > m[j] ? d : m[j];
        }
    for (; k < N; k++) {
        const double d = sign * (y[k] - D);
        bad |= !isfinite(d);
        m[0] = d > m[0] ? d : m[0];
    }
    for (int j = 1; j < 4; j++) m[0] = m[j] > m[0] ? m[j] : m[0];
    const double rel = (sign * m[0]) / step;
    if (bad || !isfinite(rel)) return INFINITY;
    return rel > 0.0 ? rel : 0.0; /* np.maximum(0.0, max) */
}

/* tip (B, N), tip_ref (N) in; out (B, FIGURES). Returns 0; -1 for sizes the figures have no meaning for. */
int wb_figures(int64_t B, int64_t N, const double *tip, const double *ref, int64_t k_eval, int64_t k_step, double Ti,
               double D, double y0, int64_t W, double *out) {
    const int64_t q = N / 4;
    if (q < 1 || k_eval < 0 || k_eval >= N || k_step < 0 || k_step >= N || W < 0 || 2 * W > N) return -1;
    for (int64_t b = 0; b < B; b++) {
        const double *y = tip + b * N;
        double *o = out + b * FIGURES;
        o[0] = nanmax_err(y, ref, N - q, N);
        o[1] = nanmax_err(y, ref, N - 2 * q, N - q);
        o[2] = nanmax_err(y, ref, k_eval, N);
        o[3] = fabs(y[N - 1] - ref[N - 1]);
        o[4] = settling(y, N, k_step, Ti, D, y0);
        o[5] = overshoot(y, N, k_step, D, y0);
        o[6] = crossing(y, N, k_step, Ti, D, y0, 0.9) - crossing(y, N, k_step, Ti, D, y0, 0.1);
        o[7] = W ? ptp(y, N - W, N) : 0.0;
        o[8] = W ? nanmax_err(y, ref, N - W, N) : o[3];
        o[9] = W ? ptp(y, N - 2 * W, N - W) : 0.0;
    }
    return 0;
}
