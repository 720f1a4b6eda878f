"""Hwang 1985 (issue 6): kinematics, the trajectory and its moving frame, the engine, the scenarios.

Tolerances are stated per test. The scenario figures come from `workbench verify
designs/hwang-3dof.toml` (the assumptions it states: hand point, Fig. 4's speed
profile, the unit of the adaptive gains, (51)'s G_jp = 2, G_ji = 100).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import DESIGNS
from scipy.integrate import solve_ivp

import workbench
from workbench.plants.manipulator import inverse_dynamics, manipulator_functions
from workbench.sim.manipulator import simulate_manipulator
from workbench.synthesis.manipulator import arm_params
from workbench.synthesis.trajectory import frame_derivatives, reference, speed_profile

SPEC = workbench.load_design(DESIGNS / "hwang-3dof.toml")
P = arm_params(SPEC.arm)
F = manipulator_functions(P)
FL = manipulator_functions(P, load=True)
RNG = np.random.default_rng(49)


def _short(duration=2.0, hold=0.2, **ctl):
    """The shipped design, faster along C and with a short hold (for engine tests)."""
    tr = replace(SPEC.trajectory, duration=duration, ramp=duration / 4, hold=hold)
    return workbench.design(replace(SPEC, trajectory=tr, controller=replace(SPEC.controller, **ctl)))


SHORT = _short()


@pytest.mark.parametrize("seed", range(5))
def test_jacobian_and_its_derivative_against_finite_differences(seed):
    # (4): J = ∂f/∂q and (dJ/dt)·q̇, central differences with h = 1e-6 (error O(h²)): 1e-8 absolute (m/rad).
    rng = np.random.default_rng(seed)
    q, dq = rng.uniform(-np.pi, np.pi, 3), rng.normal(size=3)
    h = 1e-6
    Jfd = np.stack(
        [(np.asarray(F["r"](q + h * e)).ravel() - np.asarray(F["r"](q - h * e)).ravel()) / (2 * h) for e in np.eye(3)], axis=1
    )
    np.testing.assert_allclose(np.asarray(F["J"](q)), Jfd, atol=1e-8)
    Jdot = (np.asarray(F["J"](q + h * dq)) - np.asarray(F["J"](q - h * dq))) / (2 * h)
    np.testing.assert_allclose(np.asarray(F["Jdot_dq"](q, dq)).ravel(), Jdot @ dq, atol=1e-8)


@pytest.mark.parametrize("seed", range(5))
def test_newton_euler_equals_the_lagrangian_with_a_hand_load(seed):
    # (1): τ = I q̈ + c − g by the recursive Newton–Euler equations vs the Lagrangian (casadi), with a point
    # load m_L at the hand: 1e-12 absolute (N·m).
    import casadi as ca

    q_, dq_, ddq_, mL_, tau = inverse_dynamics(P)
    f = ca.Function("tau", [q_, dq_, ddq_, mL_], [tau])
    rng = np.random.default_rng(seed)
    q, dq, ddq, m = rng.uniform(-np.pi, np.pi, 3), rng.normal(size=3), rng.normal(size=3), rng.uniform(0, 5)
    lhs = np.asarray(FL["I"](q, m)) @ ddq + np.asarray(FL["c"](q, dq, m)).ravel() - np.asarray(FL["g"](q, m)).ravel()
    np.testing.assert_allclose(np.asarray(f(q, dq, ddq, m)).ravel(), lhs, atol=1e-12)


def test_energy_is_conserved_with_the_load_unforced():
    # The loaded arm (3 kg at the hand), T = 0: kinetic + potential energy constant (DOP853 rtol 1e-11; relative 1e-8).
    def rhs(t, x):
        q, dq = x[:3], x[3:]
        I = np.asarray(FL["I"](q, 3.0))
        return np.r_[dq, np.linalg.solve(I, -np.asarray(FL["c"](q, dq, 3.0)).ravel() + np.asarray(FL["g"](q, 3.0)).ravel())]

    x0 = np.r_[0.3, -0.8, 1.1, 0.5, -0.4, 0.9]
    sol = solve_ivp(rhs, (0, 2.0), x0, method="DOP853", rtol=1e-11, atol=1e-12, dense_output=True)
    E = [float(FL["energy"](x[:3], x[3:], 3.0)) for x in sol.sol(np.linspace(0, 2, 50)).T]
    assert np.ptp(E) / abs(E[0]) < 1e-8


def test_speed_profile_covers_the_circle_smoothly():
    # The assumed Fig. 4 profile: s(duration) = 2πρ, ṡ, s̈ continuous at the ramp ends (1e-9), ṡ ≤ V, at rest after.
    L, T, ramp = 2 * np.pi * 0.1, 8.0, 2.0
    s, v, a = speed_profile(np.array([0.0, T, T + 1]), L, T, ramp)
    assert s[0] == 0 and s[1] == pytest.approx(L, rel=1e-14) and v[0] == v[1] == v[2] == 0
    eps = 1e-9
    for tb in (ramp, T - ramp):
        s_, v_, a_ = speed_profile(np.array([tb - eps, tb + eps]), L, T, ramp)
        assert abs(np.diff(s_)[0]) < 1e-8 and abs(np.diff(v_)[0]) < 1e-8 and abs(np.diff(a_)[0]) < 1e-6
    t = np.linspace(0, T, 4001)
    s, v, a = speed_profile(t, L, T, ramp)
    assert v.max() == pytest.approx(L / (T - ramp), rel=1e-12)
    np.testing.assert_allclose(np.gradient(s, t), v, atol=1e-5)
    np.testing.assert_allclose(np.gradient(v, t)[1:-1], a[1:-1], atol=1e-4)


def test_reference_derivatives_and_frame_derivatives():
    # r_d, ṙ_d, r̈_d of the desired motion and dJ_s/dφ, d²J_s/dφ² of (49) against central differences.
    tr = SPEC.trajectory
    t = np.linspace(0.5, 7.5, 9)
    h = 1e-5
    R0, Rp, Rm = (reference(tr, t + d) for d in (0.0, h, -h))
    np.testing.assert_allclose((Rp.r - Rm.r) / (2 * h), R0.dr, atol=1e-8)
    np.testing.assert_allclose((Rp.dr - Rm.dr) / (2 * h), R0.ddr, atol=1e-7)
    phi = np.array([0.3, 2.0])
    J0, dJ, ddJ = frame_derivatives(phi, tr.path.alpha, tr.path.beta)
    Jp, dJp, _ = frame_derivatives(phi + h, tr.path.alpha, tr.path.beta)
    Jm, dJm, _ = frame_derivatives(phi - h, tr.path.alpha, tr.path.beta)
    np.testing.assert_allclose((Jp - Jm) / (2 * h), dJ, atol=1e-9)
    np.testing.assert_allclose((dJp - dJm) / (2 * h), ddJ, atol=1e-9)


def test_joint_path_puts_the_hand_on_the_circle():
    # (2)-(4): f(q_d) = r_d to 1e-9 m at every period; J q̇_d = ṙ_d; q̇_d matches the differences of q_d.
    d = workbench.design(SPEC)
    q, dq = d.path.q, d.path.dq
    r = np.asarray(F["r"].map(q.shape[0])(q.T)).T
    assert np.max(np.linalg.norm(r - d.reference.r, axis=1)) < 1e-9
    dt = SPEC.controller.period
    np.testing.assert_allclose(np.gradient(q, dt, axis=0)[5:-5], dq[5:-5], atol=1e-4)
    assert d.path.condition.max() < 10  # far from singular on the shipped circle


def test_controller_starts_with_the_gravity_torque():
    # (19)/(11): on C at rest, δr_s = δṙ_s = 0, so T(0) = −g(q_0) exactly (1e-12 N·m).
    b = simulate_manipulator(SHORT, loads=[0.0], units=["cm"], laws=["simplified"])
    np.testing.assert_allclose(b.torque[0, 0], -np.asarray(F["g"](SHORT.path.q[0])).ravel(), atol=1e-12)
    assert b.deviation[0, 0] < 1e-12


def test_batch_equals_batch_of_one_member_by_member():
    # One engine: a batch of members gives each member's run of a batch of one, to 1e-12 (m).
    laws, units, loads = ["simplified", "full", "fixed", "simplified"], ["cm", "m", "mm", "mm"], [0.0, 0.0, 3.0, 3.0]
    b = simulate_manipulator(SHORT, loads=loads, units=units, laws=laws, load_known=[0, 0, 0, 1], load_times=[0, 0, 0.5, 0])
    for i in range(4):
        one = simulate_manipulator(
            SHORT,
            loads=[loads[i]],
            units=[units[i]],
            laws=[laws[i]],
            load_known=[[0, 0, 0, 1][i]],
            load_times=[[0, 0, 0.5, 0][i]],
        )
        np.testing.assert_allclose(one.deviation[0], b.deviation[i], atol=1e-12, rtol=0)
        np.testing.assert_allclose(one.torque[0], b.torque[i], atol=1e-10, rtol=0)


def test_fixed_gains_do_not_depend_on_the_length_unit():
    # docs/papers.md: A_1, A_2 (and k) do not depend on the unit; with adaptation off the run is the same in m, cm, mm
    # (to 1e-12 m: only rounding differs).
    b = simulate_manipulator(SHORT, loads=[0.0] * 3, units=["m", "cm", "mm"], laws=["fixed"] * 3)
    np.testing.assert_allclose(b.deviation[1], b.deviation[0], atol=1e-12)
    np.testing.assert_allclose(b.deviation[2], b.deviation[0], atol=1e-12)


def test_integration_converges(monkeypatch):
    # RK4 with 2 substeps per 1 ms period vs 8: the deviation agrees to 1e-9 m (the sampled controller is the same).
    # The 8-substep step runs in casadi's virtual machine (the same function as its C and lanes, test below):
    # one member of 2,000 periods there takes 0.6 s, where writing and compiling its lanes took 8–9 s.
    monkeypatch.setenv("WORKBENCH_NO_COMPILE", "1")
    fine = _short(substeps=8)
    fine.step_function()
    monkeypatch.delenv("WORKBENCH_NO_COMPILE")
    a = simulate_manipulator(SHORT, loads=[3.0], units=["cm"], laws=["simplified"])
    b = simulate_manipulator(fine, loads=[3.0], units=["cm"], laws=["simplified"])
    assert np.max(np.abs(a.deviation - b.deviation)) < 1e-9


def test_compiled_and_virtual_machine_agree(monkeypatch):
    # The compiled step (in SIMD lanes where a compiler is) and casadi's virtual machine run the same function:
    # equal to 1e-12 m (the lanes equal casadi's C bit for bit: tests/test_lanes.py). The design builds its
    # step and A_p1, A_p2 on first use: both are built here while WORKBENCH_NO_COMPILE holds, and asserted so.
    from workbench.sim.lanes import LaneStep

    monkeypatch.setenv("WORKBENCH_NO_COMPILE", "1")
    vm = _short(duration=1.0)
    step, _ = vm.step_function()
    vm.ap  # noqa: B018  (built now, in the virtual machine)
    monkeypatch.delenv("WORKBENCH_NO_COMPILE")
    assert not isinstance(step, LaneStep) and step.class_name() == "SXFunction"  # casadi's virtual machine
    cc = _short(duration=1.0)
    assert isinstance(cc.step_function()[0], LaneStep) or cc.step_function()[0].class_name() == "External"
    a = simulate_manipulator(vm, loads=[3.0], units=["mm"], laws=["full"])
    b = simulate_manipulator(cc, loads=[3.0], units=["mm"], laws=["full"])
    np.testing.assert_allclose(a.deviation, b.deviation, atol=1e-12)


@pytest.mark.parametrize("name", ["hwang-3dof", "elbow-pick-place"])
def test_the_compiled_ap_is_the_virtual_machines(monkeypatch, name):
    # A_p1, A_p2 of (17) along the path (the full law (38) reads them) come from casadi's generated C,
    # compiled once per arm: the virtual machine's numbers bit for bit, on both shipped arms, at every sample.
    import shutil

    import workbench.native
    from workbench.control.hwang import ap_along_path

    ran = []  # the class of the Function each evaluation got: casadi's C ("External") or its virtual machine
    real = workbench.native.compiled_function

    def recorded(*a, **k):
        f = real(*a, **k)
        ran.append(f.class_name())
        return f

    monkeypatch.setattr(workbench.native, "compiled_function", recorded)
    d = SHORT if name == "hwang-3dof" else workbench.design(workbench.load_design(DESIGNS / f"{name}.toml"))
    compiled = ap_along_path(d, d.path, d.reference)
    monkeypatch.setenv("WORKBENCH_NO_COMPILE", "1")
    vm = ap_along_path(d, d.path, d.reference)
    if shutil.which("cc") or shutil.which("gcc"):
        assert ran[-2:] == ["External", "SXFunction"], ran  # the comparison is not the virtual machine with itself
    assert compiled.shape == (d.path.q.shape[0], 18) and np.all(np.isfinite(compiled))
    assert np.array_equal(compiled, vm)


@pytest.mark.parametrize("trace", [True, False])
def test_the_buffered_chunks_and_the_converted_ones_agree(monkeypatch, trace):
    # On casadi's compiled step (no lanes: WORKBENCH_NO_LANES), casadi's Function.buffer (no conversion;
    # casadi >= 3.8) and the plain call with its results converted (older casadi) run the same function on
    # the same numbers: the same bits, traced or not.
    import dataclasses

    import casadi as ca

    from workbench.sim.lanes import LaneStep

    monkeypatch.setenv("WORKBENCH_NO_LANES", "1")
    d = dataclasses.replace(SHORT)  # a design of its own: its step is built anew, without the lanes
    assert not isinstance(d.step_function()[0], LaneStep)
    kw = {"loads": [0.0, 3.0, 1.5], "units": ["cm", "mm", "m"], "laws": ["simplified", "full", "fixed"],
          "load_times": [0.0, 0.5, 0.2], "trace": trace}  # fmt: skip
    buffered = simulate_manipulator(d, **kw)
    monkeypatch.delattr(ca.Function, "buffer")
    converted = simulate_manipulator(d, **kw)
    for name in ("deviation", "torque", "hand", "q", "Kp", "blowup_time"):
        np.testing.assert_array_equal(getattr(buffered, name), getattr(converted, name), err_msg=name)


def test_full_law_with_the_exact_model_follows_the_reference_model():
    # (38) with I_e and A_p1, A_p2 of the model: the closed loop is the reference model plus small terms, so it
    # tracks far better than (47) at the same speed (here 2 s per revolution): at least 3× smaller deviation.
    b = simulate_manipulator(SHORT, loads=[0.0, 0.0], units=["cm", "cm"], laws=["full", "simplified"])
    assert np.nanmax(b.deviation[0]) * 3 < np.nanmax(b.deviation[1])


def test_a_diverging_run_is_a_failed_check_not_a_crash(cli, tmp_path, monkeypatch):
    # An absurd velocity-adaptation gain in mm makes the sampled loop diverge: stable = false, max_error_mm null, exit 1, report written.
    # (Its gains make a step of their own: run in casadi's virtual machine, not compiled for this one run.)
    monkeypatch.setenv("WORKBENCH_NO_COMPILE", "1")
    text = (DESIGNS / "hwang-3dof.toml").read_text()
    text = text.replace("gamma_v = 10.0", "gamma_v = 1e6").replace('length_unit = "cm"', 'length_unit = "mm"')
    text = (
        text.replace("duration = 8.0", "duration = 2.0").replace("ramp = 2.0", "ramp = 0.5").replace("hold = 1.0", "hold = 0.2")
    )
    text = text[: text.index("\n[study]")] + text[text.index("\n# ---") :]
    f = tmp_path / "diverge.toml"
    f.write_text(text)
    r = cli("verify", f, "--json", "--out", tmp_path / "out")
    import json

    d = json.loads(r.out)
    s = {x["name"]: x for x in d["scenarios"]}
    assert r.code == 1
    assert s["free-simplified"]["stable"] is False and s["free-simplified"]["max_error_mm"] is None
    assert s["free-fixed"]["stable"] is True
    assert (tmp_path / "out" / "hwang-3dof" / "index.html").is_file()


@pytest.fixture(scope="module")
def shipped(hwang_verified):
    return hwang_verified  # verify(SPEC) of the shipped file, shared with the export tests


def test_scenario_figures(shipped):
    # The shipped design (hwang-3dof.toml's assumptions) against the paper's claims:
    # * abstract, Fig. 5: "the maximum error was about 1 mm" — law (47), free arm: within [0.5, 1.5] mm;
    # * Fig. 5: (38) no worse than (47); both better than fixed gains (32);
    # * Fig. 9: 3 kg with its weight in g(q): the maximum deviation grows by < 0.6 mm;
    # * an unknown 3 kg load: adaptation keeps the deviation below 30 % of the fixed-gain baseline's.
    # Regression values (this engine, 1 ms period): 1.016, 0.121, 2.039, 1.436, 11.52, 91.76 mm, to 2 %.
    s = {x["name"]: x for x in shipped.quantities["scenarios"]}
    assert 0.5 <= s["free-simplified"]["max_error_mm"] <= 1.5
    assert s["free-full"]["max_error_mm"] <= s["free-simplified"]["max_error_mm"] < s["free-fixed"]["max_error_mm"]
    assert s["loaded-3kg"]["max_error_change_mm"] < 0.6
    assert s["loaded-3kg-unknown"]["max_error_ratio"] < 0.3
    got = [
        s[n]["max_error_mm"]
        for n in ("free-simplified", "free-full", "free-fixed", "loaded-3kg", "loaded-3kg-unknown", "loaded-3kg-unknown-fixed")
    ]
    np.testing.assert_allclose(got, [1.016, 0.121, 2.039, 1.436, 11.52, 91.76], rtol=0.02)
    assert shipped.passed


def test_study_shows_speed_and_unit(shipped):
    # The deviation grows with the speed along C (every unit and the fixed gains: monotone in the revolution
    # time), and the adaptive part matters more in smaller units (mm ≤ cm ≤ m at every speed, 2 % slack).
    st = shipped.quantities["study"]
    for unit in [*st["length_units"], None]:
        rows = [r for r in st["runs"] if r["length_unit"] == unit]
        errs = [r["max_error_mm"] for r in sorted(rows, key=lambda r: r["duration"])]
        assert all(a > b for a, b in zip(errs, errs[1:], strict=False)), (unit, errs)
    for dur in st["durations"]:
        e = {r["length_unit"]: r["max_error_mm"] for r in st["runs"] if r["duration"] == dur and r["law"] != "fixed"}
        assert e["mm"] <= 1.02 * e["cm"] and e["cm"] <= 1.02 * e["m"]


def test_design_json_has_the_mrac_block(cli):
    # Issue 6 item 3: mrac.P, mrac.lyapunov_residual (≤ 1e-12 with (40)), mrac.time_constants (0.05 s by (45)).
    import json

    r = cli("design", DESIGNS / "hwang-3dof.toml", "--json")
    assert r.code == 0, r.err
    d = json.loads(r.out)
    m = d["mrac"]
    assert np.array(m["P"]).shape == (6, 6)
    assert m["lyapunov_residual"] <= 1e-12
    np.testing.assert_allclose(m["time_constants"], 0.05, rtol=1e-12)
    assert all(p["rel_diff"] < 1e-6 for p in d["paper"])


def test_torque_limit_clips_the_commanded_torques(monkeypatch):
    # [controller] torque_limit: |T_i| never exceeds its limit (the gravity torque alone needs ~2.3 N·m at joint 3).
    # The limit is inside the step: a new step, run in casadi's virtual machine (one member: 0.2 s, against 2 s
    # to write and compile its lanes; the same function, test_compiled_and_virtual_machine_agree).
    lim = np.array([5.0, 5.0, 2.5])
    monkeypatch.setenv("WORKBENCH_NO_COMPILE", "1")
    d = _short(torque_limit=lim)
    d.step_function()
    monkeypatch.delenv("WORKBENCH_NO_COMPILE")
    b = simulate_manipulator(d, loads=[3.0], units=["cm"], laws=["simplified"])
    peak = np.nanmax(np.abs(b.torque[0]), axis=0)
    assert np.all(peak <= lim + 1e-12) and np.any(peak >= lim - 1e-9)


def test_design_json_is_byte_identical(cli):
    # Nothing time- or machine-dependent in the manipulator's design JSON: two runs, the same bytes.
    a = cli("design", DESIGNS / "hwang-3dof.toml", "--json")
    b = cli("design", DESIGNS / "hwang-3dof.toml", "--json")
    assert a.code == 0 and a.out == b.out
