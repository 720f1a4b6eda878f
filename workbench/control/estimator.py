"""The payload estimators of Sec. 5.1 as data: which one, on what, with what weights."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ESTIMATORS", "PayloadEstimator", "parabola_weights", "ESTIMATE_RANGE"]

#: An estimate m̂ tunes the controller only within [m_n/ESTIMATE_RANGE, m_n·ESTIMATE_RANGE] of the nominal
#: tip mass m_n (else the nominal is kept): the tuning's work (a QP re-posed at m̂) stays that of a real
#: payload. The engine (:mod:`workbench.sim.scenario`) and the C export read it here.
ESTIMATE_RANGE = 10.0

#: The estimators, in the order the compiled engine numbers them.
ESTIMATORS = ("acceleration", "velocity", "double-integral")


def parabola_weights(n: int, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Weights giving the 2nd and 1st derivative at the centre of an n-point LS parabola."""
    t = (np.arange(n) - (n - 1) / 2) * T
    V = np.stack([np.ones(n), t, t * t], axis=1)
    P = np.linalg.pinv(V)  # rows: c0, c1, c2
    return 2 * P[2], P[1]


@dataclass(frozen=True)
class PayloadEstimator:
    """m̂_n = Σ y·x / Σ x² over the samples so far, on the tip row of (1): m_n·θ̈_n = f.

    Attributes
    ----------
    method
        ``acceleration`` (18), ``velocity`` (intermediate) or ``double-integral`` (19).
    period
        The sampling period, s (the inner period).
    fit
        Points of the parabola fitted for θ̈_n and θ̇_n (18).
    lowpass
        The first-order low-pass on its inputs, rad/s (Sec. 6.2.3; 0: none).
    force_row
        (n+1): f = force_row[:n]·Θ + force_row[n]·θ_m, the tip row of EI·[𝒜 | ℬ].
    frozen_at
        The inner step whose estimate tunes the controller (Sec. 5.2).
    """

    method: str
    period: float
    fit: int
    lowpass: float
    force_row: tuple[float, ...]
    frozen_at: int

    @property
    def code(self) -> int:
        return ESTIMATORS.index(self.method)

    @property
    def lowpass_pole(self) -> float:
        """The low-pass's discrete pole exp(−a·T) (0: no low-pass)."""
        return float(np.exp(-self.lowpass * self.period)) if self.lowpass > 0 else 0.0

    def weights(self) -> tuple[np.ndarray, np.ndarray]:
        """The parabola's weights for θ̈_n and θ̇_n at the window's centre."""
        return parabola_weights(self.fit, self.period)
