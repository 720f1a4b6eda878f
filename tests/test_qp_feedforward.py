"""Constraint-aware feedforward by QP (issue 9): closed form, bounds, the analytic filter beside it."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.sim.profiles import make_profile
from workbench.synthesis.qp_feedforward import SUB, _sampled, qp_feedforward, sampled_response, unconstrained_solution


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
