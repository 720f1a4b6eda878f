"""The optimal feedforward filter (11)/(12) for any number of NMP tip zeros.

With g_n(s) = K̄·Π(s − a_i)·Π(s − b_j)/d(s) (a_i < 0, b_j in the right half-plane),
the ĝ_n that minimises (10), J = ∫ e² dt for a parabolic P_p = 2/s³, is

    ĝ_n(s) = d(s)·Q(s) / (K̄·Π(s − a_i)·Π(s + b_j)),
    g_n·ĝ_n = Q(s)·Π(s − b_j)/Π(s + b_j),
    Q(s) = α2 + α1·s + α0·s²,

where α0, α1, α2 are the coefficients of 1/s, 1/s², 1/s³ in the partial-fraction
expansion of Π(s + b_j)/(s³·Π(s − b_j)), i.e. of its principal part at s = 0.

Why: with the all-pass B(s) = Π(s − b_j)/Π(s + b_j), ‖(1 − B·Q)·2/s³‖ =
‖(B⁻¹ − Q)·2/s³‖; B⁻¹·2/s³ splits into its principal part at 0 (matched exactly
by Q/s³, which is what makes 1 − g_n·ĝ_n vanish to third order at s = 0) and a
part with poles at b_j that no stable filter can touch. The text of (11)/(12)
prints α2·s² + α1·s + α0, attaching the α to the wrong powers (docs/papers.md);
(32)'s factor 1 + 2s/b + 2s²/b² is Q(s)/α2 for one zero b.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.arrays import readonly
from workbench.errors import DesignError
from workbench.plants.beam import BeamModel
from workbench.polynomials import from_roots, polymul, taylor_ratio, trim

__all__ = ["Feedforward", "Rational", "optimal_feedforward", "h2_norm_squared"]


@dataclass(frozen=True, eq=False)
class Rational:
    """num(s)/den(s), coefficients descending."""

    num: np.ndarray
    den: np.ndarray

    def __call__(self, s: complex) -> complex:
        return complex(np.polyval(self.num, s) / np.polyval(self.den, s))

    @property
    def relative_degree(self) -> int:
        return len(trim(self.den)) - len(trim(self.num))

    def tf(self):
        import control as ct

        return ct.tf(self.num, self.den)


@dataclass(frozen=True, eq=False)
class Feedforward:
    """The optimum of (10)–(12) and the pieces of the payload split (21), (22).

    Attributes
    ----------
    nmp_zeros, mp_zeros
        b_j and a_i of (11).
    alpha
        (α0, α1, α2): coefficients of 1/s, 1/s², 1/s³ (the paper's definition).
    q
        Q(s) = α2 + α1·s + α0·s², descending: [α0, α1, α2].
    filter
        g_n·ĝ_n (12): value 1 at s = 0.
    g_hat
        ĝ_n (11) at the nominal tip mass (improper: it needs P_p's derivatives).
    g_hat_prime, g_hat_second
        ĝ_n = ĝ'_n + m_n·ĝ''_n: θ̂'_mr = ĝ'_n·P_p, θ̂''_mr = ĝ''_n·P_p of (21), (32), (33).
    reference, reference_prime, reference_second
        Θ_r/P_p = Υ(s)·g_n·ĝ_n per mass (15), (16), NMP factors cancelled; split (22).
    cost
        J of (10) at the optimum, for P_p = 2/s³ (units: angle²·time).
    low_order_residual
        |coefficients of s⁰, s¹, s²| of the numerator of 1 − g_n·ĝ_n, relative to its
        largest: all ≈ 0 is the triple zero at s = 0.
    paper_gain, paper_q
        The normalisation (32)/(33) print: ĝ_n = d(s)·q(s)/(c·Π(s − a_i)·Π(s + b_j))
        with q(0) = 1; ``paper_gain`` = c, ``paper_q`` = q ascending (1, q1, q2).
    """

    nmp_zeros: np.ndarray
    mp_zeros: np.ndarray
    alpha: np.ndarray
    q: np.ndarray
    filter: Rational
    g_hat: Rational
    g_hat_prime: Rational
    g_hat_second: Rational
    reference: tuple[Rational, ...]
    reference_prime: tuple[Rational, ...]
    reference_second: tuple[Rational, ...]
    cost: float
    low_order_residual: np.ndarray
    paper_gain: float
    paper_q: np.ndarray
    denominator: np.ndarray
    denominator_roots: np.ndarray


def h2_norm_squared(num: np.ndarray, den: np.ndarray) -> float:
    """∫₀^∞ e(t)² dt for E(s) = num/den strictly proper and stable (a Lyapunov solve)."""
    from scipy import linalg

    num = trim(np.asarray(num, float))
    den = trim(np.asarray(den, float))
    if not np.any(num):
        return 0.0
    if len(num) >= len(den):
        raise ValueError("h2_norm_squared needs a strictly proper transfer function")
    lead = den[0]
    den, num = den / lead, num / lead
    k = len(den) - 1
    # controllable canonical form
    A = np.zeros((k, k))
    A[0, :] = -den[1:]
    A[1:, :-1] = np.eye(k - 1)
    Bv = np.zeros((k, 1))
    Bv[0, 0] = 1.0
    c = np.zeros(k)
    c[k - len(num) :] = num
    P = linalg.solve_continuous_lyapunov(A, -Bv @ Bv.T)
    return float(c @ P @ c)


def optimal_feedforward(model: BeamModel, file: str | None = None) -> Feedforward:
    """Design the optimal feedforward (11)/(12) and its payload split (21)/(22).

    Parameters
    ----------
    model
        The beam model; its tip zeros decide b_j (NMP) and a_i.

    Returns
    -------
    Feedforward

    Raises
    ------
    DesignError
        When the tip has zeros on the imaginary axis: no bounded inverse exists.
    """
    if model.imaginary_zeros.size:
        z = model.imaginary_zeros[0]
        raise DesignError(
            f"the tip transfer function g_n has a zero on the imaginary axis ({z.real:.6g}{z.imag:+.6g}j): "
            "no bounded feedforward (11) exists",
            file=file,
            key="arm.stiffness",
            expected="tip zeros off the imaginary axis",
        )
    b = np.asarray(model.nmp_zeros)
    a = np.asarray(model.mp_zeros)
    r = taylor_ratio(b, 2)  # Π(s+b)/Π(s−b) = r0 + r1 s + r2 s² + …
    alpha = np.array([r[2], r[1], r[0]])  # α0 (1/s), α1 (1/s²), α2 (1/s³)
    q = np.array([alpha[0], alpha[1], alpha[2]])  # Q(s) = α0 s² + α1 s + α2
    q = trim(q)
    minus_b = from_roots(b)  # Π(s − b_j)
    plus_b = from_roots(-b)  # Π(s + b_j)
    F = Rational(num=readonly(polymul(q, minus_b)), den=readonly(plus_b))

    # ĝ_n = d(s)·Q(s)/(K̄·Π(s−a)·Π(s+b)); K̄ from the unnormalised tip numerator.
    tip_num = trim(model.numerators[-1])
    kbar = tip_num[0]
    den = readonly(kbar * polymul(from_roots(a), plus_b))
    g_hat = Rational(readonly(polymul(model.d, q)), den)
    g_hat_p = Rational(readonly(polymul(model.d_prime, q)), den)
    g_hat_s = Rational(readonly(polymul(model.d_second, q)), den)
    refs = tuple(Rational(readonly(polymul(trim(nr), q)), den) for nr in model.numerators)
    refs_p = tuple(Rational(readonly(polymul(trim(nr), q)), den) for nr in model.numerators_prime)
    refs_s = tuple(Rational(readonly(polymul(nr, q)), den) for nr in model.numerators_second)

    # 1 − g_n·ĝ_n = (den − num)/den: its numerator must start at s³.
    one_minus = np.polysub(F.den, F.num)
    scale = max(np.max(np.abs(one_minus)), 1e-300)
    low = np.abs(one_minus[-3:]) / scale if len(one_minus) >= 3 else np.abs(one_minus) / scale
    e_num = 2.0 * one_minus[:-3] if len(one_minus) > 3 else np.array([0.0])
    cost = h2_norm_squared(e_num, F.den)
    return Feedforward(
        nmp_zeros=readonly(b) if np.isrealobj(b) else b,
        mp_zeros=readonly(a) if np.isrealobj(a) else a,
        alpha=readonly(alpha),
        q=readonly(q),
        filter=F,
        g_hat=g_hat,
        g_hat_prime=g_hat_p,
        g_hat_second=g_hat_s,
        reference=refs,
        reference_prime=refs_p,
        reference_second=refs_s,
        cost=cost,
        low_order_residual=readonly(low),
        paper_gain=float(kbar / alpha[2]),
        paper_q=readonly(np.array([1.0, alpha[1] / alpha[2], alpha[0] / alpha[2]])),
        denominator=den,
        denominator_roots=np.concatenate([np.asarray(a, dtype=complex), -np.asarray(b, dtype=complex)]),
    )
