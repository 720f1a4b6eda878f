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
fit of the switching function on the step, refined by Newton steps on the exact
flow (|error| < 1e-12 s in the tests); the rest of the step runs in the new
mode. A second event inside the same step is taken at the next step's start.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg

__all__ = ["ArmBatch", "arm_batch", "ArmState", "MAX_EVENTS"]

#: Friction events handled inside one step; a further one is taken at the next step.
MAX_EVENTS = 4
#: Binary levels of the precomputed flows: expm(M·h/2^k), k = 0..LEVELS.
LEVELS = 12


@dataclass(frozen=True, eq=False)
class ArmState:
    """z (batch, d) and the friction mode σ ∈ {−1, 0 (stuck), +1} (batch,)."""

    z: np.ndarray
    mode: np.ndarray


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
    pow_move: np.ndarray  # (LEVELS+1, B, d+2, d+2): expm(M·h/2^k), k = 0..LEVELS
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
        """Advance every member by h with the held current (batch,)."""
        z, mode = st.z, st.mode.copy()
        i = np.asarray(current, dtype=float)
        CF = self.coulomb
        # mode decision at the start of the step (without friction the motor never sticks)
        net = self.K * i - self.coupling(z)
        stuck = mode == 0
        go = stuck & (np.abs(net) > CF)
        mode = np.where(go, np.sign(net), mode)
        mode = np.where(CF > 0, mode, 1.0)
        z1 = self._flow(z, mode, i, self.E_move, self.E_stuck)
        if not np.any(CF > 0):
            return ArmState(z=z1, mode=mode)
        # events inside the step, handled one after the other on the remaining time
        z0 = z
        rem = np.full(z.shape[0], self.h)
        for _ in range(MAX_EVENTS):
            w1 = z1[:, 1]
            net1 = self.K * i - self.coupling(z1)
            crossed = (mode != 0) & (mode * w1 < 0)
            breakaway = (mode == 0) & (np.abs(net1) > CF)
            ev = np.nonzero(crossed | breakaway)[0]
            if not ev.size:
                break
            z0 = z0.copy()
            z1 = z1.copy()
            tau = self._event_time(z0[ev], z1[ev], mode[ev], i[ev], ev, rem[ev])
            ze = self._flow_t(z0[ev], mode[ev], i[ev], tau, ev)
            w_stop = mode[ev] != 0
            ze[w_stop, 1] = 0.0
            net_e = self.K * i[ev] - np.einsum("bd,bd->b", self.coupling_row[ev], ze)
            new = np.where(np.abs(net_e) > CF[ev], np.sign(net_e), 0.0)
            new = np.where(w_stop, new, np.sign(net_e))  # breakaway: move in the direction of the net torque
            rem[ev] = rem[ev] - tau
            z0[ev] = ze
            z1[ev] = self._flow_t(ze, new, i[ev], rem[ev], ev)
            mode[ev] = new
        # Coulomb friction never reverses a motion: a velocity left against its mode after the
        # last event (a chattering point, |net| ≈ CF) is a stop
        bad = (mode != 0) & (mode * z1[:, 1] < 0)
        if np.any(bad):
            z1 = z1.copy()
            z1[bad, 1] = 0.0
            mode[bad] = 0.0
        return ArmState(z=z1, mode=mode)

    # -- exact flows ---------------------------------------------------------------
    def _inputs(self, mode, i, idx=None):
        CF = self.coulomb if idx is None else self.coulomb[idx]
        return np.stack([i, mode * CF], axis=1)

    def _flow(self, z, mode, i, E_move, E_stuck, idx=None):
        zu = np.concatenate([z, self._inputs(mode, i, idx)], axis=1)
        Em = E_move if idx is None else E_move[idx]
        out = np.einsum("bij,bj->bi", Em[:, : self.d, :], zu)
        s = mode == 0
        if np.any(s):
            Es = E_stuck if idx is None else E_stuck[idx]
            out[s] = np.einsum("bij,bj->bi", Es[s][:, : self.d, :], zu[s])
        return out

    def _flow_t(self, z, mode, i, tau, idx):
        """Flow over per-member times tau ∈ [0, h]: expm(M·τ) from the binary powers.

        τ = h·(Σ_k b_k 2^-k) + δ with δ < h/2^LEVELS: the product of the powers with
        b_k = 1, times I + Mδ + (Mδ)²/2 (error ~(‖M‖δ)³/6, below 1e-9 here).
        """
        zu = np.concatenate([z, self._inputs(mode, i, idx)], axis=1)
        frac = np.clip(tau / self.h, 0.0, 1.0)
        out = np.empty_like(zu)
        for group, pows, gens in ((mode != 0, self.pow_move, self.M_move), (mode == 0, self.pow_stuck, self.M_stuck)):
            if not np.any(group):
                continue
            members = idx[group]
            v = zu[group]
            rest = frac[group]
            for k in range(LEVELS + 1):
                w = 2.0**-k
                use = rest >= w
                if np.any(use):
                    P = pows[k][members[use]]
                    v[use] = np.einsum("bij,bj->bi", P, v[use])
                    rest[use] -= w
            M = gens[members]
            dl = (rest * self.h)[:, None]
            Mv = np.einsum("bij,bj->bi", M, v)
            out[group] = v + dl * Mv + 0.5 * dl * dl * np.einsum("bij,bj->bi", M, Mv)
        v = out
        return v[:, : self.d]

    def _switch(self, z, mode, i, idx):
        """Switching function and its time derivative: ω (moving) or |net| − CF (stuck)."""
        M = np.where((mode == 0)[:, None, None], self.M_stuck[idx], self.M_move[idx])
        zu = np.concatenate([z, self._inputs(mode, i, idx)], axis=1)
        zdot = np.einsum("bij,bj->bi", M[:, : self.d, :], zu)
        cr = self.coupling_row[idx]
        net = self.K * i - np.einsum("bd,bd->b", cr, z)
        dnet = -np.einsum("bd,bd->b", cr, zdot)
        g = np.where(mode != 0, z[:, 1], np.abs(net) - self.coulomb[idx])
        dg = np.where(mode != 0, zdot[:, 1], np.sign(net) * dnet)
        return g, dg

    def _event_time(self, z0, z1, mode, i, idx, h):
        """Root of the switching function inside (0, h): Hermite guess, Newton on the flow."""
        g0, d0 = self._switch(z0, mode, i, idx)
        g1, d1 = self._switch(z1, mode, i, idx)
        # cubic Hermite on [0, 1] in u = t/h; pick the root in (0, 1) by bisection on the cubic
        lo = np.zeros_like(g0)
        hi = np.ones_like(g0)

        def herm(u):
            h00 = 2 * u**3 - 3 * u**2 + 1
            h10 = u**3 - 2 * u**2 + u
            h01 = -2 * u**3 + 3 * u**2
            h11 = u**3 - u**2
            return h00 * g0 + h10 * h * d0 + h01 * g1 + h11 * h * d1

        s0 = np.sign(g0)
        for _ in range(16):  # to h/65536 (46 ns at 3 ms); Newton then converges quadratically
            mid = 0.5 * (lo + hi)
            same = np.sign(herm(mid)) == s0
            lo = np.where(same, mid, lo)
            hi = np.where(same, hi, mid)
        tau = 0.5 * (lo + hi) * h
        for _ in range(2):  # Newton on the exact flow
            zt = self._flow_t(z0, mode, i, tau, idx)
            g, dg = self._switch(zt, mode, i, idx)
            step = np.where(np.abs(dg) > 0, g / np.where(np.abs(dg) > 0, dg, 1.0), 0.0)
            tau = np.clip(tau - step, 0.0, h)
        return tau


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
        small = linalg.expm(G * (h / 2.0**LEVELS))
        out = [small]
        for _ in range(LEVELS):
            out.append(out[-1] @ out[-1])
        return np.stack(out[::-1])  # index k: h/2^k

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
        E_move=linalg.expm(M * h),
        E_stuck=linalg.expm(Ms * h),
        h=h,
        coupling_row=row,
        pow_move=pm,
        pow_stuck=ps,
    )
