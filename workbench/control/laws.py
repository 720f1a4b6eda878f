"""The controllers' difference equations, written once.

Each law is plain arithmetic on its arguments, so one definition serves three
callers: numpy on whole batches (the inner-loop design, the controller objects'
``step``), the compiled engine on one member's scalars (numba compiles these very
functions into :func:`workbench.sim.kernels.run_members`; its cache key covers this
file), and the C export, which is tested against them.

No numba and no workbench imports here: this module is imported by ``design``,
which never starts numba.
"""

from __future__ import annotations

__all__ = ["fig3_error", "fig3_current", "gc27", "compensation_torque"]


def fig3_error(b0, b1, theta_mr, theta_m, theta_m_prev):
    """The inner loop of Fig. 3, its error: e(k) = θ_mr(k) − B(z)·θ_m(k), B(z) = b0 + b1·z⁻¹
    (``theta_m_prev`` = θ_m(k−1))."""
    return theta_mr - (b0 * theta_m + b1 * theta_m_prev)


def fig3_current(a0, a1, e, e_prev):
    """The inner loop of Fig. 3, its output: v(k) = A(z)·e(k), A(z) = a0 + a1·z⁻¹ (A/rad): the
    current before the computation delay, the compensation (4) and the amplifier's limit."""
    return a0 * e + a1 * e_prev


def gc27(K, z0, zp, e, e_prev, y_prev):
    """G_c(z) = K·(1 − z0·z⁻¹)/(1 − zp·z⁻¹) of (27): y(k) = K·e(k) − K·z0·e(k−1) + zp·y(k−1)."""
    return K * e - K * z0 * e_prev + zp * y_prev


def compensation_torque(h, coulomb, theta_m, omega_sign):
    """The motor-angle and friction part of the compensation (4): h_{n+1}·θ_m + CF·sgn(ω̂_m).

    The coupling terms ℋ·Θ are added by the caller (a sum over the masses); the
    whole torque divided by K is the compensation current i_c.
    """
    return h * theta_m + coulomb * omega_sign
