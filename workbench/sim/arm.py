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
a further one is taken at the next step's start. This module builds the matrices
and flow tables (compiled in ``arm_tables.c`` where a C compiler is, numpy's otherwise: the same
algorithm); the step itself is compiled in :mod:`workbench.sim.kernels`
(:func:`~workbench.sim.kernels.arm_member_step`), shared by :meth:`ArmBatch.step`
and the closed loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.plants.arm import arm_generator

__all__ = ["ArmBatch", "arm_batch", "ArmState", "MAX_EVENTS", "tables_state"]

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

    @property
    def flows(self):
        """The flow tables as one record for the kernels (:class:`~workbench.sim.closed_loop.ArmFlows`)."""
        from workbench.sim.closed_loop import ArmFlows

        return ArmFlows(
            self.coupling_row, self.E_move, self.E_stuck, self.pow_move, self.pow_stuck, self.M_move, self.M_stuck,
            float(self.K), float(self.h), MAX_EVENTS,
        )  # fmt: skip

    # -- one held-current step -----------------------------------------------------
    def step(self, st: ArmState, current: np.ndarray) -> ArmState:
        """Advance every member by h with the held current (batch,).

        One compiled loop over the members (:func:`~workbench.sim.kernels.step_kernel`): the
        mode decision, the exact flow, up to :data:`MAX_EVENTS` friction events
        located inside the step, and the chattering guard.
        """
        from workbench.sim.kernels import step_kernel  # numba, imported where it runs

        i = np.ascontiguousarray(np.broadcast_to(np.asarray(current, dtype=float), self.coulomb.shape))
        z, mode, size = step_kernel(
            np.ascontiguousarray(st.z), np.ascontiguousarray(st.mode, dtype=float), i, self.coulomb, self.flows
        )
        return ArmState(z=z, mode=mode, size=size)


def _squarings(norm: np.ndarray) -> np.ndarray:
    """The least s ≥ 0 with norm/2^s ≤ 1/4, per member, read off the exponent (``frexp``: exact, as
    ``arm_tables.c``'s ``wb_squarings``); 0 for a norm that is not a number above 1/4."""
    with np.errstate(invalid="ignore", over="ignore"):
        m, e = np.frexp(norm / 0.25)
    s = np.where(m == 0.5, e - 1, e)
    return np.where((norm > 0.25) & np.isfinite(norm), s, 0).astype(np.int64)


def _expm_batch(X: np.ndarray) -> np.ndarray:
    """expm of a batch of matrices (B, m, m): each scaled by 2^-s to a norm ≤ 1/4 (s of its own norm, so a
    member's matrix does not depend on the batch it is in), Taylor to degree 18, squared back s times;
    batched products (scipy's expm loops over a batch in Python). Agrees with scipy's expm to ~1e-15
    relative on the engine's matrices (tests/test_engine.py)."""
    s = _squarings(np.abs(X).sum(axis=-1).max(axis=-1, initial=0.0))
    Y = X / (2.0**s)[:, None, None]
    out = np.broadcast_to(np.eye(X.shape[-1]), X.shape).copy()
    term = out.copy()
    for k in range(1, 19):
        term = term @ Y / k
        out = out + term
    for i in range(int(s.max(initial=0))):
        out = np.where((s > i)[:, None, None], out @ out, out)
    return out


def _powers(G: np.ndarray, h: float) -> np.ndarray:
    """(B, LEVELS+1, m, m): expm(G·h/2^k), k = 0..LEVELS. expm(G·h/2^LEVELS) by its Taylor series
    (‖G‖·h/2^LEVELS ≲ 1e-3 here: 9 terms are exact to rounding), then squared up to expm(G·h): batched
    products, no per-member loop, squared in place into the table."""
    X = G * (h / 2.0**LEVELS)
    small = np.broadcast_to(np.eye(G.shape[1]), G.shape).copy()
    term = small.copy()
    for k in range(1, 10):
        term = term @ X / k
        small = small + term
    out = np.empty((G.shape[0], LEVELS + 1, *G.shape[1:]))  # [:, k]: h/2^k
    out[:, LEVELS] = small
    for k in range(LEVELS, 0, -1):
        np.matmul(out[:, k], out[:, k], out=out[:, k - 1])
    return out


def tables_state() -> str:
    """Whether the compiled tables are ``"ready"``, ``"to build"`` or ``"off"`` (numpy computes them):
    :func:`workbench.sim.compiled.helpers_state`, the library that holds them."""
    from workbench.sim.compiled import helpers_state

    return helpers_state()


def _tables(M: np.ndarray, Ms: np.ndarray, h: float) -> tuple:
    """(pow_move, pow_stuck, E_move, E_stuck) of the generators (B, m, m): compiled where a C compiler is
    (about 3 µs a member), else numpy's (about 15 µs a member, its per-matrix BLAS calls)."""
    from workbench.sim.compiled import helpers

    lib = helpers()  # arm_tables.c's wb_arm_tables, the same algorithm (whichever loop runs: the same bits)
    if lib is None:
        return _powers(M, h), _powers(Ms, h), _expm_batch(M * h), _expm_batch(Ms * h)
    B, m = M.shape[0], M.shape[1]
    M, Ms = np.ascontiguousarray(M, dtype=float), np.ascontiguousarray(Ms, dtype=float)
    pm, ps = np.empty((B, LEVELS + 1, m, m)), np.empty((B, LEVELS + 1, m, m))
    em, es = np.empty((B, m, m)), np.empty((B, m, m))
    lib.tables(B, m, LEVELS, float(h), *(a.ctypes.data for a in (M, Ms, pm, ps, em, es)))
    return pm, ps, em, es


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
    M = arm_generator(masses, stiffness, inp, coupling, J, V, K, s)
    Ms = M.copy()
    Ms[:, 0:2, :] = 0.0

    pm, ps, em, es = _tables(M, Ms, h)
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
        E_move=em,
        E_stuck=es,
        h=h,
        coupling_row=row,
        pow_move=pm,
        pow_stuck=ps,
    )
