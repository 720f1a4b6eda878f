"""Payload estimation, Sec. 5.1: (18), (19) and the intermediate estimator, batched.

All three rest on the tip row of (1), m_n·θ̈_n = f with f = C_n·EI·𝒜·Θ + C_n·EI·ℬ·θ_m,
which holds whatever the tip mass because 𝒜 and ℬ do not depend on it:

* ``acceleration`` (18): m_n = f/θ̈_n, θ̈_n from a parabola fitted to the last
  ``fit`` tip samples (Sec. 6.2.3), f taken at the window's centre;
* ``velocity`` (the intermediate one): m_n = ∫f dt / θ̇_n;
* ``double-integral`` (19): m_n = ∫∫f / θ_n.

Each is run as a least-squares ratio over the samples seen so far,
m̂(k) = Σ y_j·x_j / Σ x_j² with y the force side and x the motion side: on
noise-free data every pointwise ratio equals m_n, so the least-squares value does
too, and with noise the samples where the motion is small (the start of the move,
where (18) is "unreliable", Sec. 6.2.3) carry little weight. The arm starts at
rest at the origin of Θ (the integrals of (19) need it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ESTIMATORS", "EstimatorState", "estimator_init", "estimator_update", "parabola_weights"]

ESTIMATORS = ("acceleration", "velocity", "double-integral")


def parabola_weights(n: int, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Weights giving the 2nd and 1st derivative at the centre of an n-point LS parabola."""
    t = (np.arange(n) - (n - 1) / 2) * T
    V = np.stack([np.ones(n), t, t * t], axis=1)
    P = np.linalg.pinv(V)  # rows: c0, c1, c2
    return 2 * P[2], P[1]


@dataclass(frozen=True, eq=False)
class EstimatorState:
    kind: str
    tip_hist: np.ndarray  # (B, fit), a ring: sample k at column k % fit
    force_hist: np.ndarray  # (B, fit), the same ring
    F1: np.ndarray  # ∫ f
    F2: np.ndarray  # ∫∫ f
    f_prev: np.ndarray
    F1_prev: np.ndarray
    tip_prev: np.ndarray
    num: np.ndarray
    den: np.ndarray
    count: int
    w2: np.ndarray
    w1: np.ndarray
    T: float


def estimator_init(kind: str, batch: int, T: float, fit: int = 9) -> EstimatorState:
    if fit < 3 or fit % 2 == 0:
        raise ValueError("the parabola window must be odd (its centre is a sample) and ≥ 3")
    w2, w1 = parabola_weights(fit, T)
    z = np.zeros(batch)
    return EstimatorState(kind, np.zeros((batch, fit)), np.zeros((batch, fit)), z, z, z, z, z, z, z, 0, w2, w1, T)


def estimator_update(st: EstimatorState, tip: np.ndarray, force: np.ndarray) -> EstimatorState:
    """Feed one sample (tip angle θ_n, force f) of every member; returns the new state.

    The last ``fit`` samples live in ring buffers written in place (the state is
    consumed: the caller keeps only the returned one), so a step copies no window.
    """
    T = st.T
    fit = st.tip_hist.shape[1]
    pos = st.count % fit
    th, fh = st.tip_hist, st.force_hist
    th[:, pos] = tip
    fh[:, pos] = force
    count = st.count + 1
    F1 = st.F1 + 0.5 * T * (st.f_prev + force) if st.count else st.F1
    F2 = st.F2 + 0.5 * T * (st.F1_prev + F1) if st.count else st.F2
    num, den = st.num, st.den
    if count >= fit:
        order = (np.arange(fit) + pos + 1) % fit  # ring columns, oldest first
        if st.kind == "acceleration":
            w = np.empty(fit)
            w[order] = st.w2
            acc = th @ w
            fc = fh[:, order[fit // 2]]
            num, den = num + fc * acc, den + acc * acc
        elif st.kind == "velocity":
            w = np.empty(fit)
            w[order] = st.w1
            vel = th @ w
            F1c = F1 - _tail_integral(fh[:, order[fit // 2 :]], T)
            num, den = num + F1c * vel, den + vel * vel
    if st.kind == "double-integral":
        num, den = num + F2 * tip, den + tip * tip
    return EstimatorState(st.kind, th, fh, F1, F2, force, F1, tip, num, den, count, st.w2, st.w1, T)


def _tail_integral(seg: np.ndarray, T: float) -> np.ndarray:
    """∫ f from the window's centre to its end (trapezoid) over ``seg`` = f from the centre on,
    to align ∫f with the centre."""
    return T * (seg.sum(axis=1) - 0.5 * (seg[:, 0] + seg[:, -1]))


def estimate(st: EstimatorState) -> np.ndarray:
    """m̂ so far (NaN while there is no motion to divide by)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(st.den > 0, st.num / np.where(st.den > 0, st.den, 1.0), np.nan)
