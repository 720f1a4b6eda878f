"""The lumped-mass beam submodel (1), its state model (14) and transfer functions (6).

ℳ·Θ̈ = EI·[𝒜·Θ + ℬ·θ_m], with ℳ = diag(m_1..m_n). Write W = ℳ⁻¹·EI·𝒜 and
w = ℳ⁻¹·EI·ℬ; with λ = s² every transfer function θ_i/θ_m is a ratio of
polynomials in λ:

    g_i(s) = C_i (λI − W)⁻¹ w = N_i(λ) / det(λI − W),
    N_i(λ) = det(λI − W + w·C_i) − det(λI − W)

(the matrix-determinant lemma), so coefficients come out exactly even in s
(no ss2tf round-off in the odd powers).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from workbench.arrays import readonly
from workbench.polynomials import chop, in_s_squared

if TYPE_CHECKING:  # types only: the plants sit below the file reader
    from workbench.spec.schema import ArmSpec

__all__ = ["BeamModel", "TransferFunction", "beam_model", "state_matrices"]


@dataclass(frozen=True, eq=False)
class TransferFunction:
    """θ_i/θ_m (6) for one mass, in the paper's form K·Π(s² − ζ_k)/d(s).

    Attributes
    ----------
    mass
        1-based index i of the mass.
    num, den
        Coefficients in s, descending; ``den`` is monic.
    gain
        K of (30)/(31): the leading coefficient of ``num``.
    zeros_s2
        The ζ_k (roots in s² of the numerator), ascending.
    zeros
        The zeros in s.
    dc_gain
        g_i(0); 1 for a beam whose rows of [EI·𝒜 | EI·ℬ] sum to zero (rigid rotation).
    """

    mass: int
    num: np.ndarray
    den: np.ndarray
    gain: float
    zeros_s2: np.ndarray
    zeros: np.ndarray
    dc_gain: float


@dataclass(frozen=True, eq=False)
class BeamModel:
    """Everything derived from the arm's (1) that does not depend on a controller.

    Attributes
    ----------
    A, B
        State model (14): x = (Θ, Θ̇), input θ_m.
    natural_frequencies
        √(−eig W), rad/s, ascending.
    transfer_functions
        θ_i/θ_m (6) for i = 1..n.
    tip_zeros
        Zeros of g_n(s).
    nmp_zeros
        Tip zeros with Re s > 0 (the b_j of (11)), sorted.
    mp_zeros
        Tip zeros with Re s < 0 (the a_i of (11)), sorted.
    minimum_phase
        No tip zero in the closed right half-plane.
    d, d_prime, d_second
        det(ℳs² − EI·𝒜) = d'(s) + m_n·d''(s), unnormalised (it is affine in m_n,
        which appears in one row only): the split behind (21), (32), (33).
    numerators, numerators_prime, numerators_second
        Rows C_i·Adj(ℳs² − EI·𝒜)·EI·ℬ of (16), unnormalised, and their split in m_n.
        The tip's row does not depend on m_n.
    """

    arm: ArmSpec
    A: np.ndarray
    B: np.ndarray
    natural_frequencies: np.ndarray
    transfer_functions: tuple[TransferFunction, ...]
    tip_zeros: np.ndarray
    nmp_zeros: np.ndarray
    mp_zeros: np.ndarray
    imaginary_zeros: np.ndarray
    minimum_phase: bool
    d: np.ndarray
    d_prime: np.ndarray
    d_second: np.ndarray
    numerators: np.ndarray
    numerators_prime: np.ndarray
    numerators_second: np.ndarray
    rigid_residual: float
    stiffness_condition: float

    @property
    def n(self) -> int:
        return self.arm.n

    @property
    def tip(self) -> TransferFunction:
        return self.transfer_functions[-1]

    def ss(self, outputs: str = "positions"):
        """The state model (14) as a python-control ``StateSpace``.

        ``outputs="positions"`` gives y = Θ; ``"state"`` gives y = x.
        """
        import control as ct

        n = self.n
        C = np.eye(2 * n) if outputs == "state" else np.eye(2 * n)[:n]
        names = [f"theta{i + 1}" for i in range(n)]
        states = names + [f"dtheta{i + 1}" for i in range(n)]
        return ct.ss(
            self.A,
            self.B,
            C,
            0,
            inputs=["theta_m"],
            outputs=states if outputs == "state" else names,
            states=states,
            name="beam",
        )

    def tf(self, mass: int | None = None):
        """θ_i/θ_m (6) as a python-control ``TransferFunction`` (tip by default)."""
        import control as ct

        g = self.transfer_functions[(mass or self.n) - 1]
        return ct.tf(g.num, g.den, inputs="theta_m", outputs=f"theta{g.mass}")


def _split_in_tip_mass(arm: ArmSpec, fn) -> tuple[np.ndarray, np.ndarray]:
    """Split an affine function of the tip mass m_n into (value at 0, slope).

    Evaluated exactly at m_n and 2·m_n; ``fn`` gets the mass vector.
    """
    m = np.array(arm.masses, dtype=float)
    a = fn(m)
    m2 = m.copy()
    m2[-1] *= 2.0
    b = fn(m2)
    slope = (b - a) / m[-1]
    return chop(a - m[-1] * slope, np.abs(a) + np.abs(m[-1] * slope)), chop(slope, (np.abs(a) + np.abs(b)) / m[-1])


def _char_poly_s(arm: ArmSpec, masses: np.ndarray) -> np.ndarray:
    """det(ℳs² − EI·𝒜) in s, for the given masses."""
    W = arm.stiffness / masses[:, None]
    return np.prod(masses) * in_s_squared(np.real(np.poly(W)))


def _numerators_s(arm: ArmSpec, masses: np.ndarray) -> np.ndarray:
    """Rows C_i·Adj(ℳs² − EI·𝒜)·EI·ℬ, i = 1..n, in s (one row per mass)."""
    n = arm.n
    W = arm.stiffness / masses[:, None]
    w = arm.input / masses
    base = np.real(np.poly(W))
    rows = []
    for i in range(n):
        Ci = np.zeros(n)
        Ci[i] = 1.0
        Ni = np.real(np.poly(W - np.outer(w, Ci))) - base  # degree n-1 in λ
        rows.append(np.prod(masses) * in_s_squared(Ni[1:]))
    return np.array(rows)


def _zeros_s2(num_lambda: np.ndarray) -> np.ndarray:
    z = np.roots(num_lambda) if len(num_lambda) > 1 else np.array([])
    z = np.real_if_close(z, tol=1e6)
    return np.sort(z) if np.isrealobj(z) else z[np.lexsort((z.imag, z.real))]


def state_matrices(arm: ArmSpec, tip_mass: float | None = None, stiffness_scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of the state model (14), x = (Θ, Θ̇), input θ_m: optionally with the tip mass
    replaced and EI scaled (the retuning and the QP feedforward take the estimated payload)."""
    n = arm.n
    m = np.array(arm.masses, dtype=float)
    if tip_mass is not None:
        m[-1] = tip_mass
    W = stiffness_scale * arm.stiffness / m[:, None]
    w = stiffness_scale * arm.input / m
    A = np.block([[np.zeros((n, n)), np.eye(n)], [W, np.zeros((n, n))]])
    return A, np.concatenate([np.zeros(n), w])[:, None]


def beam_model(arm: ArmSpec) -> BeamModel:
    """Build the lumped-mass model (1), (6), (14) of ``arm``.

    Parameters
    ----------
    arm
        The validated ``[arm]`` table.

    Returns
    -------
    BeamModel
    """
    n = arm.n
    masses = np.array(arm.masses, dtype=float)
    W = arm.stiffness / masses[:, None]
    w = arm.input / masses
    A, B = state_matrices(arm)

    eigW = np.linalg.eigvals(W)
    omega = np.sort(np.sqrt(-eigW.real))

    char_lambda = np.real(np.poly(W))
    den = in_s_squared(char_lambda)
    tfs = []
    for i in range(n):
        Ci = np.zeros(n)
        Ci[i] = 1.0
        N = (np.real(np.poly(W - np.outer(w, Ci))) - char_lambda)[1:]
        # strip leading zeros that are round-off (the numerator's degree can drop)
        scale = np.max(np.abs(N)) if N.size else 0.0
        k = 0
        while k < len(N) - 1 and abs(N[k]) <= 1e-12 * scale:
            k += 1
        N = N[k:]
        zs2 = _zeros_s2(N)
        zs = np.concatenate([np.sqrt(np.asarray(zs2, dtype=complex)), -np.sqrt(np.asarray(zs2, dtype=complex))])
        zs = zs[np.lexsort((zs.imag, zs.real))] if zs.size else zs
        num = in_s_squared(N)
        tfs.append(
            TransferFunction(
                mass=i + 1,
                num=readonly(num),
                den=readonly(den),
                gain=float(N[0]),
                zeros_s2=zs2 if np.iscomplexobj(zs2) else readonly(zs2),
                zeros=zs,
                dc_gain=float(num[-1] / den[-1]),
            )
        )
    tip = tfs[-1]
    tz = tip.zeros
    scale = max(1.0, float(np.max(np.abs(tz)))) if tz.size else 1.0
    tol = 1e-9 * scale
    nmp = tz[tz.real > tol]
    mp = tz[tz.real < -tol]
    imag = tz[np.abs(tz.real) <= tol]

    d_p, d_s = _split_in_tip_mass(arm, lambda m: _char_poly_s(arm, m))
    n_p, n_s = _split_in_tip_mass(arm, lambda m: _numerators_s(arm, m))
    rigid = arm.stiffness @ np.ones(n) + arm.input
    rigid_residual = float(np.max(np.abs(rigid)) / max(np.max(np.abs(arm.stiffness)), 1e-300))
    return BeamModel(
        arm=arm,
        A=readonly(A),
        B=readonly(B),
        natural_frequencies=readonly(omega),
        transfer_functions=tuple(tfs),
        tip_zeros=tz,
        nmp_zeros=_real_if_real(nmp),
        mp_zeros=_real_if_real(mp),
        imaginary_zeros=imag,
        minimum_phase=len(nmp) == 0,
        d=readonly(_char_poly_s(arm, masses)),
        d_prime=readonly(d_p),
        d_second=readonly(d_s),
        numerators=readonly(_numerators_s(arm, masses)),
        numerators_prime=readonly(n_p),
        numerators_second=readonly(n_s),
        rigid_residual=rigid_residual,
        stiffness_condition=float(np.linalg.cond(arm.stiffness)),
    )


def _real_if_real(z: np.ndarray) -> np.ndarray:
    if z.size and np.all(np.abs(z.imag) <= 1e-9 * np.maximum(1.0, np.abs(z))):
        return np.sort(z.real)
    return z
