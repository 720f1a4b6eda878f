"""A design's whole sampled loop (:func:`loop_analysis`: its poles and margins, the bandwidths) and
the retune readings over the payload range (:func:`retune_survey`), on the period map of
:mod:`workbench.analysis.period_map` and the margins of :mod:`workbench.analysis.margins`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.analysis.margins import loop_margins
from workbench.analysis.period_map import BREAK_POINTS, SampledLoop, sampled_loop
from workbench.control.inner import InnerLoop

__all__ = ["LoopAnalysis", "loop_analysis", "describe_mode", "inner_bandwidth", "RetuneSurvey", "retune_survey"]


@dataclass(frozen=True, eq=False)
class LoopAnalysis:
    """The nominal controller's whole sampled loop on the nominal arm, with its margins and
    the bandwidths of the two loops.

    Attributes
    ----------
    loop
        The period map (:class:`SampledLoop`).
    margins
        Break point → :class:`Margins`.
    inner_bandwidth
        The inner loop's −3 dB bandwidth of θ_m/θ_mr (Fig. 3 with the motor (5), its delay), rad/s.
    outer_bandwidth
        The tip loop's: the largest |s| of the LQR poles (34), or of (27)'s loop, rad/s.
    """

    loop: SampledLoop
    margins: dict
    inner_bandwidth: float
    outer_bandwidth: float

    def __repr__(self) -> str:
        return f"LoopAnalysis({self.loop!r}, margins={list(self.margins)}, bandwidth ratio {self.bandwidth_ratio:.3g})"

    @property
    def bandwidth_ratio(self) -> float:
        """inner/outer bandwidth: a cascade wants it well above 1 (docs/explanation/decisions.md: warned below 3)."""
        return self.inner_bandwidth / self.outer_bandwidth if self.outer_bandwidth > 0 else float("inf")

    def to_dict(self) -> dict:
        L = self.loop
        return {
            "period": L.period,
            "inner_period": L.inner_period,
            "ratio": L.ratio,
            "states": list(L.states),
            "poles": L.poles,
            "spectral_radius": L.spectral_radius,
            "stable": L.stable,
            "slowest_time_constant": L.slowest_time_constant,
            "equivalent_s_poles": L.equivalent_s_poles,
            "inner_bandwidth": self.inner_bandwidth,
            "outer_bandwidth": self.outer_bandwidth,
            "bandwidth_ratio": self.bandwidth_ratio,
            "unstable_mode": _mode_dict(L.unstable_mode()),
            "margins": {
                k: {
                    "gain_margin": m.gain_margin,
                    "gain_margin_low": m.gain_margin_low,
                    "phase_margin": m.phase_margin,
                    "delay_margin": m.delay_margin,
                    "delay_margin_s": m.delay_margin_s,
                    "crossover": m.crossover,
                    "peak_sensitivity": m.peak_sensitivity,
                    "peak_complementary": m.peak_complementary,
                }
                for k, m in self.margins.items()
            },
        }


def _mode_dict(mode: dict | None) -> dict | None:
    if mode is None:
        return None
    return {
        "z": [mode["z"].real, mode["z"].imag],
        "s": [mode["s"].real, mode["s"].imag],
        "frequency_hz": mode["frequency_hz"],
        "damping": mode["damping"],
        "states": [[name, share] for name, share in mode["states"]],
    }


def describe_mode(mode: dict) -> str:
    """One line: where an unstable mode of :meth:`SampledLoop.unstable_mode` sits and what it moves."""
    s = mode["s"]
    where = ", ".join(f"{name} {share:.0%}" for name, share in mode["states"])
    return (
        f"the mode at {mode['frequency_hz']:.4g} Hz (s = {s.real:+.4g} ± {abs(s.imag):.4g}j, ζ {mode['damping']:.3g}, "
        f"|z| = {abs(mode['z']):.6g}) lives in {where}"
    )


def inner_bandwidth(inner: InnerLoop, motor) -> float:
    """The −3 dB frequency of θ_m/θ_mr of Fig. 3 closed around the motor (5), rad/s (the
    compensation (4) cancels the coupling; friction left out); inf when it does not fall to −3 dB."""
    from workbench.plants.motor import motor_matrices, zoh

    T = inner.period
    Phi, Gam = zoh(*motor_matrices(motor.inertia, motor.viscous, motor.torque_constant), T)
    w = np.geomspace(1e-2 / T, np.pi / T, 2000)
    z = np.exp(1j * w * T)
    G = np.array([(np.linalg.solve(zi * np.eye(2) - Phi, Gam))[0, 0] for zi in z])
    Az = inner.A[0] + inner.A[1] / z
    Bz = inner.B[0] + inner.B[1] / z
    D = z ** (-inner.delay)
    Tcl = np.abs(Az * D * G / (1 + Az * Bz * D * G))
    below = np.nonzero(Tcl < Tcl[0] / np.sqrt(2))[0]
    return float(w[below[0]]) if below.size else float("inf")


def loop_analysis(result) -> LoopAnalysis | None:
    """The nominal loop of a flexible arm's design ``result`` (None without an ``[inner]``)."""
    from workbench.control.arm_controller import inner_loop, outer_controller

    spec = result.spec
    if spec.inner is None:
        return None
    il, ol = inner_loop(spec), outer_controller(result)
    L = sampled_loop(spec, il, ol, observer=getattr(result, "observer", None))
    if result.pd is not None or result.outer.sampled is not None:  # (27)'s loop, or Λ of the sampled loop: the crossover at θ_mr
        m = loop_margins(L, "reference")
        outer_bw = m.crossover or 0.0
        margins = {"reference": m, "current": loop_margins(L, "current")}
    else:
        margins = {b: loop_margins(L, b) for b in BREAK_POINTS}
        outer_bw = float(np.max(np.abs(result.outer.closed_loop_poles)))
    return LoopAnalysis(L, margins, inner_bandwidth(il, spec.motor), outer_bw)


@dataclass(frozen=True, eq=False)
class RetuneSurvey:
    """Each retune reading over the payload range: the whole sampled loop at the true payload
    with Λ retuned for it (a perfect estimate, ρ = m/m_n).

    Attributes
    ----------
    payloads
        The true tip masses (the file's unit).
    radius
        method → ρ (len(payloads),).
    poles
        method → z-plane poles (len(payloads), nx), for the migration plot.
    period
        The period map's, s.
    """

    payloads: np.ndarray
    radius: dict
    poles: dict
    period: float

    def unstable(self, method: str) -> list[list[float]]:
        """The payload intervals (grid points, [first, last]) where ``method``'s loop is unstable."""
        bad = self.radius[method] >= 1
        out, start = [], None
        for i, b in enumerate(bad):
            if b and start is None:
                start = i
            if start is not None and (not b or i == bad.size - 1):
                last = i if b else i - 1
                out.append([float(self.payloads[start]), float(self.payloads[last])])
                start = None
        return out

    def to_dict(self) -> dict:
        return {
            "payloads": self.payloads,
            "period": self.period,
            "methods": {
                k: {
                    "spectral_radius": self.radius[k],
                    "max_spectral_radius": float(np.max(self.radius[k])),
                    "stable": bool(np.all(self.radius[k] < 1)),
                    "unstable_payloads": self.unstable(k),
                }
                for k in self.radius
            },
        }


def retune_survey(result, payloads: np.ndarray) -> RetuneSurvey:
    """The sampled loop of every retune method (:data:`workbench.control.retune.RETUNE_METHODS`) at each payload."""
    from workbench.control.arm_controller import inner_loop, outer_controller
    from workbench.control.retune import RETUNE_METHODS

    spec = result.spec
    il, ol = inner_loop(spec), outer_controller(result)
    m0 = float(spec.arm.masses[-1])
    g0 = np.asarray(ol.gain, dtype=float)
    radius, poles = {}, {}
    for name, method in RETUNE_METHODS.items():
        gains = method.gains(g0, np.asarray(payloads) / m0, spec.arm, result.outer.closed_loop_poles)
        obs = getattr(result, "observer", None)
        loops = [
            sampled_loop(spec, il, ol, tip_mass=float(m), gain=g, observer=obs) for m, g in zip(payloads, gains, strict=True)
        ]
        radius[name] = np.array([L.spectral_radius for L in loops])
        poles[name] = np.array([L.poles for L in loops])
    return RetuneSurvey(np.asarray(payloads, dtype=float), radius, poles, ol.period)
