"""Rigid 3-DOF manipulator of Hwang 1985 (Table 1): kinematics and dynamics (1)/(48).

Foundation for issue 6 (not yet wired to the design files or the CLI).

Kinematics: standard Denavit–Hartenberg, T_i = Rz(θ_i)·Tz(s_i)·Tx(a_i)·Rx(α_i),
with Table 1's angle offsets (θ_1 + π, θ_2 + π, θ_3 + π/2). Each link carries its
mass m_i at the centre (x̄_i, ȳ_i, z̄_i) of its own frame and radii of gyration
k_i11, k_i22, k_i33 about the axes of that frame through its origin (that is what
(48) uses: I_33 = m_3·k_322² is link 3 about the joint-3 axis y_3 = z_2 through the
frame origin, and I_22 holds m_2·[l_2(l_2 + 2x̄_2) + k²], the parallel-axis shift
from the frame origin to joint 2).

Dynamics by Lagrange, derived symbolically with casadi:
T = Σ ½·m_i·|v_ci|² + ½·ω_iᵀ·R_i·I_ci·R_iᵀ·ω_i, V = Σ m_i·g·z_ci, and (1)
I(q)q̈ = −c(q, q̇) + g(q) + T with c = İq̇ − ∂T/∂q and g = −∂V/∂q.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ManipulatorParams", "HWANG_TABLE_1", "manipulator_functions", "dynamics_48"]


@dataclass(frozen=True, eq=False)
class ManipulatorParams:
    """Table 1 in SI units (m, kg)."""

    a: np.ndarray
    s: np.ndarray
    alpha: np.ndarray
    offset: np.ndarray
    masses: np.ndarray
    com: np.ndarray  # (3 links, 3): x̄, ȳ, z̄ in the link's frame
    gyration: np.ndarray  # (3 links, 3): k_i11, k_i22, k_i33
    gravity: float = 9.81


#: Table 1 of Hwang 1985, cm converted to m.
HWANG_TABLE_1 = ManipulatorParams(
    a=np.array([0.0, 0.30, 0.0]),
    s=np.array([0.40, 0.0, 0.0]),
    alpha=np.array([np.pi / 2, 0.0, np.pi / 2]),
    offset=np.array([np.pi, np.pi, np.pi / 2]),
    masses=np.array([16.7, 4.86, 3.12]),
    com=np.array([[0.0, -0.20, 0.0], [-0.5187, 0.0, 0.0], [0.0, 0.0, 0.108]]),
    gyration=np.array([[0.21, 0.10, 0.21], [0.061, 0.536, 0.536], [0.178, 0.178, 0.036]]),
)


def _dh(ca, theta, s, a, alpha):
    ct, st = ca.cos(theta), ca.sin(theta)
    cal, sal = np.cos(alpha), np.sin(alpha)
    return ca.vertcat(
        ca.horzcat(ct, -st * cal, st * sal, a * ct),
        ca.horzcat(st, ct * cal, -ct * sal, a * st),
        ca.horzcat(0, sal, cal, s),
        ca.horzcat(0, 0, 0, 1),
    )


def manipulator_functions(p: ManipulatorParams = HWANG_TABLE_1, hand: np.ndarray | None = None):
    """casadi Functions ``I(q)``, ``c(q, dq)``, ``g(q)``, ``energy(q, dq)`` and, with a
    ``hand`` point given in frame 3, ``r(q)`` and ``J(q)``."""
    import casadi as ca

    q = ca.SX.sym("q", 3)
    dq = ca.SX.sym("dq", 3)
    T = ca.SX.eye(4)
    z_axes = [ca.DM([0, 0, 1])]
    kin = 0
    pot = 0
    frames = []
    for i in range(3):
        T = T @ _dh(ca, q[i] + p.offset[i], p.s[i], p.a[i], p.alpha[i])
        frames.append(T)
        R = T[:3, :3]
        c_local = ca.DM(p.com[i])
        pc = T[:3, 3] + R @ c_local
        vc = ca.jacobian(pc, q) @ dq
        w = sum((z_axes[j] * dq[j] for j in range(i + 1)), ca.SX.zeros(3))
        z_axes.append(R[:, 2])
        m = p.masses[i]
        k = p.gyration[i]
        I_origin = np.diag(m * k**2)
        c = p.com[i]
        I_c = I_origin - m * (np.dot(c, c) * np.eye(3) - np.outer(c, c))  # parallel-axis to the centre
        kin += 0.5 * m * ca.dot(vc, vc) + 0.5 * ca.dot(w, R @ ca.DM(I_c) @ R.T @ w)
        pot += m * p.gravity * pc[2]
    Iq = ca.hessian(kin, dq)[0]
    dTdq = ca.gradient(kin, q)
    Idot_dq = ca.jacobian(Iq @ dq, q) @ dq
    out = {
        "I": ca.Function("I", [q], [Iq]),
        "c": ca.Function("c", [q, dq], [Idot_dq - dTdq]),
        "g": ca.Function("g", [q], [-ca.gradient(pot, q)]),
        "energy": ca.Function("energy", [q, dq], [kin + pot]),
    }
    if hand is not None:
        r = frames[-1][:3, 3] + frames[-1][:3, :3] @ ca.DM(hand)
        out["r"] = ca.Function("r", [q], [r])
        out["J"] = ca.Function("J", [q], [ca.jacobian(r, q)])
    return out


def dynamics_48(q: np.ndarray, dq: np.ndarray, p: ManipulatorParams = HWANG_TABLE_1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """I, c, g of (48) as printed, with two readings (NOTES.md): c_1's first product is
    θ̇_1θ̇_2 (printed θ̇_2θ̇_2), and k_i jj subscripts as k_{i,jj} (k_222 ≡ k_233 here)."""
    t1, t2, t3 = q
    d1, d2, d3 = dq
    m1, m2, m3 = p.masses
    l2 = p.a[1]
    x2 = p.com[1, 0]
    z3 = p.com[2, 2]
    k122 = p.gyration[0, 1]
    k211, k222 = p.gyration[1, 0], p.gyration[1, 1]
    k311, k322, k333 = p.gyration[2]
    A2 = l2 * (l2 + 2 * x2) + k222**2
    c2, s2 = np.cos(t2), np.sin(t2)
    c23, s23 = np.cos(t2 + t3), np.sin(t2 + t3)
    I = np.zeros((3, 3))
    I[0, 0] = (
        m1 * k122**2
        + m2 * (A2 * c2**2 + k211**2 * s2**2)
        + m3 * (l2**2 * c2**2 + 2 * l2 * z3 * c2 * c23 + k311**2 * c23**2 + k333**2 * s23**2)
    )
    I[1, 1] = m2 * A2 + m3 * (l2**2 + 2 * l2 * z3 * np.cos(t3) + k322**2)
    I[1, 2] = I[2, 1] = m3 * (l2 * z3 * np.cos(t3) + k322**2)
    I[2, 2] = m3 * k322**2
    c = np.zeros(3)
    c[0] = (
        -m2 * (A2 - k211**2) * np.sin(2 * t2)
        + m3 * (-(l2**2) * np.sin(2 * t2) - 2 * l2 * z3 * np.sin(2 * t2 + t3) + (k333**2 - k311**2) * np.sin(2 * (t2 + t3)))
    ) * d1 * d2 - 2 * m3 * (l2 * z3 * c2 + (k311**2 - k333**2) * c23) * s23 * d1 * d3
    c[1] = (
        (
            m2 * (l2 * (l2 + 2 * x2) - k211**2 + k222**2) * s2 * c2
            + m3 * (l2**2 * s2 * c2 + l2 * z3 * np.sin(2 * t2 + t3) + (k311**2 - k333**2) * s23 * c23)
        )
        * d1**2
        - m3 * l2 * z3 * np.sin(t3) * d3**2
        - 2 * m3 * l2 * z3 * np.sin(t3) * d2 * d3
    )
    c[2] = m3 * (l2 * z3 * c2 + (k311**2 - k333**2) * c23) * s23 * d1**2 + m3 * l2 * z3 * np.sin(t3) * d2**2
    g = p.gravity * np.array([0.0, m2 * (l2 + x2) * c2 + m3 * (l2 * c2 + z3 * c23), m3 * z3 * c23])
    return I, c, g
