"""The steady-state Kalman filter that estimates the arm's state from the sensors a real arm has.

Every inner period T_i, with z = (θ_m, ω_m, Θ, Θ̇) the arm's state and x̂ the filter's
prediction of it (made one step before):

    ẑ(k) = x̂(k) + L·(y(k) − D·i(k−1) − C·x̂(k))          the estimate the controller uses
    x̂(k+1) = A·ẑ(k) + b·(i(k) − CF·σ(k)/K)               the prediction

y the measured signals (``[sensors] measured``: θ_m from the encoder, the root moment
C_t = ℋ·Θ + h_{n+1}·θ_m of (3) from a strain gauge, Θ̈_n from a tip accelerometer), (A, b)
the nominal arm (1)–(3) moving, sampled with a zero-order hold at T_i, i(k) the current the
controller commands (after the amplifier's limit), and CF·σ(k)/K the friction part of the
compensation (4): the filter models the arm as the compensation assumes it, friction
cancelled. D is the accelerometer's feedthrough of the current held over the step before
the sample. L is the filter's gain for the covariances of :mod:`workbench.synthesis.observer`.

Its estimation error obeys e(k+1) = A·(I − L·C)·e(k) whatever the controller does (the
linear part: friction cancelled, no limit), so the whole loop's poles are the controller's
with the state measured and the filter's: the eigenvalues of A·(I − L·C) raised to k_o over
one outer period (a test).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: The signals a sensor row can measure, in the order of the observer's selection (the file's names).
SENSOR_SIGNALS = ("theta_m", "Theta", "root_strain", "tip_acceleration")

__all__ = ["Observer"]


@dataclass(frozen=True, eq=False)
class Observer:
    """A steady-state discrete Kalman filter of the arm at the inner period.

    Attributes
    ----------
    sensors
        The measured signals, in the rows' order (names of :data:`workbench.control.observer.SENSOR_SIGNALS`).
    period
        T_i, s.
    A, b
        The nominal arm sampled at T_i: z(k+1) = A·z(k) + b·i(k) (moving, friction cancelled).
    C, D
        y = C·z + D·i(k−1): the sensors' rows (D: the accelerometer's current feedthrough).
    L
        The filter's gain (d, p): ẑ = x̂ + L·(y − D·i(k−1) − C·x̂).
    noise
        The sensors' standard deviations (R's diagonal square roots), in the rows' order.
    process_noise
        A: the current disturbance's standard deviation the filter allows for.
    beam_noise
        rad/s²: the masses' unmodelled acceleration it allows for.
    """

    sensors: tuple[str, ...]
    period: float
    A: np.ndarray
    b: np.ndarray
    C: np.ndarray
    D: np.ndarray
    L: np.ndarray
    noise: tuple[float, ...]
    process_noise: float
    beam_noise: float

    @property
    def error_map(self) -> np.ndarray:
        """A·(I − L·C): the estimation error's map over one inner step."""
        return self.A @ (np.eye(self.A.shape[0]) - self.L @ self.C)

    @property
    def poles(self) -> np.ndarray:
        """The filter's poles (z-plane, period T_i), by decreasing |z|."""
        z = np.linalg.eigvals(self.error_map)
        return z[np.argsort(-np.abs(z), kind="stable")]

    def sensor_codes(self) -> np.ndarray:
        """Each row's sensor as the compiled engine and the C export read it: 0 θ_m, 2 root strain,
        3 tip acceleration (the index in :data:`~workbench.control.observer.SENSOR_SIGNALS`)."""

        return np.array([SENSOR_SIGNALS.index(s) for s in self.sensors], dtype=float)

    def __repr__(self) -> str:
        r = float(np.max(np.abs(self.poles))) if self.poles.size else 0.0
        return f"Observer({', '.join(self.sensors)}; T_i={self.period:g} s, |z|max={r:.6g})"

    def to_dict(self) -> dict:
        z = self.poles
        return {
            "sensors": list(self.sensors),
            "noise": list(self.noise),
            "process_noise": self.process_noise,
            "beam_noise": self.beam_noise,
            "gain": self.L.tolist(),
            "poles": [[float(p.real), float(p.imag)] for p in z],
            "equivalent_s_poles": [[float(p.real), float(p.imag)] for p in np.log(z.astype(complex)) / self.period],
            "spectral_radius": float(np.max(np.abs(z))),
            "period": self.period,
        }
