"""The online reference generator of run-time moves, realised from the design's feedforward.

Each filter G = N/den of (11)/(12)/(21) driven by the profile's top derivative u = P_p^(r) is
G(s)/s^r = Σ_{k<r} g_k·s^(k−r) + H(s): g_k are G's Taylor coefficients at s = 0 (G(0), G'(0), …:
the weights of P_p, Ṗ_p, …, P_p^(r−1)), and H(s) = (G(s) − Σ_{k<r} g_k·s^k)/s^r the proper, stable
rest (den's poles), driven by u alone and realised in companion form, balanced by a diagonal
similarity, with an exact zero-order hold. Not the polynomial part of N/den: on the three-mass arm
that split weighs P_p by 1e7 against an output of 0.2 (seven digits cancelled); the Taylor split's
terms are of the output's size. See :mod:`workbench.control.moves`.
"""

from __future__ import annotations

import numpy as np
from scipy import linalg

from workbench.control.moves import MoveGenerator, ReferenceFilter, chain_matrices
from workbench.control.profiles import PROFILE_ORDER
from workbench.plants.motor import zoh
from workbench.polynomials import companion

__all__ = ["move_generator", "reference_filter"]


def reference_filter(num, den, order: int, Ti: float) -> ReferenceFilter:
    """G(s) = num/den applied to a profile of order r, for the generator (its G(s)/s^r must be proper
    and den(0) ≠ 0).

    Raises ``ValueError`` when G needs more than r derivatives of the profile.
    """
    num = np.trim_zeros(np.asarray(num, dtype=float), "f")
    den = np.trim_zeros(np.asarray(den, dtype=float), "f")
    if num.size == 0:
        num = np.zeros(1)
    if num.size - 1 > den.size - 1 + order:
        raise ValueError("the filter needs more derivatives than the profile has")
    n_up, d_up = num[::-1], den[::-1]  # ascending powers of s
    g = np.zeros(order)
    for k in range(order):  # the Taylor series of N/den at 0, by ascending division
        nk = n_up[k] if k < n_up.size else 0.0
        g[k] = (nk - sum(d_up[i] * g[k - i] for i in range(1, min(k, d_up.size - 1) + 1))) / d_up[0]
    rest = np.polysub(num, np.polymul(den, g[::-1]))[::-1]  # N − den·Σ g_k s^k, ascending: its r lowest vanish
    R = np.trim_zeros(rest[order:][::-1], "f")
    m = den.size - 1
    A, B, C, D = companion(R if R.size else np.zeros(1), den)
    if m:  # balanced: the companion form's states span decades
        _, (scale, _) = linalg.matrix_balance(np.block([[A, B], [C, np.zeros((1, 1))]]), permute=False, separate=True)
        t = scale[:m] / scale[m]
        A, B, C = A * (t[None, :] / t[:, None]), B / t[:, None], C * t[None, :]
    Phi, Gam = zoh(A, B, Ti) if m else (np.zeros((0, 0)), np.zeros((0, 1)))
    return ReferenceFilter(
        Phi=np.ascontiguousarray(Phi), gam=np.ascontiguousarray(Gam[:, 0]), C=np.ascontiguousarray(C[0]),
        d=float(D[0, 0]), g=g,
    )  # fmt: skip


def move_generator(feedforward, profile: str, transition: float, Ti: float, To: float, *, tip: bool = True) -> MoveGenerator:
    """The generator of ``profile`` moves for a design's ``feedforward`` (None: the minimum-phase loop,
    which reads the profile alone); ``tip``: also the tip's reference G·P_p (11), for the figures."""
    r = PROFILE_ORDER[profile]
    T, t = chain_matrices(r, Ti)
    filters: dict = {}
    if feedforward is not None:
        f = lambda tfs: tuple(reference_filter(x.num, x.den, r, Ti) for x in tfs)  # noqa: E731
        filters = {
            "ref_p": f([feedforward.g_hat_prime]),
            "ref_s": f([feedforward.g_hat_second]),
            "Th_p": f(feedforward.reference_prime),
            "Th_s": f(feedforward.reference_second),
        }
        if tip:
            filters["tip"] = f([feedforward.filter])
    return MoveGenerator(profile, transition, r, Ti, To, T, t, filters)
