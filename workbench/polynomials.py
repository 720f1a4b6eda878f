"""Small polynomial and root helpers (coefficients in descending powers, numpy's convention)."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

__all__ = ["in_s_squared", "from_roots", "trim", "taylor_ratio", "chop", "polymul", "match_roots", "companion"]


def match_roots(ref, roots) -> np.ndarray:
    """``roots`` reordered so that the k-th is paired with ``ref[k]``: greedily, each reference
    root in turn takes the nearest root not yet taken (len(roots) ≥ len(ref))."""
    rest = list(np.asarray(roots).ravel())
    out = []
    for r in np.asarray(ref).ravel():
        k = int(np.argmin([abs(x - r) for x in rest]))
        out.append(rest.pop(k))
    return np.array(out)


def in_s_squared(c_lambda: np.ndarray) -> np.ndarray:
    """Coefficients of p(s²) from those of p(λ): [a, b, c] → a s⁴ + b s² + c."""
    c = np.asarray(c_lambda)
    out = np.zeros(2 * len(c) - 1, dtype=c.dtype)
    out[::2] = c
    return out


def from_roots(roots: Iterable[complex]) -> np.ndarray:
    """Monic polynomial with the given roots, real when they come in conjugate pairs."""
    r = list(roots)
    p = np.poly(r) if r else np.array([1.0])
    return np.real_if_close(p, tol=1e6).real if np.iscomplexobj(p) else p


def trim(p: np.ndarray, rel: float = 1e-13) -> np.ndarray:
    """Drop leading coefficients negligible against the largest one."""
    p = np.asarray(p, dtype=float)
    scale = np.max(np.abs(p)) if p.size else 0.0
    k = 0
    while k < len(p) - 1 and abs(p[k]) <= rel * scale:
        k += 1
    return p[k:]


def taylor_ratio(zeros: Iterable[complex], order: int) -> np.ndarray:
    """Taylor coefficients r_0..r_order at s = 0 of Π_j (s + b_j)/(s − b_j).

    Each factor is −(1 + s/b)/(1 − s/b) = −(1 + 2s/b + 2s²/b² + …); the product is
    truncated at ``order``. Real for a conjugate-closed set of b_j.
    """
    series = np.zeros(order + 1, dtype=complex)
    series[0] = 1.0
    for b in zeros:
        f = np.zeros(order + 1, dtype=complex)
        f[0] = -1.0
        for k in range(1, order + 1):
            f[k] = -2.0 / b**k
        series = np.convolve(series, f)[: order + 1]
    return series.real


def chop(p: np.ndarray, magnitude: np.ndarray, rel: float = 1e-12) -> np.ndarray:
    """Set to exactly 0 the coefficients that are cancellation round-off.

    ``magnitude`` holds, per coefficient, the sum of the absolute values of the
    terms that were added to form it; a result below ``rel`` times that is noise.
    (A threshold relative to the largest coefficient would wipe out genuine small
    coefficients of polynomials spanning many decades.)
    """
    p = np.array(p, dtype=float)
    p[np.abs(p) <= rel * np.asarray(magnitude)] = 0.0
    return p


def polymul(*ps: np.ndarray) -> np.ndarray:
    """Product of polynomials, with cancellation round-off chopped."""
    out = np.array([1.0])
    mag = np.array([1.0])
    for p in ps:
        out = np.polymul(out, p)
        mag = np.polymul(mag, np.abs(p))
    return chop(out, mag)


def companion(num, den) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """num(s)/den(s) (deg num ≤ deg den, leading zeros of num allowed) as (A, B, C, D) in controllable
    companion form: scipy's ``signal.tf2ss`` arithmetic, written out so that the engine's references need not
    import scipy.signal (a second of a fresh command), and without its dropping a leading numerator
    coefficient below 1e-14 as noise (a Taylor rest's may be genuinely that small)."""
    num = np.atleast_1d(np.asarray(num, dtype=float))
    den = np.trim_zeros(np.atleast_1d(np.asarray(den, dtype=float)), "f")
    a = den / den[0]
    m = a.size - 1
    if num.size > m + 1:
        num = np.trim_zeros(num, "f")
        if num.size > m + 1:
            raise ValueError("improper transfer function")
    r = np.zeros(m + 1)
    r[m + 1 - num.size :] = num / den[0]
    D = r[0]
    c = r[1:] - D * a[1:]
    A = np.zeros((m, m))
    B = np.zeros((m, 1))
    if m:
        A[0] = -a[1:]
        A[1:, :-1] = np.eye(m - 1)
        B[0, 0] = 1.0
    return A, B, c[None, :], np.array([[D]])
