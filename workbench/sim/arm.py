"""The whole arm, batched: beam (1) + motor (2) + coupling (3), integrated exactly.

State z = (θ_m, ω_m, Θ, Θ̇), one row per batch member (each with its own true
tip mass, stiffness scale and Coulomb friction). Over an interval where the
current i is held and the motor's friction mode is fixed, the arm is linear:

    moving, sign σ:  ż = A·z + G·(i, σ·CF)        (ω̇ gets (K·i − V·ω − C_t − σ·CF)/J)
    stuck:           θ̇_m = ω̇_m = 0, the beam moves with θ_m frozen

and is advanced by the matrix exponential of the augmented matrix (exact). Mode
changes are events located inside the step: a moving motor whose ω changes sign
(then it sticks if |K·i − C_t| ≤ CF, else reverses), a stuck motor whose
|K·i − C_t| rises past CF (breakaway). The event time comes from a cubic Hermite
fit of the switching function on the step, refined by bisection and Newton steps
on the exact flow's Taylor expansion there; the rest of the step runs in the new
mode. Up to MAX_EVENTS events are handled inside one step, one after the other;
a further one is taken at the next step's start.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

__all__ = ["ArmBatch", "arm_batch", "ArmState", "MAX_EVENTS"]

#: Friction events handled inside one step; a further one is taken at the next step.
MAX_EVENTS = 4
#: Binary levels of the precomputed flows: expm(M·h/2^k), k = 0..LEVELS.
LEVELS = 12


@dataclass(frozen=True, eq=False)
class ArmState:
    """z (batch, d) and the friction mode σ ∈ {−1, 0 (stuck), +1} (batch,); after a step,
    ``size`` = max_j |z_j| per member (NaN when z holds a NaN), for the blow-up test."""

    z: np.ndarray
    mode: np.ndarray
    size: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class ArmBatch:
    """Per-member matrices and the exact one-period maps for both modes."""

    n: int
    J: float
    V: float
    K: float
    coulomb: np.ndarray  # (B,)
    M_move: np.ndarray  # (B, d+2, d+2) augmented generator, inputs (i, σ·CF)
    M_stuck: np.ndarray
    E_move: np.ndarray  # expm(M_move·h)
    E_stuck: np.ndarray
    h: float
    coupling_row: np.ndarray  # (B, d): C_t = coupling_row · z
    pow_move: np.ndarray  # (B, LEVELS+1, d+2, d+2): expm(M·h/2^k), k = 0..LEVELS (a member's powers contiguous)
    pow_stuck: np.ndarray

    @property
    def d(self) -> int:
        return 2 + 2 * self.n

    def coupling(self, z: np.ndarray) -> np.ndarray:
        return np.einsum("bd,bd->b", self.coupling_row, z)

    def initial(self, theta0: float = 0.0) -> ArmState:
        B = self.coulomb.shape[0]
        z = np.zeros((B, self.d))
        z[:, 0] = theta0
        z[:, 2 : 2 + self.n] = theta0
        return ArmState(z=z, mode=np.zeros(B))

    # -- one held-current step -----------------------------------------------------
    def step(self, st: ArmState, current: np.ndarray) -> ArmState:
        """Advance every member by h with the held current (batch,).

        One compiled loop over the members (:func:`_step_kernel`, numba): the
        mode decision, the exact flow, up to :data:`MAX_EVENTS` friction events
        located inside the step, and the chattering guard.
        """
        i = np.ascontiguousarray(np.broadcast_to(np.asarray(current, dtype=float), self.coulomb.shape))
        z, mode, size = _step_kernel(
            np.ascontiguousarray(st.z),
            np.ascontiguousarray(st.mode, dtype=float),
            i,
            self.coulomb,
            self.K,
            self.coupling_row,
            self.E_move,
            self.E_stuck,
            self.pow_move,
            self.pow_stuck,
            self.M_move,
            self.M_stuck,
            self.h,
            MAX_EVENTS,
        )
        return ArmState(z=z, mode=mode, size=size)


@numba.njit(cache=True)
def _mv(A, v, out, rows):
    """out[:rows] = A[:rows, :]·v."""
    for r in range(rows):
        acc = 0.0
        for c in range(v.shape[0]):
            acc += A[r, c] * v[c]
        out[r] = acc


@numba.njit(cache=True)
def _sgn(x):
    return 1.0 if x > 0 else (-1.0 if x < 0 else 0.0)


@numba.njit(cache=True)
def _step_kernel(z, mode, cur, CF, K, row, Em, Es, Pm, Ps, Mm, Ms, h, max_events):
    """One held-current step of every member (compiled by numba; see :class:`ArmBatch`).

    Per member: the mode at the start (a stuck motor breaks away when |K·i − C_t| > CF;
    without friction it always moves), the flow over h, then events one after the other
    on the remaining time — a moving motor whose ω changes sign (it sticks if
    |K·i − C_t| ≤ CF, else reverses), a stuck one whose |K·i − C_t| passes CF — each
    located by bisection on the cubic Hermite fit of the switching function and two
    Newton steps on the exact flow, and finally Coulomb friction never reverses a
    motion (a velocity left against its mode is a stop).
    """
    B, d = z.shape
    D = d + 2
    levels = Pm.shape[1] - 1
    zo = np.empty((B, d))
    mo = np.empty(B)
    size = np.empty(B)
    zu = np.empty(D)
    z0 = np.empty(d)
    z1 = np.empty(d)
    for b in range(B):
        i = cur[b]
        cf = CF[b]
        md = mode[b]
        net = K * i
        for j in range(d):
            net -= row[b, j] * z[b, j]
        if md == 0.0 and abs(net) > cf:
            md = _sgn(net)
        if not cf > 0.0:
            md = 1.0
        E = Es[b] if md == 0.0 else Em[b]
        for j in range(d):
            zu[j] = z[b, j]
        zu[d] = i
        zu[d + 1] = md * cf
        _mv(E, zu, z1, d)
        if cf > 0.0:
            for j in range(d):
                z0[j] = z[b, j]
            rem = h
            for _ in range(max_events):
                net1 = K * i
                for j in range(d):
                    net1 -= row[b, j] * z1[j]
                crossed = md != 0.0 and md * z1[1] < 0.0
                breakaway = md == 0.0 and abs(net1) > cf
                if not (crossed or breakaway):
                    break
                tau, ze = _event_time(z0, z1, md, i, cf, K, row[b], Mm[b], Ms[b], Pm, Ps, b, rem, h, levels)
                if md != 0.0:
                    ze[1] = 0.0
                net_e = K * i
                for j in range(d):
                    net_e -= row[b, j] * ze[j]
                if md != 0.0:
                    new = _sgn(net_e) if abs(net_e) > cf else 0.0
                else:  # breakaway: move in the direction of the net torque
                    new = _sgn(net_e)
                rem = rem - tau
                for j in range(d):
                    z0[j] = ze[j]
                z1n = _flow_t(ze, new, i, cf, rem, Mm[b], Ms[b], Pm, Ps, b, h, levels)
                for j in range(d):
                    z1[j] = z1n[j]
                md = new
            if md != 0.0 and md * z1[1] < 0.0:  # a chattering point, |net| ≈ CF: a stop
                z1[1] = 0.0
                md = 0.0
        big = 0.0
        nan = False
        for j in range(d):
            zo[b, j] = z1[j]
            a = abs(z1[j])
            if a != a:
                nan = True
            elif a > big:
                big = a
        size[b] = np.nan if nan else big
        mo[b] = md
    return zo, mo, size


@numba.njit(cache=True)
def _flow_t(z, md, i, cf, tau, Mm, Ms, Pm, Ps, b, h, levels):
    """Flow over τ ∈ [0, h] from the binary powers expm(M·h/2^k).

    τ = h·(Σ_k b_k 2^-k) + δ with δ < h/2^LEVELS: the product of the powers with
    b_k = 1, times I + Mδ + (Mδ)²/2 (error ~(‖M‖δ)³/6, below 1e-9 here).
    """
    d = z.shape[0]
    D = d + 2
    v = np.empty(D)
    w = np.empty(D)
    for j in range(d):
        v[j] = z[j]
    v[d] = i
    v[d + 1] = md * cf
    rest = min(max(tau / h, 0.0), 1.0)
    P = Ps if md == 0.0 else Pm
    M = Ms if md == 0.0 else Mm
    wk = 1.0
    for k in range(levels + 1):
        if rest >= wk:
            _mv(P[b, k], v, w, D)
            for r in range(D):
                v[r] = w[r]
            rest -= wk
        wk *= 0.5
    dl = rest * h
    Mv = np.empty(D)
    _mv(M, v, Mv, D)
    _mv(M, Mv, w, d)
    out = np.empty(d)
    for r in range(d):
        out[r] = v[r] + dl * Mv[r] + 0.5 * dl * dl * w[r]
    return out


@numba.njit(cache=True)
def _switch(z, md, i, cf, K, row, Mm, Ms):
    """Switching function and its time derivative: ω (moving) or |net| − CF (stuck)."""
    d = z.shape[0]
    M = Ms if md == 0.0 else Mm
    net = K * i
    dnet = 0.0
    w1 = 0.0
    for r in range(d):
        acc = M[r, d] * i + M[r, d + 1] * md * cf
        for c in range(d):
            acc += M[r, c] * z[c]
        net -= row[r] * z[r]
        dnet -= row[r] * acc
        if r == 1:
            w1 = acc
    if md != 0.0:
        return z[1], w1
    return abs(net) - cf, _sgn(net) * dnet


@numba.njit(cache=True)
def _event_time(z0, z1, md, i, cf, K, row, Mm, Ms, Pm, Ps, b, hh, h, levels):
    """Root τ of the switching function inside (0, hh) and the state there: a cubic Hermite
    guess refined by bisection, then Newton on the flow."""
    g0, d0 = _switch(z0, md, i, cf, K, row, Mm, Ms)
    g1, d1 = _switch(z1, md, i, cf, K, row, Mm, Ms)
    lo = 0.0
    hi = 1.0
    s0 = _sgn(g0)
    for _ in range(16):  # to hh/65536 (46 ns at 3 ms); Newton then converges quadratically
        u = 0.5 * (lo + hi)
        u2 = u * u
        u3 = u2 * u
        hv = (2 * u3 - 3 * u2 + 1) * g0 + (u3 - 2 * u2 + u) * hh * d0 + (-2 * u3 + 3 * u2) * g1 + (u3 - u2) * hh * d1
        if _sgn(hv) == s0:
            lo = u
        else:
            hi = u
    tau0 = 0.5 * (lo + hi) * hh
    # Newton about the Hermite guess on the exact flow's second-order Taylor expansion there:
    # z(τ0 + δ) = v + δ·Mv + δ²/2·M²v with v = z(τ0) exact; |δ| ≲ hh/65536 leaves an error
    # ~(‖M‖δ)³/6 far below rounding. Should Newton move farther, the exact flow is taken.
    d = z0.shape[0]
    D = d + 2
    M = Ms if md == 0.0 else Mm
    zt = _flow_t(z0, md, i, cf, tau0, Mm, Ms, Pm, Ps, b, h, levels)
    v = np.empty(D)
    for j in range(d):
        v[j] = zt[j]
    v[d] = i
    v[d + 1] = md * cf
    Mv = np.zeros(D)  # the input rows of the augmented generator are zero
    MMv = np.zeros(D)
    _mv(M, v, Mv, d)
    _mv(M, Mv, MMv, d)
    ze = np.empty(d)
    dl = 0.0
    for _ in range(2):
        for j in range(d):
            ze[j] = v[j] + dl * Mv[j] + 0.5 * dl * dl * MMv[j]
        g, dg = _switch(ze, md, i, cf, K, row, Mm, Ms)
        step = g / dg if abs(dg) > 0 else 0.0
        dl = min(max(tau0 + dl - step, 0.0), hh) - tau0
    tau = tau0 + dl
    if abs(dl) > hh * 2.0**-10:
        return tau, _flow_t(z0, md, i, cf, tau, Mm, Ms, Pm, Ps, b, h, levels)
    for j in range(d):
        ze[j] = v[j] + dl * Mv[j] + 0.5 * dl * dl * MMv[j]
    return tau, ze


def _expm_batch(X: np.ndarray) -> np.ndarray:
    """expm of a batch of matrices (B, m, m): scaling by 2^-s to norm ≤ 1/4, Taylor to degree 18,
    squaring back; batched products (scipy's expm loops over a batch in Python). Agrees with
    scipy's expm to ~1e-15 relative on the engine's matrices (tests/test_engine.py)."""
    norm = float(np.max(np.abs(X).sum(axis=-1), initial=0.0))
    s = max(0, int(np.ceil(np.log2(norm / 0.25)))) if norm > 0.25 else 0
    Y = X / 2.0**s
    out = np.broadcast_to(np.eye(X.shape[-1]), X.shape).copy()
    term = out.copy()
    for k in range(1, 19):
        term = term @ Y / k
        out = out + term
    for _ in range(s):
        out = out @ out
    return out


def arm_batch(
    masses: np.ndarray,
    stiffness: np.ndarray,
    inp: np.ndarray,
    coupling: np.ndarray,
    J: float,
    V: float,
    K: float,
    coulomb: np.ndarray,
    stiffness_scale: np.ndarray,
    h: float,
) -> ArmBatch:
    """Build the batch: ``masses`` (B, n); ``coulomb``, ``stiffness_scale`` (B,).

    The stiffness scale multiplies EI, hence EI·𝒜, EI·ℬ and the coupling (3) alike.
    """
    masses = np.atleast_2d(masses)
    Bn, n = masses.shape
    d = 2 + 2 * n
    s = np.asarray(stiffness_scale, dtype=float)
    H = coupling[:n]
    hm = coupling[n]
    M = np.zeros((Bn, d + 2, d + 2))
    M[:, 0, 1] = 1.0
    M[:, 1, 1] = -V / J
    M[:, 1, 0] = -s * hm / J
    M[:, 1, 2 : 2 + n] = -(s[:, None] * H[None, :]) / J
    M[:, 1, d] = K / J
    M[:, 1, d + 1] = -1.0 / J
    idx = np.arange(n)
    M[:, 2 + idx, 2 + n + idx] = 1.0
    M[:, 2 + n : 2 + 2 * n, 2 : 2 + n] = s[:, None, None] * stiffness[None, :, :] / masses[:, :, None]
    M[:, 2 + n : 2 + 2 * n, 0] = s[:, None] * inp[None, :] / masses
    Ms = M.copy()
    Ms[:, 0:2, :] = 0.0

    def powers(G):
        # expm(G·h/2^LEVELS) by its Taylor series (‖G‖·h/2^LEVELS ≲ 1e-3 here: 9 terms are
        # exact to rounding), then squared up to expm(G·h): batched products, no per-member loop
        X = G * (h / 2.0**LEVELS)
        small = np.broadcast_to(np.eye(G.shape[1]), G.shape).copy()
        term = small.copy()
        for k in range(1, 10):
            term = term @ X / k
            small = small + term
        out = [small]
        for _ in range(LEVELS):
            out.append(out[-1] @ out[-1])
        return np.stack(out[::-1], axis=1)  # [:, k]: h/2^k

    pm, ps = powers(M), powers(Ms)
    row = np.zeros((Bn, d))
    row[:, 0] = s * hm
    row[:, 2 : 2 + n] = s[:, None] * H[None, :]
    return ArmBatch(
        n=n,
        J=J,
        V=V,
        K=K,
        coulomb=np.broadcast_to(np.asarray(coulomb, dtype=float), (Bn,)).copy(),
        M_move=M,
        M_stuck=Ms,
        E_move=_expm_batch(M * h),
        E_stuck=_expm_batch(Ms * h),
        h=h,
        coupling_row=row,
        pow_move=pm,
        pow_stuck=ps,
    )
