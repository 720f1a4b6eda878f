"""The Kalman filter of a flexible arm measured by the sensors it has (``[sensors] measured``).

The filter (:class:`~workbench.control.observer.Observer`) runs at the inner period on the
nominal arm (1)–(3), moving, with a zero-order hold — the model the whole-loop analysis
samples (:func:`workbench.analysis.period_map.sampled_arm`). Its gain is the steady-state Kalman
gain for

    z(k+1) = A·z(k) + b·(i(k) + w(k)) + G·a(k),   y(k) = C·z(k) + D·i(k−1) + v(k),
    w ~ N(0, q²),  a ~ N(0, q_b²·I_n),  v ~ N(0, diag(σ²)),

q the ``process_noise`` (an unmodelled current: by default CF/K, what the friction
compensation (4) gets wrong at most), a an unmodelled acceleration of each mass held over
the step (``beam_noise``: a payload or a stiffness unlike the model's; G its zero-order-hold
columns), σ the sensors' noise: the encoder's quantisation q_e/√12, ``strain_noise``,
``acceleration_noise``. Without ``beam_noise`` the filter would estimate the beam's modes no
faster than they ring (a current disturbance drives them only through the motor: as q grows
their filter poles go to the plant's lightly damped zeros, measured on the two-mass arm). P, the prediction's covariance, solves the
discrete algebraic Riccati equation (scipy's ``solve_discrete_are``, python-control's
``dlqe`` gives the same: a test); L = P·Cᵀ·(C·P·Cᵀ + R)⁻¹ is the gain of the filtered
estimate (the "current estimator": the sample of step k corrects the estimate step k uses).
"""

from __future__ import annotations

import numpy as np

from workbench.control.observer import Observer
from workbench.errors import DesignError
from workbench.plants.arm import arm_generator

__all__ = ["arm_observer", "sensor_rows", "default_process_noise"]


def sensor_rows(spec, sensors, M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(C (p, d), D (p,)): the rows of ``sensors`` on the arm state z, and the current's
    feedthrough, from the arm's generator ``M`` (d+2, d+2) of ż = M·(z, i, σ·CF)."""
    n = spec.arm.n
    d = 2 + 2 * n
    C = np.zeros((len(sensors), d))
    D = np.zeros(len(sensors))
    H = np.asarray(spec.arm.coupling, dtype=float)
    for r, s in enumerate(sensors):
        if s == "theta_m":
            C[r, 0] = 1.0
        elif s == "root_strain":  # C_t = ℋ·Θ + h_{n+1}·θ_m (3)
            C[r, 2 : 2 + n] = H[:n]
            C[r, 0] = H[n]
        elif s == "tip_acceleration":  # Θ̈_n: the generator's row of Θ̇_n
            C[r] = M[1 + 2 * n, :d]
            D[r] = M[1 + 2 * n, d]
        else:
            raise ValueError(s)
    return C, D


def default_process_noise(spec) -> float:
    """q, A: the file's ``process_noise``, or CF/K (1 % of the current limit without friction)."""
    s, motor = spec.sensors, spec.motor
    if s.process_noise > 0:
        return float(s.process_noise)
    if motor.coulomb > 0:
        return float(motor.coulomb / motor.torque_constant)
    return 0.01 * float(motor.current_limit)


def arm_observer(spec) -> Observer | None:
    """The Kalman filter of the arm of ``spec`` for its ``[sensors] measured`` (None when Θ is measured).

    Raises
    ------
    DesignError
        When the sensors cannot see the arm (the Riccati equation has no stabilising solution:
        an unobservable mode on or outside the unit circle).
    """
    from scipy import linalg

    sens = spec.sensors
    if not sens.observer:
        return None
    arm, motor = spec.arm, spec.motor
    M = arm_generator(
        np.asarray(arm.masses, dtype=float), arm.stiffness, arm.input, arm.coupling,
        motor.inertia, motor.viscous, motor.torque_constant, 1.0,
    )[0]  # fmt: skip
    d = M.shape[0] - 2
    n = arm.n
    Mg = np.zeros((d + 1 + n, d + 1 + n))  # the arm, the current and a unit acceleration of each mass, held
    Mg[:d, : d + 1] = M[:d, : d + 1]
    Mg[2 + n + np.arange(n), d + 1 + np.arange(n)] = 1.0
    E = linalg.expm(Mg * spec.inner.period)
    A, b, G = E[:d, :d], E[:d, d], E[:d, d + 1 :]
    sensors = tuple(sens.measured)
    C, D = sensor_rows(spec, sensors, M)
    sigma = {"theta_m": sens.encoder_resolution / np.sqrt(12.0), "root_strain": sens.strain_noise,
             "tip_acceleration": sens.acceleration_noise}  # fmt: skip
    noise = tuple(float(sigma[s]) for s in sensors)
    R = np.diag(np.square(noise))
    q = default_process_noise(spec)
    Q = q * q * np.outer(b, b) + sens.beam_noise**2 * G @ G.T
    try:
        P = linalg.solve_discrete_are(A.T, C.T, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(
            f"the sensors {list(sensors)} do not see the arm: no Kalman filter ({exc})",
            file=spec.path, key="sensors.measured", expected="a strain gauge or an accelerometer beside the encoder",
        ) from None  # fmt: skip
    L = P @ C.T @ np.linalg.inv(C @ P @ C.T + R)
    obs = Observer(
        sensors=sensors,
        period=float(spec.inner.period),
        A=A,
        b=b,
        C=C,
        D=D,
        L=L,
        noise=noise,
        process_noise=q,
        beam_noise=float(sens.beam_noise),
    )
    if not np.max(np.abs(obs.poles)) < 1.0:
        raise DesignError(
            f"the Kalman filter of {list(sensors)} is not stable (|z| = {np.max(np.abs(obs.poles)):.6g})",
            file=spec.path, key="sensors.measured", expected="sensors that see every mode of the arm",
        )  # fmt: skip
    return obs
