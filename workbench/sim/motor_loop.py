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

import functools
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from workbench.arrays import readonly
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
    compiled: bool = False,
) -> MotorStepResponse:
    """Simulate θ_mr = ``step``·u(t) for a batch of controllers (A, B: (batch, 2)).

    The motor (2) is integrated exactly (:func:`coulomb_friction_step`); with
    ``compensate`` the loop adds i_c = CF·sign(θ̂̇_m)/K of (4), the velocity
    estimated by the difference (17), through the computation delay with A(z)'s output when
    ``compensation_delayed`` (Sec. 6.1.1), else undelayed; the amplifier clips the total current.
    The beam is absent (its coupling torque is compensated exactly by (4)).
    Without friction the motor is linear and every fine-grid point of a period is
    produced at once from the exact ZOH maps (same result, ten times fewer steps); ``compiled``
    runs that loop as one numba kernel (the inner loop's optimisation, thousands of batches: its
    first call in a process costs numba's start, ~0.9 s, so one design's analysis keeps numpy's
    loop); the two give the same bits (tests/test_inner_loop.py).
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    B = np.atleast_2d(np.asarray(B, dtype=float))
    batch = A.shape[0]
    n = int(round(horizon / period))
    h = period / substeps
    thetas = np.empty((batch, n * substeps + 1))
    currents = np.empty((batch, n))
    commands = np.empty((batch, n))
    sat = np.zeros(batch, dtype=bool)
    thetas[:, 0] = 0.0
    linear = coulomb == 0.0
    hs = h * np.arange(1, substeps + 1)[None, :]  # the fine grid inside a period
    loop = _Loop(float(step), int(delay), float(current_limit), bool(compensate), bool(compensation_delayed))
    out = _Out(thetas, currents, commands, sat)
    if linear:
        Phis, Gams = _fine_maps(float(J), float(V), float(K), float(h), int(substeps))
        run = _linear_kernel() if compiled else _linear_responses_numpy
        run(A, B, loop, Phis, Gams, out)
    else:
        _responses(A, B, loop, _Motor(float(J), float(V), float(K), float(coulomb)), hs, out)
    t = np.arange(n * substeps + 1) * h
    return MotorStepResponse(
        t=t, theta=thetas, t_samples=np.arange(n) * period, current=currents, command=commands, saturated=sat
    )


class _Loop(NamedTuple):
    """The inner loop's settings for the step-response kernels."""

    step: float  # θ_mr
    delay: int  # the computation delay, periods
    current_limit: float  # the amplifier's clip
    compensate: bool  # the compensation (4) of Coulomb friction
    compensation_delayed: bool  # (4) through the delay with A(z)'s output (Sec. 6.1.1)


class _Motor(NamedTuple):
    """The motor (2) with Coulomb friction."""

    J: float
    V: float
    K: float
    coulomb: float


class _Out(NamedTuple):
    """The batch's records, written in place: θ_m on the fine grid, the current and the command per
    period, whether the amplifier clipped."""

    thetas: np.ndarray  # (batch, n·substeps + 1)
    currents: np.ndarray  # (batch, n)
    commands: np.ndarray
    sat: np.ndarray  # (batch,) bool


@functools.lru_cache(maxsize=64)
def _fine_maps(J: float, V: float, K: float, h: float, substeps: int) -> tuple[np.ndarray, np.ndarray]:
    """The motor's exact ZOH maps (Φ(jh), Γ(jh)) to each fine-grid point j = 1..substeps of a period:
    (substeps, 2, 2) and (substeps, 2), read-only (kept: an optimisation asks for the same motor's
    thousands of times)."""
    Ac, Bc = motor_matrices(J, V, K)
    maps = [zoh(Ac, Bc, h * (j + 1)) for j in range(substeps)]
    return readonly(np.stack([m[0] for m in maps])), readonly(np.stack([m[1][:, 0] for m in maps]))


def _linear_responses_numpy(A, B, loop, Phis, Gams, out):
    """The loop without friction in numpy, period by period for the whole batch: Fig. 3, the delay line,
    the clip, every fine point of the period from the exact ZOH maps at once."""
    step, delay, current_limit = loop.step, loop.delay, loop.current_limit
    thetas, currents, commands, sat = out
    batch, n = currents.shape
    substeps = Gams.shape[0]
    x = np.zeros((batch, 2))
    st = inner_controller_init(batch, delay)
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(n):
            st, i_cmd = inner_controller_step(st, step, x[:, 0], A, B, delayed=0.0)
            i = np.clip(i_cmd, -current_limit, current_limit)
            sat |= np.abs(i_cmd) > current_limit * (1 + LIMIT_TOL)
            currents[:, k] = i
            commands[:, k] = i_cmd
            xs = np.einsum("sij,bj->bsi", Phis, x) + Gams[None, :, :] * i[:, None, None]
            thetas[:, k * substeps + 1 : (k + 1) * substeps + 1] = xs[:, :, 0]
            x = xs[:, -1, :]


def _responses(A, B, loop, motor, hs, out):
    """The general loop (Coulomb friction, its compensation (4)): one period of the whole batch at a time,
    the motor by the closed form of :func:`coulomb_friction_step` from the period's start to each fine point."""
    step, delay, current_limit = loop.step, loop.delay, loop.current_limit
    compensate, compensation_delayed = loop.compensate, loop.compensation_delayed
    J, V, K, coulomb = motor
    thetas, currents, commands, sat = out
    batch, n = currents.shape
    substeps = hs.shape[1]
    theta = np.zeros(batch)
    omega = np.zeros(batch)
    prev_sample = theta.copy()
    st = inner_controller_init(batch, delay)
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
            th, om = coulomb_friction_step(theta[:, None], omega[:, None], (K * i)[:, None], hs, J, V, coulomb)
            thetas[:, k * substeps + 1 : (k + 1) * substeps + 1] = th
            theta, omega = th[:, -1], om[:, -1]


@functools.cache
def _linear_kernel():
    """:func:`_linear_responses` compiled (numba is imported here: a design that does not optimise, and a
    sweep's parent, never import it for this module)."""
    import numba

    return numba.njit(cache=True)(_linear_responses)


def _linear_responses(A, B, loop, Phis, Gams, out):  # pragma: no cover - compiled
    """The loop without friction (what the inner loop's optimisation simulates, thousands of times): Fig. 3
    (:func:`workbench.control.laws.fig3_error`, :func:`~workbench.control.laws.fig3_current`, the delay
    line, the amplifier's clip) and every fine point of a period from the exact ZOH maps, member by member.
    Compiled without contraction: the same roundings as numpy's loop (tests/test_inner_loop.py)."""
    step, delay, current_limit = loop.step, loop.delay, loop.current_limit
    thetas, currents, commands, sat = out.thetas, out.currents, out.commands, out.sat
    batch, n = currents.shape
    substeps = Gams.shape[0]
    line = np.zeros(max(delay, 1))
    top = current_limit * (1 + LIMIT_TOL)
    for b in range(batch):
        a0, a1, b0, b1 = A[b, 0], A[b, 1], B[b, 0], B[b, 1]
        x0 = 0.0
        x1 = 0.0
        th_prev = 0.0
        e_prev = 0.0
        for j in range(delay):
            line[j] = 0.0
        for k in range(n):
            e = step - (b0 * x0 + b1 * th_prev)
            v = (a0 * e + a1 * e_prev) + 0.0
            if delay > 0:
                out = line[0]
                for j in range(delay - 1):
                    line[j] = line[j + 1]
                line[delay - 1] = v
                v = out
            th_prev = x0
            e_prev = e
            i = v
            if v < -current_limit:
                i = -current_limit
            elif v > current_limit:
                i = current_limit
            if abs(v) > top:
                sat[b] = True
            currents[b, k] = i
            commands[b, k] = v
            y0 = x0
            y1 = x1
            for s in range(substeps):
                z0 = (Phis[s, 0, 0] * y0 + Phis[s, 0, 1] * y1) + Gams[s, 0] * i
                z1 = (Phis[s, 1, 0] * y0 + Phis[s, 1, 1] * y1) + Gams[s, 1] * i
                thetas[b, k * substeps + 1 + s] = z0
                x0 = z0
                x1 = z1
