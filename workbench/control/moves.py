"""Moves commanded at run time: the profile (Fig. 6) and the feedforward filters (11)/(12)/(21)
generated online, one base tick at a time, with no table.

The generator's state at reference index i is the profile's Taylor state
c = (P_p, Ṗ_p, …, P_p^(r−1)) and, for each filter G_f, the state x_f of the proper, stable
H_f(s) = (G_f(s) − Σ_{k<r} g_fk·s^k)/s^r (g_fk: G_f's Taylor coefficients at s = 0) driven by
u = P_p^(r), the move's top derivative on [i, i + 1) (piecewise constant, its breaks on the
outer grid):

    y_f(i) = Σ_{k<r} g_fk·c_k + C_f·x_f + d_f·u          G_f·P_p at index i, exactly
    x_f ← Φ_f·x_f + γ_f·u                                the exact ZOH of H_f
    c  ← T·c + t·u                                       Taylor over one tick, exact

which is :func:`workbench.control.profiles.filter_profile`'s G(s)/s^r driven through a zero-order
hold by the same top derivative, rearranged so that holding a goal costs nothing: at a move's
last tick c is set to (goal, 0, …, 0) exactly, the chain of integrators never integrates
round-off, and each x_f decays to 0 (H_f is stable and driven by u alone, 0 at rest): the output is
g_f0·goal = G_f(0)·goal. The C export runs this
recursion in its ``step`` (``<prefix>_move``), the engine builds a scenario's references with
:func:`move_references` from the same numbers: the two are equal to round-off (a test).

A move is refused while another runs: the profile of each move starts from rest at the goal
of the one before.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.control.profiles import PROFILE_ORDER, make_profile
from workbench.plants.motor import zoh
from workbench.polynomials import companion

__all__ = [
    "ReferenceFilter", "MoveGenerator", "Move", "move_references", "REFERENCE_FILTERS", "reference_filter", "move_generator",
]  # fmt: skip

#: The generator's outputs, in the order the C export stores them (the general scheme's (21) and
#: the masses' references Θ'_r, Θ''_r; the minimum-phase loop reads P_p and P̈_p).
REFERENCE_FILTERS = ("ref_p", "ref_s", "Th_p", "Th_s")


@dataclass(frozen=True, eq=False)
class ReferenceFilter:
    """One filter G(s) of the profile, realised for the generator (module doc).

    Attributes
    ----------
    Phi, gam
        x ← Φ·x + γ·u over one base tick (m, m), (m,).
    C, d
        H's output row (m,) and its direct term.
    g
        (r,): G's Taylor coefficients at 0, the weights of P_p, Ṗ_p, …, P_p^(r−1).
    """

    Phi: np.ndarray
    gam: np.ndarray
    C: np.ndarray
    d: float
    g: np.ndarray


@dataclass(frozen=True)
class Move:
    """A move: from rest at the last goal to rest at ``goal`` (rad) in ``move_time`` s, starting at
    reference index ``start`` (base ticks)."""

    start: int
    goal: float
    move_time: float


@dataclass(frozen=True, eq=False)
class MoveGenerator:
    """The online reference generator of a design's moves.

    Attributes
    ----------
    profile, transition
        The profile's shape (Fig. 6) and its transition (a fraction of the half-move).
    order
        r: the profile's piecewise-constant derivative.
    Ti, To
        Base and outer periods, s (the profile's breaks lie on the outer grid).
    taylor, taylor_u
        c ← taylor·c + taylor_u·u over one base tick (r, r), (r,): exact.
    filters
        By name (:data:`REFERENCE_FILTERS`; ``Th_p``/``Th_s`` one per mass; ``tip`` the tip's
        reference G·P_p of (11), for the figures), or empty for the minimum-phase loop.
    """

    profile: str
    transition: float
    order: int
    Ti: float
    To: float
    taylor: np.ndarray
    taylor_u: np.ndarray
    filters: dict

    def pieces(self, distance: float, move_time: float) -> tuple[np.ndarray, np.ndarray]:
        """The move's break ticks (from its start; the last is its end) and the top derivative on each piece."""
        prof = make_profile(self.profile, distance, move_time, self.To, self.transition)
        ticks = np.rint(np.asarray(prof.breaks) / self.Ti).astype(int)
        return ticks, np.asarray(prof.top, dtype=float)

    def stacked(self) -> tuple:
        """Every filter in one recursion: (Φ, γ, C, d, G) block-diagonal over the filters, in the order
        of ``filters``, and each name's output rows (start, stop)."""
        fs = [f for group in self.filters.values() for f in group]
        ms = [f.Phi.shape[0] for f in fs]
        M, r = sum(ms), self.order
        Phi, gam, C = np.zeros((M, M)), np.zeros(M), np.zeros((len(fs), M))
        d, G = np.array([f.d for f in fs]), np.zeros((len(fs), r))
        o = 0
        for k, (f, m) in enumerate(zip(fs, ms, strict=True)):
            Phi[o : o + m, o : o + m], gam[o : o + m], C[k, o : o + m] = f.Phi, f.gam, f.C
            G[k] = f.g
            o += m
        rows, a = {}, 0
        for name, group in self.filters.items():
            rows[name] = (a, a + len(group))
            a += len(group)
        return Phi, gam, C, d, G, rows


def chain_matrices(order: int, Ti: float) -> tuple[np.ndarray, np.ndarray]:
    """Taylor over one tick of (P, Ṗ, …, P^(r−1)) driven by a constant P^(r): (T, t), exact."""
    from math import factorial

    T = np.zeros((order, order))
    t = np.zeros(order)
    for i in range(order):
        for k in range(i, order):
            T[i, k] = Ti ** (k - i) / factorial(k - i)
        t[i] = Ti ** (order - i) / factorial(order - i)
    return T, t


def move_references(gen: MoveGenerator, moves: list[Move], length: int) -> dict:
    """The generator's outputs at reference indices 0 … length−1 for ``moves`` (sorted, none starting
    before the one before has ended), starting at rest at 0.

    Returns each filter's output by name (``Th_p``/``Th_s`` as (length, n)), ``p0`` (P_p) and
    ``p2`` (P̈_p).
    """
    r = gen.order
    c = np.zeros(r)
    Phi, gam, C, d, G, rows = gen.stacked()
    x = np.zeros(Phi.shape[0])
    y = np.zeros((length, C.shape[0]))
    p0, p2 = np.zeros(length), np.zeros(length)
    pending = list(moves)
    ticks, tops, j, goal = None, None, 0, 0.0  # the running move: its pieces, ticks done in it
    for i in range(length):
        if pending and pending[0].start == i:
            if ticks is not None:
                raise ValueError(f"a move starts at index {i} while another runs")
            m = pending.pop(0)
            ticks, tops = gen.pieces(m.goal - c[0], m.move_time)
            goal, j = m.goal, 0
        u = 0.0
        if ticks is not None:
            u = tops[np.searchsorted(ticks, j, side="right") - 1]
        p0[i] = c[0]
        p2[i] = c[2] if r > 2 else u
        y[i] = G @ c + C @ x + d * u
        x = Phi @ x + gam * u
        c = gen.taylor @ c + gen.taylor_u * u
        if ticks is not None:
            j += 1
            if j == ticks[-1]:  # the move's end: at rest at its goal, exactly
                c = np.zeros(r)
                c[0] = goal
                ticks = None
    if pending:
        raise ValueError(f"a move starts at index {pending[0].start}, past the run's {length}")
    res = {name: (y[:, a] if name not in ("Th_p", "Th_s") else y[:, a:b]) for name, (a, b) in rows.items()}
    return res | {"p0": p0, "p2": p2}


# -- moved from workbench/synthesis/moves.py (issue 32: controllers built at run time belong with the controllers) --


def reference_filter(num, den, order: int, Ti: float) -> ReferenceFilter:
    """G(s) = num/den applied to a profile of order r, for the generator (its G(s)/s^r must be proper
    and den(0) ≠ 0).

    Raises ``ValueError`` when G needs more than r derivatives of the profile.
    """
    from scipy import linalg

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
