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

from workbench.control.estimator import ESTIMATORS, parabola_weights
from workbench.sim.kernels import DEN, NUM, EstimatorParams, EstimatorRings, update_batch

__all__ = [
    "ESTIMATORS",
    "EstimatorState",
    "estimator_init",
    "estimator_update",
    "estimate",
    "parabola_weights",
]


#: Estimator kinds by their index in the compiled code.
KIND = {k: j for j, k in enumerate(ESTIMATORS)}


@dataclass(frozen=True, eq=False)
class EstimatorState:
    """Per member: the last ``fit`` samples of θ_n and f (a ring, sample k at column k % fit)
    and the running sums; ``count`` samples seen so far (the same for every member)."""

    kind: str
    tip_hist: np.ndarray  # (B, fit)
    force_hist: np.ndarray  # (B, fit)
    sums: np.ndarray  # (B, 5): F1, F2, F_PREV, NUM, DEN
    count: int
    w2: np.ndarray
    w1: np.ndarray
    T: float


def estimator_init(kind: str, batch: int, T: float, fit: int = 9) -> EstimatorState:
    if fit < 3 or fit % 2 == 0:
        raise ValueError("the parabola window must be odd (its centre is a sample) and ≥ 3")
    w2, w1 = parabola_weights(fit, T)
    return EstimatorState(kind, np.zeros((batch, fit)), np.zeros((batch, fit)), np.zeros((batch, 5)), 0, w2, w1, T)


def estimator_update(st: EstimatorState, tip: np.ndarray, force: np.ndarray) -> EstimatorState:
    """Feed one sample (tip angle θ_n, force f) of every member; returns the new state.

    The state is consumed (its buffers are updated in place: the caller keeps only the
    returned one). Each member runs :func:`estimator_member_update`, the code the
    closed-loop engine runs.
    """
    tip = np.ascontiguousarray(np.broadcast_to(np.asarray(tip, dtype=float), st.sums.shape[:1]))
    force = np.ascontiguousarray(np.broadcast_to(np.asarray(force, dtype=float), st.sums.shape[:1]))
    update_batch(
        EstimatorParams(KIND[st.kind], st.T, st.w2, st.w1), EstimatorRings(st.tip_hist, st.force_hist, st.sums),
        st.count, st.count % st.tip_hist.shape[1], tip, force,
    )  # fmt: skip
    return EstimatorState(st.kind, st.tip_hist, st.force_hist, st.sums, st.count + 1, st.w2, st.w1, st.T)


def estimate(st: EstimatorState) -> np.ndarray:
    """m̂ so far (NaN while there is no motion to divide by)."""
    num, den = st.sums[:, NUM], st.sums[:, DEN]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / np.where(den > 0, den, 1.0), np.nan)
