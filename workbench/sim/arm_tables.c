/* The arm's flow tables (workbench/sim/arm.py's arm_batch), member by member: the same algorithm as
 * arm.py's numpy code, without its per-matrix calls into BLAS.
 *
 * For each of B members, from its augmented generators Mm (moving) and Ms (stuck), D × D each:
 *   P[k] = expm(M·h/2^k), k = 0..L: M·h/2^L by its Taylor series to degree 9, then squared up
 *          (P[k-1] = P[k]·P[k]);
 *   E    = expm(M·h): scaled by 2^-s to a norm ≤ 1/4 (s of this member's own norm), Taylor to degree
 *          18, squared back s times.
 * Every product sums over its inner index in order, k = 0, 1, …, with no fused multiply-add
 * (-ffp-contract=off): the same bits on every x86-64 and arm64 CPU, whatever its vector width
 * (OpenBLAS's kernels differ by CPU in their last bits). The arithmetic agrees with numpy's code to
 * the rounding that 2^L squarings amplify (tests/test_engine.py).
 */
#include <math.h>
#include <stdint.h>
#include <string.h>

typedef double v8 __attribute__((vector_size(64))); /* a row of a two-mass arm's 8 × 8 matrices */

/* C = A·B, D × D, each element summed over j = 0..D-1 in order (vectorised across C's row: for D = 8 one
 * vector a row, B's rows held in eight). */
static inline __attribute__((always_inline)) void mm(const double *restrict A, const double *restrict B, double *restrict C, int D) {
    if (D == 8) {
        v8 b[8];
        for (int j = 0; j < 8; j++) memcpy(&b[j], B + 8 * j, sizeof b[j]);
        for (int i = 0; i < 8; i++) {
            v8 acc = {0};
            for (int j = 0; j < 8; j++) acc += A[8 * i + j] * b[j];
            memcpy(C + 8 * i, &acc, sizeof acc);
        }
        return;
    }
    for (int i = 0; i < D; i++) {
        double row[D];
        for (int c = 0; c < D; c++) row[c] = 0.0;
        for (int j = 0; j < D; j++) {
            const double a = A[i * D + j];
            const double *b = B + j * D;
            for (int c = 0; c < D; c++) row[c] += a * b[c];
        }
        memcpy(C + i * D, row, sizeof row);
    }
}

static inline __attribute__((always_inline)) void identity(double *A, int D) {
    for (int i = 0; i < D * D; i++) A[i] = 0.0;
    for (int i = 0; i < D; i++) A[i * D + i] = 1.0;
}

/* out = I + X + X²/2! + … + X^n/n!, each term (the last one)·X/k, summed as they come. */
static inline __attribute__((always_inline)) void taylor(const double *X, int n, double *out, int D) {
    double term[D * D], next[D * D];
    identity(out, D);
    identity(term, D);
    for (int k = 1; k <= n; k++) {
        mm(term, X, next, D);
        for (int i = 0; i < D * D; i++) {
            term[i] = next[i] / k;
            out[i] = out[i] + term[i];
        }
    }
}

/* The binary powers of one generator: P[(L+1) D²]. */
static inline __attribute__((always_inline)) void powers(const double *M, double h, int L, double *P, int D) {
    double X[D * D];
    const double f = h / (double)(1ll << L);
    for (int i = 0; i < D * D; i++) X[i] = M[i] * f;
    taylor(X, 9, P + (size_t)L * D * D, D);
    for (int k = L; k > 0; k--) mm(P + (size_t)k * D * D, P + (size_t)k * D * D, P + (size_t)(k - 1) * D * D, D);
}

/* The squarings expm(X) needs for ‖X‖∞/2^s ≤ 1/4: the least s ≥ 0 with norm ≤ 2^(s-2), read off the
 * exponent exactly (no log2, whose last bit differs between C libraries); 0 for a norm that is not a
 * number above 1/4. */
int wb_squarings(double norm) {
    if (!(norm > 0.25) || !isfinite(norm)) return 0;
    int e;
    const double m = frexp(norm / 0.25, &e); /* norm/0.25 = m·2^e, m in [0.5, 1) */
    return m == 0.5 ? e - 1 : e;
}

/* expm(M·h) of one generator. */
static inline __attribute__((always_inline)) void expm_h(const double *M, double h, double *E, int D) {
    double X[D * D], Y[D * D], S[D * D];
    double norm = 0.0;
    for (int i = 0; i < D; i++) {
        double r = 0.0;
        for (int c = 0; c < D; c++) {
            X[i * D + c] = M[i * D + c] * h;
            r += fabs(X[i * D + c]);
        }
        norm = r > norm ? r : norm;
    }
    const int s = wb_squarings(norm);
    const double scale = ldexp(1.0, s);
    for (int i = 0; i < D * D; i++) Y[i] = X[i] / scale;
    taylor(Y, 18, E, D);
    for (int k = 0; k < s; k++) {
        mm(E, E, S, D);
        memcpy(E, S, sizeof S);
    }
}

static inline __attribute__((always_inline)) void all(int64_t B, const int D, int L, double h, const double *Mm,
                                                       const double *Ms, double *Pm, double *Ps, double *Em,
                                                       double *Es) {
    const size_t dd = (size_t)D * D, pw = (size_t)(L + 1) * dd;
    for (int64_t b = 0; b < B; b++) {
        powers(Mm + b * dd, h, L, Pm + b * pw, D);
        powers(Ms + b * dd, h, L, Ps + b * pw, D);
        expm_h(Mm + b * dd, h, Em + b * dd, D);
        expm_h(Ms + b * dd, h, Es + b * dd, D);
    }
}

/* Every member's tables: Mm, Ms (B, D, D) in; Pm, Ps (B, L+1, D, D) and Em, Es (B, D, D) out. The sizes
 * of one to four masses (D = 6, 8, 10, 12) are compiled for their D, the loops unrolled on vectors; the
 * arithmetic is the same for every D. */
int wb_arm_tables(int64_t B, int64_t D, int64_t L, double h, const double *Mm, const double *Ms, double *Pm,
                  double *Ps, double *Em, double *Es) {
    switch (D) {
    case 6: all(B, 6, (int)L, h, Mm, Ms, Pm, Ps, Em, Es); break;
    case 8: all(B, 8, (int)L, h, Mm, Ms, Pm, Ps, Em, Es); break;
    case 10: all(B, 10, (int)L, h, Mm, Ms, Pm, Ps, Em, Es); break;
    case 12: all(B, 12, (int)L, h, Mm, Ms, Pm, Ps, Em, Es); break;
    default: all(B, (int)D, (int)L, h, Mm, Ms, Pm, Ps, Em, Es);
    }
    return 0;
}
