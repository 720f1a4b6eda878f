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

__all__ = ["fig3_error", "fig3_current", "gc27", "compensation_torque", "friction_sign", "FRICTION_LAWS"]

#: The friction term of (4), by ``[inner] compensation``: its code is its index (the engine's and the C's).
FRICTION_LAWS = ("sign", "deadband", "smooth", "error")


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


def friction_sign(w_hat, law, width, error=0.0, error_width=1.0):
    """What multiplies CF in (4), from the motor's velocity estimate ω̂_m (``law``: the index in
    :data:`FRICTION_LAWS`; ``width``, rad/s):

    * 0, ``sign``: sgn ω̂_m (the paper's);
    * 1, ``deadband``: sgn ω̂_m where |ω̂_m| > width, else 0 (no compensation near rest);
    * 2, ``smooth``: ω̂_m/width saturated to ±1 (a linear law near rest);
    * 3, ``error``: sgn ω̂_m where |ω̂_m| > width; near rest, the inner loop's position error
      ``error`` = θ_mr − θ_m over ``error_width`` (rad), saturated to ±1: the compensation pushes the
      way the loop wants the motor to go, so the stiction it cannot see in ω̂_m (the motor is stuck)
      is cancelled from the first count of error, not once the loop's own gain has built up CF
      (the dead zone ±CF/(K·A(1)) in which the motor otherwise sticks and hunts).

    The relay of ``sign`` flips with every sign change of ω̂_m near rest, where the
    backward difference of θ_m is dominated by the loop's own hunting: without friction in the arm it
    alone drives the motor's limit cycle; with it, stick–slip remains (docs/explanation/decisions.md, "The friction limit cycle"). Written with comparisons and abs only, so
    that numpy arrays, the compiled engine's scalars and the C give the same numbers."""
    sgn = (w_hat > 0) * 1.0 - (w_hat < 0) * 1.0
    if law == 0:
        return sgn
    if law == 1:
        return sgn * (abs(w_hat) > width)
    if law == 3:
        x = error / error_width
        near = 0.5 * (abs(x + 1.0) - abs(x - 1.0))
        moving = abs(w_hat) > width
        return sgn * moving + near * (1.0 - moving)
    x = w_hat / width
    return 0.5 * (abs(x + 1.0) - abs(x - 1.0))


def compensation_torque(h, coulomb, theta_m, omega_sign):
    """The motor-angle and friction part of the compensation (4): h_{n+1}·θ_m + CF·sgn(ω̂_m).

    The coupling terms ℋ·Θ are added by the caller (a sum over the masses); the
    whole torque divided by K is the compensation current i_c.
    """
    return h * theta_m + coulomb * omega_sign
