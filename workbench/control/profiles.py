"""Tip trajectories P_p (Fig. 6): the profile a move follows, as the controller generates it.

A profile is described by its top derivative, piecewise constant between
breakpoints that lie on the outer sampling grid:

* ``parabolic`` (order 2, Sec. 6.1.3): constant acceleration +a, then −a.
* ``quasi-parabolic`` (order 4, Fig. 6): the acceleration goes 0 → +a → −a → 0
  through short C¹ piecewise-quadratic transitions, so the snap (4th derivative)
  is piecewise constant and bounded — "derivatives bounded up to the fourth
  order", a 4th-order parabola only at the transitions.

The controller's: the engine's tables (:mod:`workbench.control.profiles`) and the online
generator of run-time moves (:mod:`workbench.control.moves`) both start here.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import factorial

import numpy as np

from workbench.plants.motor import zoh
from workbench.polynomials import companion

__all__ = ["Profile", "PROFILES", "make_profile", "PROFILE_ORDER", "filter_profile"]

#: Each profile's order: the derivative that is piecewise constant.
PROFILE_ORDER = {"parabolic": 2, "quasi-parabolic": 4}


@dataclass(frozen=True, eq=False)
class Profile:
    """P_p as a piecewise-constant ``order``-th derivative.

    ``breaks`` t_0 = 0 < t_1 < … < t_m (the last is the end of the move), and
    ``top[k]`` the ``order``-th derivative on [t_k, t_{k+1}); zero after t_m.
    """

    kind: str
    order: int
    distance: float
    duration: float
    breaks: np.ndarray
    top: np.ndarray

    def derivatives(self, t: np.ndarray) -> np.ndarray:
        """(order+1, len(t)): P_p and its derivatives up to ``order`` at times t (exact)."""
        t = np.asarray(t, dtype=float)
        r = self.order
        out = np.zeros((r + 1, t.size))
        starts = np.append(self.breaks, np.inf)  # piece k: [starts[k], starts[k+1]); last piece after the move
        tops = np.append(self.top, 0.0)
        state = np.zeros(r + 1)  # P_p^(j) at the start of the current piece, j = 0..r

        def taylor(dt):
            return np.array([sum(state[m] * dt ** (m - j) / factorial(m - j) for m in range(j, r + 1)) for j in range(r + 1)])

        for k, top in enumerate(tops):
            state[r] = top
            lo, hi = starts[k], starts[k + 1]
            mask = (t >= lo) & (t < hi) if k else (t < hi)
            if np.any(mask):
                out[:, mask] = taylor(t[mask] - lo)
            if np.isfinite(hi):
                state = taylor(hi - lo)
        return out

    def top_at(self, t: np.ndarray) -> np.ndarray:
        """The piecewise-constant top derivative on [t_k, t_k + period) for grid times t."""
        idx = np.searchsorted(self.breaks, np.asarray(t, dtype=float) + 1e-12, side="right") - 1
        return np.where((idx >= 0) & (idx < len(self.top)), self.top[np.clip(idx, 0, len(self.top) - 1)], 0.0)


def _snap_to(x: float, grid: float) -> float:
    return max(grid, round(x / grid) * grid)


def _parabolic(kind: str, distance: float, T: float, grid: float, transition: float) -> Profile:
    """Constant acceleration a, then −a (the acceleration steps: a second-order profile)."""
    h = T / 2
    a = distance / h**2  # D = 2·(a h²/2)
    return Profile(kind, 2, distance, T, np.array([0.0, h, T]), np.array([a, -a]))


def _quasi_parabolic(kind: str, distance: float, T: float, grid: float, transition: float) -> Profile:
    """The acceleration ramped in and out over ``transition`` of each half (Fig. 6: derivatives bounded
    to the 4th order)."""
    tr = _snap_to(transition * T / 2, grid)  # half of a ramp (each ramp is two quadratic halves)
    if 4 * tr >= T / 2:
        tr = _snap_to(T / 16, grid)
    # acceleration ramp 0→1 over 2·tr: snap +1/tr², then −1/tr² (C¹ smoothstep, peak jerk 1/tr)
    # acceleration 0→1 over 2·tr (snap +u then −u), hold, 1→0→−1 over 4·tr, hold, −1→0
    b = [0.0, tr, 2 * tr, T / 2 - 2 * tr, T / 2 - tr, T / 2, T / 2 + tr, T / 2 + 2 * tr, T - 2 * tr, T - tr, T]
    u = 1.0 / tr**2
    top = np.array([u, -u, 0.0, -u, u, -u, u, 0.0, u, -u])
    prof = Profile(kind, 4, 1.0, T, np.array(b), top)
    p_end = prof.derivatives(np.array([T]))[0, 0]
    return Profile(kind, 4, distance, T, np.array(b), top * distance / p_end)


#: The motion profiles P_p a scenario's or [feedforward]'s ``profile`` names, by that name.
PROFILES = {"parabolic": _parabolic, "quasi-parabolic": _quasi_parabolic}


def make_profile(kind: str, distance: float, duration: float, grid: float, transition: float = 0.2) -> Profile:
    """Build P_p moving ``distance`` in ``duration`` s, breakpoints on ``grid``.

    ``transition``: for ``quasi-parabolic``, the fraction of the duration each
    acceleration ramp (0→a, −a→0) takes; the reversal a → −a takes twice that.
    """
    if kind not in PROFILES:
        raise ValueError(f"unknown profile {kind!r}: one of {', '.join(PROFILES)}")
    return PROFILES[kind](kind, distance, _snap_to(duration, 2 * grid), grid, transition)


# -- moved from workbench/sim/profiles.py (issue 32: controllers built at run time belong with the controllers) --

_RESPONSES: dict = {}


def filter_profile(num: np.ndarray, den: np.ndarray, profile: Profile, t: np.ndarray) -> np.ndarray:
    """G(s)·P_p(s) at grid times t (uniform, starting at 0), exactly.

    Realises G(s)/s^r (which must be proper) and drives it with the
    piecewise-constant r-th derivative of P_p through a zero-order hold. The same
    inputs again (another chunk of a sweep) return a copy of the stored response.
    """
    num = np.asarray(num, dtype=float)
    den = np.asarray(den, dtype=float)
    key = (num.tobytes(), den.tobytes(), profile.kind, profile.order, profile.distance, profile.duration,
           np.asarray(profile.breaks, dtype=float).tobytes(), np.asarray(profile.top, dtype=float).tobytes(),
           np.asarray(t, dtype=float).tobytes())  # fmt: skip
    if key not in _RESPONSES:
        if len(_RESPONSES) > 64:
            _RESPONSES.clear()
        _RESPONSES[key] = _filter_profile(num, den, profile, t)
    return _RESPONSES[key].copy()


def _filter_profile(num: np.ndarray, den: np.ndarray, profile: Profile, t: np.ndarray) -> np.ndarray:
    r = profile.order
    num = np.trim_zeros(np.asarray(num, dtype=float), "f")
    if num.size == 0:
        return np.zeros(np.size(t))
    den_r = np.polymul(np.asarray(den, dtype=float), np.r_[1.0, np.zeros(r)])
    if len(num) > len(den_r):
        raise ValueError("G(s)/s^r is improper: the profile is not smooth enough for this filter")
    # peel off the polynomial (direct) part for accuracy, realise the strictly proper rest
    A, B, C, D = companion(num, den_r)
    dt = float(t[1] - t[0])
    Phi, Gam = zoh(A, B, dt)
    u = profile.top_at(t)
    x = np.zeros(A.shape[0])
    y = np.empty(t.size)
    for k in range(t.size):
        y[k] = C[0] @ x + D[0, 0] * u[k]
        x = Phi @ x + Gam[:, 0] * u[k]
    return y
