"""Hwang 1985 (issue 6 foundation): the dynamics (1)/(48) derived from Table 1 vs (48) as printed."""

from __future__ import annotations

import os
import shutil

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from workbench.plants.manipulator import HWANG_TABLE_1, dynamics_48, manipulator_functions

F = manipulator_functions()
RNG = np.random.default_rng(1985)
STATES = [(RNG.uniform(-np.pi, np.pi, 3), RNG.normal(scale=2.0, size=3)) for _ in range(25)]


@pytest.mark.parametrize(("q", "dq"), STATES)
def test_lagrangian_matches_48(q, dq):
    # (48) with c_1's first product read θ̇_1θ̇_2 (docs/papers.md) equals the Lagrangian of Table 1 to 1e-12
    # (absolute, SI: kg·m², N·m); I(q) symmetric positive definite.
    I4, c4, g4 = dynamics_48(q, dq)
    I = np.array(F["I"](q))
    np.testing.assert_allclose(I, I4, atol=1e-12)
    np.testing.assert_allclose(np.array(F["c"](q, dq)).ravel(), c4, atol=1e-12)
    np.testing.assert_allclose(np.array(F["g"](q)).ravel(), g4, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(I) > 0)


def test_c1_as_printed_is_a_slip():
    # (48) prints θ̇_2θ̇_2 in c_1's first term: with θ̇_1 = 0 that term would not vanish, but c_1 must
    # (c_1 = İ_11·θ̇_1 with I_11 the only entry of row 1).
    q, dq = np.array([0.3, 0.7, -0.4]), np.array([0.0, 1.5, 0.0])
    assert np.array(F["c"](q, dq)).ravel()[0] == pytest.approx(0.0, abs=1e-14)
    I4, c4, _ = dynamics_48(q, dq)
    assert c4[0] == pytest.approx(0.0, abs=1e-14)  # our reading
    p = HWANG_TABLE_1
    m2, m3, l2, x2, z3 = p.masses[1], p.masses[2], p.a[1], p.com[1, 0], p.com[2, 2]
    A2 = l2 * (l2 + 2 * x2) + p.gyration[1, 1] ** 2
    printed = (
        (
            -m2 * (A2 - p.gyration[1, 0] ** 2) * np.sin(2 * q[1])
            + m3 * (-(l2**2) * np.sin(2 * q[1]) - 2 * l2 * z3 * np.sin(2 * q[1] + q[2]))
        )
        * dq[1]
        * dq[1]
    )
    assert abs(printed) > 0.1  # the printed product would put a spurious torque on joint 1


def test_counterweighted_link_2_as_printed():
    # docs/papers.md asks whether x̄_2 = −51.87 cm is a slip: the Lagrangian of Table 1 *with* that value
    # reproduces (48)'s I_22 and g_2 (tested above), so it is a counterweighted link, not a slip.
    p = HWANG_TABLE_1
    assert p.a[1] + p.com[1, 0] < 0  # the centre of link 2 lies behind joint 2


def test_energy_is_conserved_when_unforced():
    # T = 0: I q̈ = −c + g conserves kinetic + potential energy (DOP853 at rtol 1e-11; relative 1e-8).
    def rhs(t, x):
        q, dq = x[:3], x[3:]
        I = np.array(F["I"](q))
        return np.concatenate([dq, np.linalg.solve(I, -np.array(F["c"](q, dq)).ravel() + np.array(F["g"](q)).ravel())])

    x0 = np.array([0.2, -0.5, 0.9, 0.5, -1.0, 2.0])
    sol = solve_ivp(rhs, (0, 2.0), x0, method="DOP853", rtol=1e-11, atol=1e-12, dense_output=False)
    E = [float(F["energy"](x[:3], x[3:])) for x in sol.y.T]
    assert np.ptp(E) <= 1e-8 * max(1.0, abs(E[0]))


def test_hand_jacobian_against_finite_differences():
    f = manipulator_functions(hand=np.array([0.0, 0.0, 0.30]))  # an assumed hand point (Fig. 2 is missing)
    q = np.array([0.4, -0.8, 1.1])
    J = np.array(f["J"](q))
    h = 1e-6
    Jfd = np.stack(
        [(np.array(f["r"](q + h * e)).ravel() - np.array(f["r"](q - h * e)).ravel()) / (2 * h) for e in np.eye(3)], axis=1
    )
    np.testing.assert_allclose(J, Jfd, atol=1e-8)


def test_the_buffered_kinematics_are_casadis_call():
    # The joint path's Newton steps read r(q) and J(q) through casadi's Function.buffer (plants/manipulator.py),
    # from casadi's generated C where a compiler is: the same numbers to the last bit as the virtual machine's
    # call with its conversions, J's structural zero included, for one joint vector and for many; and
    # (dJ/dt)·q̇ alike.
    from workbench.plants.manipulator import HWANG_TABLE_1, manipulator_functions, rJ_one

    F = manipulator_functions(HWANG_TABLE_1, hand=np.array([0.0, 0.0, 0.1]))
    if not F["rJ_many"].available:
        pytest.skip("casadi without Function.buffer (< 3.8): the call runs")
    rng = np.random.default_rng(3)
    for m in (1, 5, 200, 5):
        qs = rng.uniform(-np.pi, np.pi, (m, 3))
        r, J = (np.asarray(x) for x in F["rJ"].map(m)(qs.T))
        want_r, want_J = r.T, J.reshape(3, m, 3).transpose(1, 0, 2)
        got_r, got_J = F["rJ_many"](qs)
        assert np.array_equal(got_r, want_r) and np.array_equal(got_J, want_J)
    r, J = rJ_one(F, qs[0])
    assert np.array_equal(r, want_r[0]) and np.array_equal(J, want_J[0]) and np.any(J == 0.0)
    compiler = (shutil.which("cc") or shutil.which("gcc")) and not os.environ.get("WORKBENCH_NO_COMPILE")
    if compiler:  # the C was compiled (else the virtual machine runs, and the comparisons below are trivial)
        assert F["rJ_many"]._dense.class_name() == "External" and F["Jdot_dq_numeric"].class_name() == "External"
    qs, dqs = rng.uniform(-np.pi, np.pi, (300, 3)), rng.normal(size=(300, 3))
    want = np.asarray(F["Jdot_dq"].map(300)(qs.T, dqs.T))
    assert np.array_equal(np.asarray(F["Jdot_dq_numeric"].map(300)(qs.T, dqs.T)), want)
