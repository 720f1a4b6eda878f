"""The margins of the whole sampled loop (:mod:`workbench.analysis.period_map`).

Margins: the loop is broken at the motor reference θ_mr (where the outer loop's
command enters the inner loop; a signal of the outer rate, so the broken loop is
SISO at T_o) or at the current input (a signal of the inner rate: the broken loop is
k_o-periodic, lifted to k_o inputs and outputs over T_o). A scalar gain k at the
break point gives the period map Φ(k); the gain margins are the nearest real k with
ρ(Φ(k)) = 1, the phase margin the nearest |φ| with ρ(Φ(e^{jφ})) = 1 (for a SISO LTI
loop these are the classical margins), the delay margin the extra whole samples at
the break point the loop still takes. |S| and |T| are the largest singular values of
the lifted sensitivity (I + L)⁻¹ and L(I + L)⁻¹ on the unit circle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.analysis.period_map import SampledLoop, _lifted, _product

__all__ = ["Margins", "loop_margins", "stability_margins"]


def _radius(M: np.ndarray) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(M))))


def _first_crossing(f, xs) -> float:
    """The first x of the ordered ``xs`` where f(x) ≥ 1, refined by bisection (inf: none)."""
    prev = xs[0]
    if f(prev) >= 1:
        return float(prev)
    for x in xs[1:]:
        if f(x) >= 1:
            lo, hi = prev, x
            for _ in range(50):
                mid = 0.5 * (lo + hi)
                lo, hi = (lo, mid) if f(mid) >= 1 else (mid, hi)
            return float(0.5 * (lo + hi))
        prev = x
    return float("inf")


def _crossings(w: np.ndarray, L: np.ndarray) -> list[tuple[float, complex]]:
    """Every ω where |L| crosses 1 (log-linear between grid points) with L there (interpolated)."""
    g = np.log(np.abs(L))
    out = []
    for i in np.nonzero(np.sign(g[:-1]) != np.sign(g[1:]))[0]:
        t = g[i] / (g[i] - g[i + 1])
        out.append((float(np.exp(np.log(w[i]) + t * (np.log(w[i + 1]) - np.log(w[i])))), complex(L[i] + t * (L[i + 1] - L[i]))))
    return out


def _frequency_response(sys, w: np.ndarray, period: float) -> np.ndarray:
    """G(e^{jωT}) (len(w), p, m) of the lifted (A, B, C, D)."""
    A, B, C, D = sys
    nx = A.shape[0]
    out = np.empty((w.size, C.shape[0], B.shape[1]), dtype=complex)
    for i, wi in enumerate(w):
        z = np.exp(1j * wi * period)
        out[i] = C @ np.linalg.solve(z * np.eye(nx) - A, B) + D
    return out


@dataclass(frozen=True, eq=False)
class Margins:
    """Stability margins of the loop broken at one point (:data:`BREAK_POINTS`).

    Attributes
    ----------
    at
        ``reference`` (θ_mr, SISO at T_o) or ``current`` (i, k_o-periodic, lifted).
    gain_margin, gain_margin_low
        The factors k > 1 and k < 1 at the break point where the loop becomes unstable
        (inf / 0: none found in 1e-4 … 1e4).
    phase_margin
        Degrees: the smallest |φ| with the loop unstable under e^{jφ} (inf: none).
    delay_margin
        Extra whole samples (inner for ``current``, outer for ``reference``) at the break
        point the loop still takes (−1: it is unstable as it is).
    delay_margin_s
        The reference break: the least continuous delay (s) at θ_mr that turns L onto −1 at
        one of its crossovers (min over crossovers ω_c of (∠L(ω_c) + π) mod 2π / ω_c); None for
        the periodic current break.
    crossover
        The reference break's first gain crossover |L| = 1, rad/s (None if none).
    peak_sensitivity, peak_complementary
        max σ(S), max σ(T) on the unit circle, S = (I + L)⁻¹, T = L·(I + L)⁻¹.
    w, L, S, T
        The curves: ω (rad/s, up to π/T_o) and, per ω, L (SISO: complex; lifted: σ_max),
        |S|, |T| (σ_max).
    """

    at: str
    gain_margin: float
    gain_margin_low: float
    phase_margin: float
    delay_margin: int
    delay_margin_s: float | None
    crossover: float | None
    peak_sensitivity: float
    peak_complementary: float
    w: np.ndarray
    L: np.ndarray
    S: np.ndarray
    T: np.ndarray

    def __repr__(self) -> str:  # the curves hold hundreds of numbers: a line of the figures
        return (
            f"Margins(at={self.at!r}, gain ×{self.gain_margin:.4g} / ×{self.gain_margin_low:.4g}, "
            f"phase {self.phase_margin:.4g}°, delay {self.delay_margin} samples, peak |S| {self.peak_sensitivity:.4g})"
        )


def _delay_margin(loop: SampledLoop, at: str, limit: int = 50) -> int:
    """The most extra samples at the break point that keep ρ < 1 (up to ``limit``)."""
    steps = loop.steps.broken[at]
    if not loop.stable:
        return -1
    nx = steps[0][0].shape[0]
    for extra in range(1, limit + 1):
        # the break point's signal through a line of `extra` samples (reference: shifted at outer samples)
        N = nx + extra
        maps = []
        for j, (A, B, C) in enumerate(steps):
            M = np.zeros((N, N))
            shifts = at == "current" or j == 0
            M[:nx, :nx] = A
            if shifts:
                M[:nx, nx] = B  # the oldest entry drives the loop
                for q in range(extra - 1):
                    M[nx + q, nx + q + 1] = 1.0
                M[N - 1, :nx] = C
            else:
                M[nx:, nx:] = np.eye(extra)
            maps.append(M)
        if _radius(_product(maps)) >= 1:
            return extra - 1
    return limit


def stability_margins(loop: SampledLoop, at: str) -> tuple[float, float, float]:
    """(gain margin up, gain margin down, phase margin in degrees) of ``loop`` broken at ``at``: the
    nearest real k > 1 and < 1, and the nearest |φ|, with ρ(Φ(k)) = 1 (module docstring; (1, 1, 0)
    for an unstable loop; down is 0 when no k in 1e-4 … 1 destabilises it)."""
    if not loop.stable:
        return 1.0, 1.0, 0.0
    f = lambda k: _radius(loop.with_gain(k, at))  # noqa: E731
    gm = _first_crossing(f, np.geomspace(1.0, 1e4, 161))
    gml = _first_crossing(f, np.geomspace(1.0, 1e-4, 161))
    pm = _first_crossing(lambda p: f(np.exp(1j * np.radians(p))), np.linspace(0.0, 180.0, 181))
    return gm, (0.0 if gml == float("inf") else gml), pm


def loop_margins(loop: SampledLoop, at: str, points: int = 400) -> Margins:
    """The margins and sensitivity of ``loop`` broken at ``at`` (module docstring)."""
    stable = loop.stable
    gm, gml, pm = stability_margins(loop, at)
    sys = _lifted(loop, at)
    w = np.geomspace(1e-2 / loop.period, np.pi / loop.period, points)
    G = _frequency_response(sys, w, loop.period)
    # the closed loop takes u = y: L = −G, S = (I − G)⁻¹, T = −G·(I − G)⁻¹
    eye = np.eye(G.shape[1])
    S = np.linalg.inv(eye[None] - G)
    T = -G @ S
    sv = lambda M: np.linalg.svd(M, compute_uv=False)[:, 0]  # noqa: E731
    Ls = -G[:, 0, 0] if at == "reference" else sv(G)
    crossover = delay_s = None
    if at == "reference":
        cross = _crossings(w, Ls)
        if cross:
            crossover = cross[0][0]
            # a delay τ turns L by −ωτ: unstable once L(ω_c)·e^{−jω_c τ} = −1 at some crossover
            delay_s = float(min(np.mod(np.angle(Lc) + np.pi, 2 * np.pi) / wc for wc, Lc in cross)) if stable else 0.0
    return Margins(
        at=at,
        gain_margin=gm,
        gain_margin_low=gml,
        phase_margin=pm,
        delay_margin=_delay_margin(loop, at),
        delay_margin_s=delay_s,
        crossover=crossover,
        peak_sensitivity=float(np.max(sv(S))),
        peak_complementary=float(np.max(sv(T))),
        w=w,
        L=Ls,
        S=sv(S),
        T=sv(T),
    )
