"""The sampled motor-position loop of Fig. 3, batched.

Interconnection (docs/explanation/decisions.md, "The inner loop"):

    e(k) = θ_mr(k) − B(z)·θ_m(k),     B(z) = b0 + b1·z⁻¹
    v(k) = A(z)·e(k),                 A(z) = a0 + a1·z⁻¹
    i(k) = sat(v(k − d) + i_c(k)),    d = the computation delay in samples

held by a zero-order hold for one period. B(1) = 1 makes θ_m → θ_mr for the
type-1 motor (5); A(1) = 15 A/rad is the loop gain. :func:`inner_controller_step`
serves the inner loop's design (the motor alone, a batch of candidate controllers);
the whole-arm engine compiles the same law (:mod:`workbench.control.laws`,
one definition), and tests/test_engine.py checks that the two give the same motor
loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.control.inner import InnerState, fig3_initial, fig3_step
from workbench.plants.motor import coulomb_friction_step, motor_matrices, zoh

#: Relative tolerance on the current limit: within it, the limit counts as met.
LIMIT_TOL = 1e-9

__all__ = [
    "LIMIT_TOL",
    "InnerControllerState",
    "inner_controller_init",
    "inner_controller_step",
    "MotorStepResponse",
    "motor_step_responses",
]


InnerControllerState = InnerState  # the state of Fig. 3 (workbench.control.inner), one definition


def inner_controller_init(batch: int, delay: int, y0=0.0) -> InnerState:
    return fig3_initial(batch, delay, y0)


def inner_controller_step(state: InnerState, r, y, A: np.ndarray, B: np.ndarray, delayed=0.0):
    """One sample of Fig. 3: returns (new state, (v + ``delayed``)(k − d)), the current before what
    is added undelayed and saturation (:func:`workbench.control.inner.fig3_step`; ``A`` and ``B``
    are (batch, 2) arrays or (2,))."""
    return fig3_step(state, r, y, A, B, delayed)


@dataclass(frozen=True, eq=False)
class MotorStepResponse:
    """Step responses of the motor loop, one row per batch member.

    ``t``/``theta`` on the fine grid (``substeps`` points per period), ``current``
    per period (the held, clipped value), ``command`` the current the loop asked
    for before the amplifier clipped it, ``t_samples`` the sampling instants.
    """

    t: np.ndarray
    theta: np.ndarray
    t_samples: np.ndarray
    current: np.ndarray
    command: np.ndarray
    saturated: np.ndarray


def motor_step_responses(
    A: np.ndarray,
    B: np.ndarray,
    *,
    step: float,
    period: float,
    delay: int,
    J: float,
    V: float,
    K: float,
    current_limit: float,
    coulomb: float = 0.0,
    compensate: bool = True,
    compensation_delayed: bool = True,
    horizon: float = 0.3,
    substeps: int = 10,
) -> MotorStepResponse:
    """Simulate θ_mr = ``step``·u(t) for a batch of controllers (A, B: (batch, 2)).

    The motor (2) is integrated exactly (:func:`coulomb_friction_step`); with
    ``compensate`` the loop adds i_c = CF·sign(θ̂̇_m)/K of (4), the velocity
    estimated by the difference (17), through the computation delay with A(z)'s output when
    ``compensation_delayed`` (Sec. 6.1.1), else undelayed; the amplifier clips the total current.
    The beam is absent (its coupling torque is compensated exactly by (4)).
    Without friction the motor is linear and every fine-grid point of a period is
    produced at once from the exact ZOH maps (same result, ten times fewer steps).
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    B = np.atleast_2d(np.asarray(B, dtype=float))
    batch = A.shape[0]
    n = int(round(horizon / period))
    h = period / substeps
    theta = np.zeros(batch)
    omega = np.zeros(batch)
    st = inner_controller_init(batch, delay)
    thetas = np.empty((batch, n * substeps + 1))
    currents = np.empty((batch, n))
    commands = np.empty((batch, n))
    sat = np.zeros(batch, dtype=bool)
    thetas[:, 0] = theta
    prev_sample = theta.copy()
    linear = coulomb == 0.0
    hs = h * np.arange(1, substeps + 1)[None, :]  # the fine grid inside a period
    if linear:
        Ac, Bc = motor_matrices(J, V, K)
        maps = [zoh(Ac, Bc, h * (j + 1)) for j in range(substeps)]
        Phis = np.stack([m[0] for m in maps])  # (substeps, 2, 2)
        Gams = np.stack([m[1][:, 0] for m in maps])  # (substeps, 2)
        x = np.zeros((batch, 2))
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(n):
            ic = 0.0
            if compensate and coulomb > 0:
                ic = coulomb * np.sign(theta - prev_sample) / K
            prev_sample = theta.copy()
            if compensation_delayed:
                st, i_cmd = inner_controller_step(st, step, theta, A, B, delayed=ic)
            else:
                st, v = inner_controller_step(st, step, theta, A, B)
                i_cmd = v + ic
            i = np.clip(i_cmd, -current_limit, current_limit)
            sat |= np.abs(i_cmd) > current_limit * (1 + LIMIT_TOL)
            currents[:, k] = i
            commands[:, k] = i_cmd
            if linear:
                xs = np.einsum("sij,bj->bsi", Phis, x) + Gams[None, :, :] * i[:, None, None]
                thetas[:, k * substeps + 1 : (k + 1) * substeps + 1] = xs[:, :, 0]
                x = xs[:, -1, :]
                theta = x[:, 0]
                continue
            # the whole period at once: with the torque held, the closed form of
            # coulomb_friction_step holds from the period's start to any time in it
            th, om = coulomb_friction_step(theta[:, None], omega[:, None], (K * i)[:, None], hs, J, V, coulomb)
            thetas[:, k * substeps + 1 : (k + 1) * substeps + 1] = th
            theta, omega = th[:, -1], om[:, -1]
    t = np.arange(n * substeps + 1) * h
    return MotorStepResponse(
        t=t, theta=thetas, t_samples=np.arange(n) * period, current=currents, command=commands, saturated=sat
    )
