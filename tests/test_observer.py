"""The Kalman filter for the sensors a real arm has (issue 29, item 3): its gain against
python-control, the separation of the whole loop's poles, the compiled engine's filter against
the Observer object, the accelerometer, the file's rules, and the observer design against its
full-state twin."""

from __future__ import annotations

import dataclasses as dc
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

import workbench
from workbench.analysis.period_map import sampled_loop
from workbench.control.arm_controller import inner_loop, outer_controller

DESIGNS = Path(__file__).resolve().parent.parent / "designs"
OBS = DESIGNS / "two-mass-observer.toml"


def _design(path=OBS, overrides=()):
    spec = workbench.load_design(path, overrides=list(overrides) or None)
    return spec, workbench.design(spec)


def _match(a: np.ndarray, b: np.ndarray) -> float:
    """The largest distance between the two multisets of poles, paired at best."""
    C = np.abs(a[:, None] - b[None, :])
    r, c = linear_sum_assignment(C)
    return float(C[r, c].max())


@pytest.fixture(scope="module")
def observed():
    return _design()


def test_the_kalman_gain_is_python_controls(observed):
    # python-control's dlqe gives the predictor's gain A·P·Cᵀ(C·P·Cᵀ + R)⁻¹; the filter's is
    # P·Cᵀ(C·P·Cᵀ + R)⁻¹ (the current estimator): the same Riccati solution. Both solve a DARE of
    # size 6 whose condition allows 1e-6 relative.
    import control as ct
    from scipy import linalg

    spec, res = observed
    o = res.observer
    n, d = spec.arm.n, o.A.shape[0]
    from workbench.plants.arm import arm_generator

    arm, motor = spec.arm, spec.motor
    M = arm_generator(
        np.asarray(arm.masses), arm.stiffness, arm.input, arm.coupling, motor.inertia, motor.viscous, motor.torque_constant, 1.0
    )[0]
    Mg = np.zeros((d + 1 + n, d + 1 + n))
    Mg[:d, : d + 1] = M[:d, : d + 1]
    Mg[2 + n + np.arange(n), d + 1 + np.arange(n)] = 1.0
    E = linalg.expm(Mg * spec.inner.period)
    G = np.column_stack([E[:d, d], E[:d, d + 1 :]])
    Q = np.diag([o.process_noise**2] + [o.beam_noise**2] * n)
    L_ct, P, _ = ct.dlqe(o.A, G, o.C, Q, np.diag(np.square(o.noise)))
    assert np.allclose(L_ct, o.A @ o.L, rtol=1e-6, atol=1e-9 * np.abs(L_ct).max())
    assert np.max(np.abs(o.poles)) < 1


def test_the_loop_poles_are_the_controllers_and_the_filters(observed):
    # Separation: with the filter the loop's poles are those of the same controller reading the
    # arm's true Θ, Θ̇, and the filter's A(I − LC) raised to k_o (one outer period). The matrices
    # are 18×18 and mildly non-normal: 1e-9 of |z| ≤ 1 is far above their round-off (measured 1.5e-14).
    spec, res = observed
    il, ol = inner_loop(spec), outer_controller(res)
    with_filter = sampled_loop(spec, il, ol, observer=res.observer)
    measured = sampled_loop(spec, il, ol, full_state=True)
    ko = with_filter.ratio
    assert with_filter.matrix.shape[0] == measured.matrix.shape[0] + res.observer.A.shape[0]
    assert _match(with_filter.poles, np.concatenate([measured.poles, res.observer.poles**ko])) < 1e-9
    # and the design's analysis is the loop with the filter
    assert np.allclose(res.loop.loop.poles, with_filter.poles, atol=1e-12)


def test_the_engines_filter_is_the_observer(observed):
    # The compiled engine's estimates, step by step, are the Observer's recursion run on the
    # engine's own records (θ_m, the true Θ and θ_m for the gauge, the applied current, the
    # gauge's noise from its stream): friction off (the filter's input is then the current),
    # an encoder of 1e-9 rad (the true θ_m within 5e-10). 1e-9 rad absolute: the recursion is
    # contracting (|z| < 0.96), round-off does not accumulate.
    spec, _ = observed
    spec, res = _design(overrides=[("motor.coulomb", "0.0"), ("sensors.encoder_resolution", "1e-9")])
    from workbench.sim.scenario import run_scenario

    sc = dc.replace(spec.scenarios[0], duration=1.5)
    run = run_scenario(res, sc)
    o = res.observer
    tr = run.trace
    n = spec.arm.n
    theta_m, Theta, current = tr["motor"][0], tr["masses"][0], tr["current"][0]
    H = np.asarray(spec.arm.coupling)
    draws = np.random.default_rng([sc.seed, 0, 2]).standard_normal((len(theta_m), 2))
    xh = np.zeros(o.A.shape[0])
    est = np.empty_like(Theta)
    for k in range(len(theta_m)):
        y = np.array([theta_m[k], H[:n] @ Theta[k] + H[n] * theta_m[k] + spec.sensors.strain_noise * draws[k, 0]])
        zc = xh + o.L @ (y - o.C @ xh)
        est[k] = zc[2 : 2 + n]
        xh = o.A @ zc + o.b * current[k]
    assert np.max(np.abs(est - tr["measured"][0])) < 1e-9
    assert run.figures["max_estimate_error"][0] == pytest.approx(np.max(np.abs(est[:, -1] - Theta[:, -1])), abs=1e-9)


def test_a_tip_accelerometer_feeds_the_filter():
    # θ_m and the tip's Θ̈_n: the filter is stable, the loop with it too, the separation holds and,
    # friction off (its stick–slip is README's limit cycle, not the filter's), the move is stable
    # and the estimate follows the tip within 5 mrad (measured 3.2 mrad: the 4096-count encoder's
    # 1.5 mrad count dominates).
    spec, res = _design(
        overrides=[
            ("sensors.measured", '["theta_m", "tip_acceleration"]'), ("sensors.acceleration_noise", "0.05"),
            ("motor.coulomb", "0.0"),
        ]
    )  # fmt: skip
    o = res.observer
    assert o.sensors == ("theta_m", "tip_acceleration") and np.max(np.abs(o.poles)) < 1
    il, ol = inner_loop(spec), outer_controller(res)
    L = sampled_loop(spec, il, ol, observer=o)
    measured = sampled_loop(spec, il, ol, full_state=True)
    assert _match(L.poles, np.concatenate([measured.poles, o.poles**L.ratio])) < 1e-9
    from workbench.sim.scenario import run_scenario

    run = run_scenario(res, dc.replace(spec.scenarios[0], duration=3.0))
    assert bool(run.figures["stable"][0])
    assert run.figures["max_estimate_error"][0] < 5e-3


@pytest.mark.parametrize(
    ("overrides", "key"),
    [
        ([("sensors.measured", '["root_strain"]')], "sensors.measured"),  # no encoder
        ([("sensors.measured", '["Theta", "root_strain"]')], "sensors.measured"),  # Θ and a filter
        ([("sensors.measured", '["theta_m", "camera"]')], "sensors.measured"),
        ([("sensors.measured", '"theta_m"')], "sensors.measured"),  # not a list
        ([("sensors.strain_noise", "0.0")], "sensors.strain_noise"),  # the filter's R
        ([("sensors.encoder_resolution", "0.0")], "sensors.encoder_resolution"),
    ],
)
def test_the_sensors_rules_are_one_line(overrides, key, tmp_path):
    args = [a for k, v in overrides for a in ("--set", f"{k}={v}")]
    r = subprocess.run(
        [sys.executable, "-m", "workbench", "design", str(OBS), *args, "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and key in r.stderr, r.stderr
    assert not any(tmp_path.iterdir())


def test_an_adaptive_scenario_needs_theta(tmp_path):
    text = OBS.read_text().replace('controller = "nominal"                    #', 'controller = "adaptive"  #', 1)
    f = tmp_path / "adaptive.toml"
    f.write_text(text)
    r = subprocess.run(
        [sys.executable, "-m", "workbench", "design", str(f)], capture_output=True, text=True, timeout=600, cwd=tmp_path
    )
    assert r.returncode == 2 and "scenario.move-54g.controller" in r.stderr and "(18)/(19)" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_the_observer_design_against_its_full_state_twin(tmp_path):
    # README's table: the same file with Θ measured. The filter's tip error is within 1.5× the
    # full-state design's on both scenarios (measured 1.03× and 1.30×), both loops meet the default
    # margins, and the JSON says what the filter is.
    def verify(*args):
        out = tmp_path / str(len(list(tmp_path.iterdir())))
        r = subprocess.run(
            [sys.executable, "-m", "workbench", "verify", str(OBS), "--json", "--out", str(out), *args],
            capture_output=True, text=True, timeout=600,
        )  # fmt: skip
        assert r.returncode == 0, r.stderr
        return json.loads(r.stdout)

    obs, full = verify(), verify("--set", 'sensors.measured=["Theta"]')
    assert obs["passed"] and obs["observer"]["sensors"] == ["theta_m", "root_strain"]
    assert "observer" not in full
    for a, b in zip(obs["scenarios"], full["scenarios"], strict=True):
        assert a["max_tip_error"] <= 1.5 * b["max_tip_error"], (a["name"], a["max_tip_error"], b["max_tip_error"])
        assert "max_estimate_error" not in b
    est = {s["name"]: s["max_estimate_error"] for s in obs["scenarios"]}
    assert 0 < est["move-54g"] < 2.5e-3  # rad: measured 1.75 mrad
    s = np.array(obs["observer"]["equivalent_s_poles"])
    assert np.max(s[:, 0]) < -10  # the filter faster than the tip loop (−14.1 against −3.87)
    for d in (obs, full):
        m = d["loop"]["margins"]
        assert all(m[at]["phase_margin"] >= 30 and m[at]["gain_margin"] >= 2 for at in ("reference", "current"))
