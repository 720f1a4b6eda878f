"""Constraint-aware feedforward by QP (issue 9): closed form, bounds, the analytic filter beside it."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.control.profiles import make_profile
from workbench.control.qp_feedforward import SUB, _sampled, qp_feedforward, sampled_response, unconstrained_solution


def test_qp_matches_closed_form_least_squares(two_mass):
    # Bounds that cannot bind: OSQP's answer is the equality-constrained least squares (KKT solve),
    # to 1e-6 rad (OSQP at eps 1e-9, polished).
    prof = make_profile("quasi-parabolic", 0.2, 0.12, 0.006)
    q = qp_feedforward(two_mass, prof, motor_max=1e3, rate_max=1e6, effort_weight=1e-4, tail=0.06)
    arm, T = two_mass.spec.arm, two_mass.spec.outer.period
    N = len(q.u)
    Phi, Gam = _sampled(arm, float(arm.masses[-1]), T)
    G, F = sampled_response(Phi, Gam, arm.n, N, tuple(_sampled(arm, float(arm.masses[-1]), T * f) for f in SUB))
    t_fine = (np.arange(N)[:, None] + np.array([*SUB, 1.0])[None, :]).ravel() * T
    r = prof.derivatives(t_fine)[0]
    u = unconstrained_solution(G, F, r, np.r_[np.full(arm.n, 0.2), np.zeros(arm.n)], 0.2, 1e-4, N)
    assert not q.binding
    np.testing.assert_allclose(q.u, u, atol=1e-6)


def test_bounds_hold_and_the_analytic_filter_is_flagged(two_mass):
    prof = make_profile("quasi-parabolic", 0.2, 0.4, 0.006)
    q = qp_feedforward(two_mass, prof, motor_max=0.5, rate_max=5.0)
    assert q.status == "solved" and q.binding
    assert q.peak_motor <= 0.5 + 1e-6 and q.peak_rate <= 5.0 + 1e-5
    assert q.analytic_violates  # the analytic filter asks ~56 rad/s
    assert q.u[-1] == pytest.approx(0.2, abs=1e-6)  # rest at the goal


def test_unbounded_qp_tracks_the_move_better_than_the_analytic_filter(two_mass):
    # (11) is optimal among LTI filters for P_p = 2/s³; for the actual move, with bounds that do
    # not bind, the QP's cost (10) (sampled at T/4) is lower (README: they answer different questions).
    prof = make_profile("quasi-parabolic", 0.2, 0.4, 0.006)
    q = qp_feedforward(two_mass, prof, motor_max=1e3, rate_max=1e6, effort_weight=1e-5)
    assert not q.binding
    assert q.cost < q.cost_analytic


def test_infeasible_bounds_are_bad_input(two_mass):
    from workbench.errors import DesignError

    prof = make_profile("quasi-parabolic", 0.2, 0.4, 0.006)
    with pytest.raises(DesignError, match="no motor command"):
        qp_feedforward(two_mass, prof, motor_max=0.1, rate_max=5.0)  # cannot reach 0.2 rad at all


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6])
def test_every_design_step_for_n_masses(n):
    # Issue 9: arms from geometry with 1..6 masses go through the whole design (LQR, feedforward).
    import workbench

    text = (
        f'[design]\nname = "n{n}"\ntitle = "n = {n}"\nkind = "flexible-arm"\n'
        f"[arm]\nmasses = {[0.05] * (n - 1) + [0.1]}\nlengths = {[0.6 / n] * n}\nEI = 2.0\n"
        f"[outer]\nperiod = 0.006\nR1 = {[1.0] * n + [0.0] * n}\nR2 = 1.0\n"
    )
    res = workbench.design(workbench.parse_design(text))
    assert np.all(res.outer.closed_loop_poles.real < 0)
    assert res.feedforward.filter(0.0) == pytest.approx(1.0)
    assert len(res.feedforward.nmp_zeros) == int(np.sum(res.plant.tip_zeros.real > 0))


def _shipped_qp(two_mass, effort_weight):
    f = two_mass.spec.feedforward
    prof = make_profile("quasi-parabolic", 0.2, 0.4, 0.006)
    return prof, qp_feedforward(two_mass, prof, motor_max=f.motor_max, rate_max=f.rate_max, effort_weight=effort_weight)


def test_the_exact_optimum_satisfies_kkt_and_beats_osqp(two_mass):
    # The engine's QP answer is the exact optimum (Goldfarb–Idnani from OSQP's active set): feasible to
    # TOL, active multipliers ≥ 0, stationary, and no costlier than OSQP's own point; from a cold start
    # and from another payload's active set the same bits.
    from workbench.control.qp_feedforward import qp_problem
    from workbench.control.qp_solver import TOL, dual_active_set

    f = two_mass.spec.feedforward
    prof, nominal = _shipped_qp(two_mass, f.effort_weight)
    for m in (0.07, 0.12136, 0.2, 0.35):  # lb, over payload_range
        prob = qp_problem(
            two_mass.spec.arm, prof, 0.006, m, motor_max=f.motor_max, rate_max=f.rate_max, effort_weight=f.effort_weight
        )
        rate = f.rate_max * 0.006
        warm = dual_active_set(prob.P, prob.q, prob.E, prob.e, f.motor_max, rate, nominal.active)
        cold = dual_active_set(prob.P, prob.q, prob.E, prob.e, f.motor_max, rate, ())
        assert warm is not None and cold is not None
        np.testing.assert_array_equal(warm.u, cold.u)
        u = warm.u
        du = np.diff(np.concatenate([[0.0], u]))
        assert np.all(np.abs(du) <= rate + TOL) and np.all(np.abs(u) <= f.motor_max + TOL)
        np.testing.assert_allclose(prob.E @ u, prob.e, rtol=0, atol=1e-12)
        assert np.all(warm.multipliers >= -1e-12)
        # stationarity: P·u + q = N_Wᵀλ (the working rows' normals, the equalities' multipliers free)
        g = prob.P @ u + prob.q
        for j, lam in zip(warm.active, warm.multipliers, strict=True):
            i, s = j % (2 * len(u)), (1.0 if j < 2 * len(u) else -1.0)
            n = np.zeros(len(u))
            if i < len(u):
                n[i] = s
            else:
                n[i - len(u)] = s
                if i > len(u):
                    n[i - len(u) - 1] = -s
            g -= lam * n
        eq = np.linalg.lstsq(prob.E.T, g, rcond=None)  # what is left must be in the equalities' span
        assert np.max(np.abs(g - prob.E.T @ eq[0])) < 1e-9 * np.max(np.abs(prob.q))
        o = qp_feedforward(two_mass, prof, tip_mass=m, motor_max=f.motor_max, rate_max=f.rate_max, effort_weight=f.effort_weight)
        np.testing.assert_array_equal(o.u, u)  # qp_feedforward reports the exact optimum too


def test_osqps_point_is_not_the_optimum_when_the_effort_weight_is_tiny(two_mass):
    # The finding behind the shipped effort_weight = 1e-3 (docs/explanation/decisions.md, "The QP feedforward"): at 1e-6 OSQP
    # stops (status "solved", eps 1e-9) 5.8e-4 rad from the exact optimum, at the same cost to 1e-9:
    # the cost is flat in those directions, so the command is not determined by it. At 1e-3 the two
    # agree to 1e-7 and the tracking cost rises by < 0.1 %.
    _, tiny = _shipped_qp(two_mass, 1e-6)
    _, shipped = _shipped_qp(two_mass, 1e-3)
    assert tiny.osqp_distance > 1e-4 and shipped.osqp_distance < 1e-7, (tiny.osqp_distance, shipped.osqp_distance)
    assert shipped.cost < 1.001 * tiny.cost


def test_the_engines_qp_at_a_payload_is_posed_as_scipy_poses_it(two_mass):
    # qp_build (the kernel the exported C mirrors: the ZOH by a Taylor series) against qp_problem
    # (scipy's expm, numpy's products): the same QP to rounding.
    from workbench.control.qp_feedforward import qp_problem
    from workbench.control.qp_solver import qp_build

    f, arm = two_mass.spec.feedforward, two_mass.spec.arm
    prof, nominal = _shipped_qp(two_mass, f.effort_weight)
    for m in (0.07, 0.3):
        prob = qp_problem(arm, prof, 0.006, m, motor_max=f.motor_max, rate_max=f.rate_max, effort_weight=f.effort_weight)
        P, q, E, e = qp_build(0.006, np.asarray(arm.masses, float), np.asarray(arm.stiffness, float), np.asarray(arm.input, float),
                              m, 0.2, f.effort_weight, nominal.reference, len(nominal.u))  # fmt: skip
        for a, b in ((P, prob.P), (q, prob.q), (E, prob.E), (e, prob.e)):
            np.testing.assert_allclose(a, b, rtol=1e-11, atol=1e-13 * np.max(np.abs(b)))


def test_no_feasible_command_is_no_optimum(two_mass):
    # The exact solver says so (None → a SolverError in the engine, the nominal commands kept in the C)
    # when no command within the bounds brings the arm to rest at the goal: 0.2 rad with |u| ≤ 0.1.
    from workbench.control.qp_feedforward import qp_problem
    from workbench.control.qp_solver import dual_active_set

    prof = make_profile("quasi-parabolic", 0.2, 0.4, 0.006)
    prob = qp_problem(two_mass.spec.arm, prof, 0.006, 0.12136, motor_max=0.1, rate_max=5.0, effort_weight=1e-3)
    assert dual_active_set(prob.P, prob.q, prob.E, prob.e, prob.motor_max, prob.rate, ()) is None
