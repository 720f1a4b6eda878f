"""The tip controllers at the outer period: the LQR feedback of the general scheme and the
minimum-phase loop."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["OuterLQR", "MinimumPhaseLoop"]


@dataclass(frozen=True)
class OuterLQR:
    """The general scheme (Fig. 5/8): θ_mr = θ̂'_mr + m·θ̂''_mr + Λ·(x_r − x̂), (13)/(21).

    The velocities of x̂ and x_r are backward differences over the outer period (17).

    Attributes
    ----------
    period
        T_o, s (a whole multiple of the inner period).
    delay
        The outer computation delay, outer periods.
    gain
        Λ (2n): the Θ gains, then the Θ̇ gains, for the nominal tip mass.
    tip_mass
        m_n the gain and the feedforward split (21) are tuned for (the file's mass unit).
    """

    period: float
    delay: int
    gain: tuple[float, ...]
    tip_mass: float


@dataclass(frozen=True)
class MinimumPhaseLoop:
    """The minimum-phase scheme (Fig. 4/10): the linearising loop (7), G_c(z) of (27) on the
    tip error, and the gain block m_n.

    θ_mr = η_gain·m·(P̈_p + G_c(z)·(P_p − θ_n)) + Σ_j θ_gains_j·Θ_j,
    G_c(z) = K·(1 − z0·z⁻¹)/(1 − zp·z⁻¹).
    """

    period: float
    delay: int
    K: float
    z0: float
    zp: float
    eta_gain: float
    theta_gains: tuple[float, ...]
    tip_mass: float
