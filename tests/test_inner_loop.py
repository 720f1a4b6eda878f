"""The inner motor loop (Sec. 3, 6.1.1): analysis, optimisation, the floor."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from workbench.plants.motor import coulomb_friction_step
from workbench.spec.schema import InnerSpec, MotorSpec
from workbench.synthesis.inner import InnerMetrics, analyse_inner, closed_loop_poles
from workbench.synthesis.inner_optimise import settling_floor

DESIGNS = Path(__file__).resolve().parent.parent / "designs"

MOTOR = MotorSpec(inertia=0.005529, viscous=0.01216, torque_constant=2.184, coulomb=0.2883, current_limit=2.0)  # Sec. 6.1
SPEC = InnerSpec(
    period=0.003, delay=1, A=(17.442, -2.442), B=(6.667, -5.667), step=0.1, optimise=False, max_overshoot=0.0, settle_band=0.01
)


def test_printed_controllers_static_gains_sec_6_1_1():
    # Sec. 6.1.1 prints A(z) = 17.442 − 2.442z⁻¹, B(z) = 6.667 − 5.667z⁻¹: A(1) = 15 A/rad, B(1) = 1,
    # which is what makes the chosen interconnection sensible (docs/explanation/decisions.md, "The inner loop"). The shipped
    # file carries them, and the loop they close holds θ_m = θ_mr in steady state (B(1) = 1), with
    # no friction, to 1e-9 of the step.
    from conftest import DESIGNS

    import workbench
    from workbench.sim.motor_loop import motor_step_responses

    inner = workbench.load_design(DESIGNS / "feliu-single-mass.toml").inner
    assert inner.A == (17.442, -2.442) and inner.B == (6.667, -5.667)
    assert sum(inner.A) == pytest.approx(15.0, abs=1e-12) and sum(inner.B) == pytest.approx(1.0, abs=1e-12)
    r = motor_step_responses(
        np.array([inner.A]), np.array([inner.B]), step=0.1, period=0.003, delay=1, J=MOTOR.inertia, V=MOTOR.viscous,
        K=MOTOR.torque_constant, current_limit=MOTOR.current_limit, horizon=1.0,
    )  # fmt: skip
    assert abs(r.theta[0, -1] - 0.1) < 1e-9 * 0.1 + 1e-12


def test_closed_loop_poles_against_python_control():
    # Independent: python-control's c2d (ZOH) of (5), the loop z^-1·A(z)·[r − B(z)·y] closed by feedback().
    import control as ct

    J, V, K = MOTOR.inertia, MOTOR.viscous, MOTOR.torque_constant
    G = ct.c2d(ct.tf([K / J], [1, V / J, 0]), 0.003, "zoh")
    z = ct.tf([1, 0], [1], 0.003)
    A = (17.442 - 2.442 / z) / z  # with the one-sample delay
    B = 6.667 - 5.667 / z
    cl = ct.feedback(G * A, B)
    ref = np.sort_complex(ct.poles(ct.minreal(cl, verbose=False)))
    ours = np.sort_complex(closed_loop_poles(np.array([SPEC.A]), np.array([SPEC.B]), MOTOR, 0.003, 1)[0])
    ours = ours[np.abs(ours) > 1e-9]  # minreal drops the exact zero pole
    np.testing.assert_allclose(ours, ref[np.abs(ref) > 1e-9], atol=1e-8)


def test_paper_controllers_overshoot_contrary_to_sec_3():
    # Sec. 3 claims "without any overshoot"; with the one-sample delay the printed A(z), B(z)
    # overshoot by 6.7 % (docs/papers.md asks us to check the claim). Tolerance 1e-3 absolute.
    m = analyse_inner(SPEC.A, SPEC.B, SPEC, MOTOR)
    assert m.overshoot == pytest.approx(0.0671, abs=1e-3)
    assert m.settling_time == pytest.approx(0.0667, abs=1e-3)
    assert m.peak_current == pytest.approx(17.442 * 0.1, rel=1e-12)  # the first current is a0·step
    assert not m.current_limit_hit and m.max_pole_radius < 1


def test_friction_compensation_matters_sec_3():
    # Without (4), Coulomb friction stops the motor short: a dead zone |e| ≤ CF/(K·A(1)).
    m = analyse_inner(SPEC.A, SPEC.B, SPEC, MOTOR)
    assert np.isinf(m.friction_uncompensated.settling_time)
    assert 0 < m.friction_uncompensated.final_error <= MOTOR.coulomb / (MOTOR.torque_constant * 15.0) + 1e-9
    assert np.isfinite(m.friction_compensated.settling_time)


def test_coulomb_step_matches_tight_reference_integration():
    # Exact piecewise integration of (2) against scipy's LSODA-free RK45 at rtol 1e-11 with the
    # sign change located by an event: a decelerating motor that sticks.
    from scipy.integrate import solve_ivp

    J, V, CF = MOTOR.inertia, MOTOR.viscous, MOTOR.coulomb
    tau = 0.1  # < CF: the motor decelerates, stops and sticks
    w0 = 5.0

    def f(t, x):
        return [x[1], (tau - V * x[1] - CF * np.sign(x[1])) / J]

    ev = lambda t, x: x[1]  # noqa: E731
    ev.terminal = True
    sol = solve_ivp(f, [0, 1], [0.0, w0], rtol=1e-12, atol=1e-14, events=ev, method="DOP853")
    th_stop = sol.y[0, -1]
    th, om = coulomb_friction_step(np.array([0.0]), np.array([w0]), np.array([tau]), 1.0, J, V, CF)
    assert om[0] == 0.0
    assert th[0] == pytest.approx(th_stop, rel=1e-9)


def test_floor_of_a_double_integrator_against_bang_bang():
    # V → 0: the minimum time to move r with |i| ≤ U is 2√(r·J/(K·U)) (bang-bang); the floor
    # (1 % band, sampled at 3 ms with a 0.3 ms grid, one-sample delay) lies within two periods of it.
    motor = MotorSpec(inertia=0.005529, viscous=1e-12, torque_constant=2.184, coulomb=0.0, current_limit=2.0)
    t_bb = 2 * np.sqrt(0.1 * motor.inertia / (motor.torque_constant * 2.0))
    floor = settling_floor(SPEC, motor)
    assert t_bb * np.sqrt(0.99) - 0.003 <= floor - 0.003 <= t_bb + 2 * 0.003


@pytest.fixture(scope="module")
def optimised(reports):
    """The optimum `workbench verify` found for the single-mass design (the shared reports, made once),
    re-analysed here from its A(z), B(z) — the optimiser's own run is not repeated."""
    import json

    d = json.loads((reports / "feliu-single-mass" / "verify.json").read_text())["inner"]
    paper = analyse_inner(SPEC.A, SPEC.B, SPEC, MOTOR)
    opt = analyse_inner(d["optimised"]["A"], d["optimised"]["B"], SPEC, MOTOR)
    assert opt.settling_time == pytest.approx(d["optimised"]["settling_time"], abs=1e-12)  # the same controller
    return paper, opt, d["solver"]


def test_optimum_meets_spec_and_beats_the_paper(optimised):
    paper, opt, facts = optimised
    assert isinstance(opt, InnerMetrics)
    assert opt.overshoot <= 1e-9 and not opt.current_limit_hit and opt.max_pole_radius < 1
    assert sum(opt.B) == pytest.approx(1.0)
    assert opt.settling_time <= paper.settling_time  # the issue: no slower than the paper's
    floor = settling_floor(SPEC, MOTOR)
    assert opt.settling_time >= floor - facts["resolution"]
    assert facts["converged"]


def test_optimum_no_worse_than_exhaustive_search(optimised):
    # The known optimum of the box: a dense 24³ grid simulated in one batch.
    from workbench.synthesis.inner_optimise import _batch_figures, _feasible

    _, opt, facts = optimised
    a0 = np.linspace(2.0, 20.0, 24)
    g = np.array([[x, f * x, b] for x in a0 for f in np.linspace(-0.9, 0.5, 24) for b in np.linspace(1, 14, 24)])
    ts, os_, pk, rad, _ = _batch_figures(g, SPEC, MOTOR)
    ok = _feasible(os_, pk, rad, SPEC, MOTOR)
    assert opt.settling_time <= np.min(ts[ok]) + facts["resolution"]


# The optimiser on another machine: its feasibility solves are local, so tests/test_golden.py holds the optimum's
# settling time to three steps of its grid (another CPU moved the printed-ratio optimum by two), and the tests
# above hold what it returns to the specification.


def test_the_optimum_is_cached_and_can_be_run(monkeypatch, tmp_path, cli):
    # Issue 31, item 5: the optimisation's results are stored on disk keyed by every input and the code;
    # a second design reuses them (and says so), another input recomputes. `[inner] use = "optimised"`
    # runs the optimum in the loops. The optimiser is the real one on a coarse problem (a 0.02 s
    # settling band is not the point here: the cache is).
    import dataclasses as dc

    import workbench
    from workbench.synthesis import inner_optimise as inner_mod

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    calls = []
    real = inner_mod.optimise_inner

    def counted(*a, **k):
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(inner_mod, "optimise_inner", counted)
    spec = workbench.load_design(DESIGNS / "feliu-single-mass.toml")
    first = inner_mod.inner_loop_design(spec, optimise=True)
    n = len(calls)
    again = inner_mod.inner_loop_design(spec, optimise=True)
    assert n >= 1 and len(calls) == n and again.reused and not first.reused  # read, not recomputed
    assert again.optimised.A == first.optimised.A and again.optimised.settling_time == first.optimised.settling_time
    assert again.to_dict()["optimised_reused"] is True
    other = dc.replace(spec.inner, step=0.11)  # another input: another key, nothing cached for it
    assert inner_mod._cache_key(other, spec.motor) != inner_mod._cache_key(spec.inner, spec.motor)
    assert inner_mod._cached(other, spec.motor) is None
    assert inner_mod._cache_key(dc.replace(spec.inner, use="optimised"), spec.motor) == inner_mod._cache_key(
        spec.inner, spec.motor
    )
    # the loops run the optimum: the design's spec carries it, the file keeps its own
    used = workbench.design(workbench.load_design(DESIGNS / "feliu-single-mass.toml", overrides=[("inner.use", '"optimised"')]))
    assert used.spec.inner.A == tuple(first.optimised.A) != spec.inner.A
    r = cli("design", str(DESIGNS / "feliu-single-mass.toml"), "--set", 'inner.use="optimised"', "--set", "inner.optimise=false")
    assert r.code == 2 and "inner.use" in r.err and len(r.err.strip().splitlines()) == 1


def _numpy_linear_loop(A, B, step, delay, J, V, K, limit, period, horizon, substeps):
    """The loop without friction written out in numpy, period by period for the whole batch (the compiled
    kernel's reference): Fig. 3, the delay line, the clip, the exact ZOH to each fine point."""
    from workbench.plants.motor import motor_matrices, zoh

    batch, n, h = A.shape[0], int(round(horizon / period)), period / substeps
    maps = [zoh(*motor_matrices(J, V, K), h * (j + 1)) for j in range(substeps)]
    Phis, Gams = np.stack([m[0] for m in maps]), np.stack([m[1][:, 0] for m in maps])
    x, th_prev, e_prev, line = np.zeros((batch, 2)), np.zeros(batch), np.zeros(batch), np.zeros((batch, delay))
    thetas, commands = np.zeros((batch, n * substeps + 1)), np.empty((batch, n))
    for k in range(n):
        e = step - (B[:, 0] * x[:, 0] + B[:, 1] * th_prev)
        v = A[:, 0] * e + A[:, 1] * e_prev
        if delay:
            v, line = line[:, 0].copy(), np.concatenate([line[:, 1:], v[:, None]], axis=1)
        th_prev, e_prev = x[:, 0].copy(), e
        i = np.clip(v, -limit, limit)
        commands[:, k] = v
        xs = np.einsum("sij,bj->bsi", Phis, x) + Gams[None, :, :] * i[:, None, None]
        thetas[:, k * substeps + 1 : (k + 1) * substeps + 1] = xs[:, :, 0]
        x = xs[:, -1, :]
    return thetas, commands


@pytest.mark.parametrize("delay", [0, 1, 2])
def test_the_compiled_loop_is_the_numpy_loop(delay):
    # The inner loop's optimisation simulates the loop without friction thousands of times; that loop is
    # compiled (numba, without contraction); one design's analysis runs the package's numpy loop. Over a
    # batch of controllers, some saturating the amplifier, some unstable, both give the loop written out
    # here: every fine point and command within 1e-12 of the response's scale (a stable loop of 100
    # periods; measured: equal, bit for bit, the same operations in the same order).
    from workbench.sim.motor_loop import motor_step_responses

    rng = np.random.default_rng(3)
    A = np.column_stack([rng.uniform(5, 60, 64), rng.uniform(-40, 0, 64)])
    B = np.column_stack([b0 := rng.uniform(0.5, 8, 64), 1 - b0])
    m = MOTOR
    kw = dict(step=0.1, period=0.003, delay=delay, J=m.inertia, V=m.viscous, K=m.torque_constant, current_limit=m.current_limit)
    r = motor_step_responses(A, B, **kw, coulomb=0.0, horizon=0.3, substeps=10, compiled=True)
    plain = motor_step_responses(A, B, **kw, coulomb=0.0, horizon=0.3, substeps=10)  # one design's analysis: numpy
    th, cmd = _numpy_linear_loop(A, B, 0.1, delay, m.inertia, m.viscous, m.torque_constant, m.current_limit, 0.003, 0.3, 10)
    stable = np.max(np.abs(th), axis=1) < 1.0
    assert 10 < stable.sum() < 64 and r.saturated.any() and not r.saturated.all()  # the batch exercises both
    scale, cscale = np.max(np.abs(th[stable])), np.max(np.abs(cmd[stable]))
    for got in (r, plain):
        np.testing.assert_allclose(got.theta[stable], th[stable], rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(got.command[stable], cmd[stable], rtol=0, atol=1e-12 * cscale)
    np.testing.assert_array_equal(r.saturated, plain.saturated)
    np.testing.assert_array_equal(r.saturated, np.max(np.abs(cmd), axis=1) > m.current_limit * (1 + 1e-9))
    np.testing.assert_array_equal(r.current, np.clip(r.command, -m.current_limit, m.current_limit))
