"""The D.C. motor submodel (2), (5) and its exact integration with Coulomb friction.

K·i = J·θ̈_m + V·θ̇_m + C_t + CF·sign(θ̇_m)   (2)

After the compensation (4), i_c = (C_t ± CF)/K, what is left is
θ_m/i = (K/J)/(s(s + V/J))   (5).

Between two instants where the net torque is constant, the motor obeys a linear
first-order equation in ω = θ̇_m, so it is integrated in closed form: ω relaxes
exponentially towards (τ − s·CF)/V with time constant J/V while its sign s is
fixed; the instant ω reaches zero is found exactly; there the motor sticks when
|τ| ≤ CF (static = Coulomb friction, as in the paper) and otherwise restarts in
the direction of τ. No ODE step size, no missed stiction.
"""

from __future__ import annotations

import numpy as np

__all__ = ["zoh", "motor_matrices", "coulomb_friction_step"]


def zoh(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation: x⁺ = Φ·x + Γ·u over a step h."""
    from scipy import linalg

    n, m = A.shape[0], B.shape[1]
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = linalg.expm(M * h)
    return E[:n, :n], E[:n, n:]


def motor_matrices(J: float, V: float, K: float) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of (5) in the state (θ_m, θ̇_m) with the current as input."""
    return np.array([[0.0, 1.0], [0.0, -V / J]]), np.array([[0.0], [K / J]])


def _advance(theta, omega, tau_net_over_J, a, t):
    """Closed-form θ, ω after time t of ω̇ = c − a·ω (c = net torque / J, a = V/J)."""
    if a > 0:
        w_ss = tau_net_over_J / a
        e = np.exp(-a * t)
        omega_t = w_ss + (omega - w_ss) * e
        theta_t = theta + w_ss * t + (omega - w_ss) * (1 - e) / a
    else:
        omega_t = omega + tau_net_over_J * t
        theta_t = theta + omega * t + 0.5 * tau_net_over_J * t * t
    return theta_t, omega_t


def coulomb_friction_step(theta, omega, torque, h: float, J: float, V: float, CF: float):
    """Advance the motor (2) over h with constant applied torque, Coulomb friction CF.

    Parameters
    ----------
    theta, omega
        Motor angle and velocity, arrays of one batch shape.
    torque
        Applied torque K·i − C_t over the step (same shape), constant.
    h
        Step length: a float, or an array broadcasting against ``theta`` (the state
        at several times of one held-torque interval at once: with the torque held,
        the motion has at most one stop, so the closed form holds from the start to
        any time).
    J, V, CF
        Inertia, viscous coefficient, Coulomb (and static) friction torque.

    Returns
    -------
    theta, omega
        After the step. Exact for piecewise-constant torque.
    """
    theta = np.asarray(theta, dtype=float)
    omega = np.asarray(omega, dtype=float)
    tau = np.broadcast_to(np.asarray(torque, dtype=float), theta.shape)
    a = V / J
    s = np.sign(omega)
    # at rest: stick if |τ| ≤ CF, else start in the direction of τ
    at_rest = s == 0
    s = np.where(at_rest, np.where(np.abs(tau) > CF, np.sign(tau), 0.0), s)
    c = (tau - s * CF) / J  # net torque / J while the sign stays s (0 while stuck)
    c = np.where(s == 0, 0.0, c)
    # time at which ω reaches 0 (only when decelerating: s·c < 0 after accounting for damping)
    t_zero = np.full(theta.shape, np.inf)
    moving = s != 0
    if a > 0:
        w_ss = c / a
        # ω(t) = w_ss + (ω0 − w_ss) e^{−a t} = 0 ⇒ e^{−a t} = −w_ss/(ω0 − w_ss), needs w_ss·s < 0
        crosses = moving & (w_ss * s < 0) & (omega * s > 0)
        ratio = np.where(crosses, -w_ss / np.where(crosses, omega - w_ss, 1.0), 1.0)
        t_zero = np.where(crosses & (ratio > 0) & (ratio < 1), -np.log(np.clip(ratio, 1e-300, 1.0)) / a, t_zero)
    else:
        crosses = moving & (c * s < 0) & (omega * s > 0)
        t_zero = np.where(crosses, -omega / np.where(crosses, c, 1.0), t_zero)
    t1 = np.minimum(t_zero, h)
    th1, om1 = _advance(theta, np.where(s == 0, 0.0, omega), c, a, t1)
    om1 = np.where(s == 0, 0.0, om1)
    # those that reached zero inside the step: stick or restart for the remaining time
    hit = t_zero < h
    if np.any(hit):
        rem = h - t1
        s2 = np.where(np.abs(tau) > CF, np.sign(tau), 0.0)
        c2 = np.where(s2 == 0, 0.0, (tau - s2 * CF) / J)
        th2, om2 = _advance(th1, np.zeros_like(om1), c2, a, rem)
        th1 = np.where(hit, th2, th1)
        om1 = np.where(hit, om2, om1)
    return th1, om1
