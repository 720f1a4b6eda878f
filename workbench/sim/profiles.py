"""Tip trajectories P_p (Fig. 6) and the signals filters make of them, exactly.

A profile is described by its top derivative, piecewise constant between
breakpoints that lie on the inner sampling grid:

* ``parabolic`` (order 2, Sec. 6.1.3): constant acceleration +a, then −a.
* ``quasi-parabolic`` (order 4, Fig. 6): the acceleration goes 0 → +a → −a → 0
  through short C¹ piecewise-quadratic transitions, so the snap (4th derivative)
  is piecewise constant and bounded — "derivatives bounded up to the fourth
  order", a 4th-order parabola only at the transitions.

A proper filter G(s)/s^r driven by the piecewise-constant r-th derivative gives
G(s)·P_p exactly on the grid (zero-order hold is exact for piecewise-constant
inputs): this is how the improper ĝ_n of (11) becomes a bounded θ̂_mr.
"""

from __future__ import annotations

import numpy as np

from workbench.control.profiles import Profile, make_profile
from workbench.plants.motor import zoh
from workbench.polynomials import companion

__all__ = ["Profile", "make_profile", "filter_profile"]  # the first two: workbench.control.profiles


#: Responses already computed in this process (a sweep's chunks share their references).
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
