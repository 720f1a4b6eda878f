"""`workbench identify` (issue 18): data with a known truth made by the engine, recovered to the issue's
tolerances; the identified design verifies with the true design's verdicts; bad data is one line, exit 2.

Tolerances (issue 18): natural frequencies 1 %, the NMP tip zero 2 %, masses and stiffness 5 %, Coulomb
friction 10 %. The estimates are also held to their own standard errors (|error| ≤ 5σ, plus 1e-9 of the
value for a noise-free encoder): a standard error that does not cover the error is not one.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from conftest import CHROMIUM, DESIGNS, bare_arm, page_problems, replay_identification

from workbench.errors import DataError
from workbench.identification import identify
from workbench.identification.data import read_table, record
from workbench.identification.fit import derived
from workbench.identification.model import Physical, levers
from workbench.spec.identification import Columns, IdentifySpec, from_verify_csv
from workbench.stages.load import load_design

TWO_MASS = DESIGNS / "feliu-two-mass.toml"
TOL = {
    "plant.natural_frequencies": 0.01,
    "plant.tip_zeros": 0.02,
    "arm.masses": 0.05,
    "arm.stiffness": 0.05,
    "arm.input": 0.05,
    "arm.coupling": 0.05,
    "motor.coulomb": 0.10,
}


def truth_of(spec, masses=None, stiffness_scale=1.0, coulomb=None):
    rho, Q0 = levers(spec)
    m = spec.motor
    ms = np.asarray(spec.arm.masses if masses is None else masses, dtype=float)
    cf = m.coulomb if coulomb is None else coulomb
    return derived(Physical(ms, Q0 * stiffness_scale, rho, m.inertia, m.viscous, cf, m.torque_constant))


def from_json(d: dict) -> tuple[dict, dict]:
    """(estimates, standard errors) by the design contract's dotted keys, from identify's JSON."""
    flat = lambda x: {f"{h}.{k}": np.asarray(v) for h in ("arm", "motor", "plant") for k, v in x[h].items()}  # noqa: E731
    return flat(d), flat(d["standard_errors"])


def assert_recovered(estimates: dict, standard_errors: dict, truth: dict):
    for key, tol in TOL.items():
        est, true, se = (np.ravel(x) for x in (estimates[key], truth[key], standard_errors[key]))
        assert est.shape == true.shape, (key, est, true)
        if not true.size:  # a single mass has no tip zero
            continue
        scale = np.maximum(np.abs(true), 1e-9 * np.max(np.abs(true)))
        nz = np.abs(true) > 1e-9 * np.max(np.abs(true))  # the tip zeros' zero imaginary parts
        assert np.all(np.abs(est - true)[nz] / scale[nz] <= tol), (key, est, true)
        assert np.all(np.abs(est - true) <= 5 * se + 1e-9 * np.abs(true) + 1e-12), (key, est, true, se)


def test_the_recovery_check_sees_an_error():
    truth = truth_of(load_design(TWO_MASS))
    se = {k: np.full(np.shape(v), 1e-12) for k, v in truth.items()}
    assert_recovered(truth, se, truth)
    for key, factor in (("arm.masses", 1.06), ("motor.coulomb", 1.11), ("plant.natural_frequencies", 1.011)):
        with pytest.raises(AssertionError):  # beyond the tolerance
            assert_recovered({**truth, key: truth[key] * factor}, {k: np.ones(np.shape(v)) for k, v in truth.items()}, truth)
        with pytest.raises(AssertionError):  # within it, but beyond 5 standard errors
            assert_recovered({**truth, key: truth[key] * (1 + 1e-4)}, se, truth)


def write_csv(path: Path, header: list[str], rows, comment: str = "") -> Path:
    lines = ([comment] if comment else []) + [",".join(header)] + [",".join(map(str, r)) for r in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


# -- closed-form cases first ---------------------------------------------------------------------------


def test_levers_of_a_geometry_arm_are_the_mass_positions_squared(tmp_path):
    # A cantilever from geometry (SI, c = 1): ρ_i = x_i², Q = X𝒦X, and the model rebuilds the design's matrices.
    from workbench.plants.geometry import arm_matrices_from_geometry, cantilever_flexibility

    spec = load_design(DESIGNS / "feliu-two-mass.toml").with_values({"arm.masses": [0.5, 0.3]})
    A, B, H = arm_matrices_from_geometry([0.3, 0.3], 2.0)
    spec = dataclasses.replace(spec, arm=dataclasses.replace(spec.arm, stiffness=A, input=B, coupling=H))
    rho, Q0 = levers(spec)
    x = np.array([0.3, 0.6])
    np.testing.assert_allclose(rho, x**2, rtol=1e-12)
    K = np.linalg.inv(cantilever_flexibility(x, 2.0))
    np.testing.assert_allclose(Q0, x[:, None] * K * x[None, :], rtol=1e-10)
    ph = Physical(np.array([0.5, 0.3]), Q0, rho, 1.0, 0.1, 0.0, 1.0)
    np.testing.assert_allclose(ph.stiffness, A, rtol=1e-10)
    np.testing.assert_allclose(ph.input, B, rtol=1e-10)
    np.testing.assert_allclose(ph.coupling, H, rtol=1e-10, atol=1e-12)


def test_the_two_mass_arm_of_28_29_is_a_uniform_cantilever_with_masses_at_half_and_full_length():
    # (28), (29): ρ = c·x² solves EI·𝒜ᵀρ = ℋ; ρ_2/ρ_1 = 4 (x_2 = 2·x_1) to the printed digits, and the
    # stiffness Q is a uniform beam's (Q11 : Q12 : Q22 = 2 : −1.25 : 1 for masses at L/2 and L).
    rho, Q0 = levers(load_design(TWO_MASS))
    assert rho[1] / rho[0] == pytest.approx(4.0, rel=1e-3)
    assert Q0[0, 0] / Q0[1, 1] == pytest.approx(2.0, rel=1e-3)
    assert Q0[0, 1] / Q0[1, 1] == pytest.approx(-1.25, rel=1e-3)
    # with c = 1/386.09 (lb-mass and lb·in), the masses sit at 6 and 12 in
    np.testing.assert_allclose(np.sqrt(rho * 386.09), [6.0, 12.0], rtol=2e-3)


# -- the shipped design's own identification experiment ------------------------------------------------


@pytest.fixture(scope="module")
def two_mass_csv(reports):
    return reports / "feliu-two-mass" / "scenario-identification.csv"


@pytest.fixture(scope="module")
def identified(two_mass_csv, tmp_path_factory):
    """`workbench identify` on the record `verify` wrote, with no --spec (the CSV names its design)."""
    from conftest import run_main

    out = tmp_path_factory.mktemp("identified")
    code, stdout, err = run_main(["identify", two_mass_csv, "--out", out, "--json"], cwd=out)
    assert code == 0, err
    return out, json.loads(stdout)


def test_the_identification_experiment_writes_its_record(two_mass_csv):
    tab = read_table(two_mass_csv)
    assert tab.meta["design"].endswith("feliu-two-mass.toml")
    assert tab.units["current"] == "A" and tab.units["theta_2_measured"] == "rad" and tab.units["t"] == "s"
    assert tab.rows == 10000  # 30 s at 3 ms
    spec = load_design(TWO_MASS)
    sc = spec.excitations[0]
    # the measured angles carry the scenario's noise: their difference from the true ones has its std
    noise = tab.columns["theta_1_measured"] - tab.columns["theta_1"]
    assert np.std(noise) == pytest.approx(sc.noise, rel=0.05)
    assert np.max(np.abs(tab.columns["current"])) <= spec.motor.current_limit


def test_identify_recovers_the_two_mass_arm(identified):
    out, d = identified
    truth = truth_of(load_design(TWO_MASS))
    # the JSON's keys are the design contract's, its standard errors in the same shape
    for head in ("arm", "motor", "plant"):
        for k, v in d[head].items():
            assert np.shape(v) == np.shape(d["standard_errors"][head][k]), (head, k)
    assert_recovered(*from_json(d), truth)
    assert d["solver"]["converged"] is True
    C = np.asarray(d["correlation"]["matrix"])
    np.testing.assert_allclose(np.diag(C), 1.0, rtol=1e-12)
    np.testing.assert_allclose(C, C.T, atol=1e-12)
    # the validation on the held-out 30 %: every output predicted to better than 99 % (NRMSE fit)
    assert d["fit"]["validation"]["segments"] > 0
    assert all(v["fit_percent"] > 99.0 for v in d["fit"]["validation"]["outputs"].values())
    files = d["files"]
    frag = Path(files["fragment"]).read_text()
    assert "[arm]" in frag and "[motor]" in frag and "# ±" in frag
    page = Path(files["page"]).read_text()
    for fid in ("frf-0", "frf-2", "val-0", "acf"):
        assert f'id="{fid}"' in page
    assert "validation (held-out blocks)" in page and "Correlation of the estimates" in page
    # issue 31, item 7: the frequency-response figure says on itself why the record's peaks differ from the model's
    import html as _html

    from workbench.report.identify import FRF_NOTE

    assert page.count(json.dumps(_html.escape(FRF_NOTE))[1:-1]) >= 3  # one per output's figure (its JSON payload)


def test_the_identified_design_verifies_with_the_true_designs_verdicts(identified, reports):
    import workbench

    out, d = identified
    spec = workbench.load_design(d["files"]["design"])
    assert spec.meta.name == "feliu-two-mass-identified"
    vr = workbench.verify(spec)
    then = json.loads((reports / "feliu-two-mass" / "verify.json").read_text())
    assert [(c.name, c.passed) for c in vr.checks] == [(c["name"], c["passed"]) for c in then["checks"]]


def test_identify_from_the_motor_angle_and_one_strain_gauge(two_mass_csv):
    # what a lab arm usually has: θ_m and a root strain gauge (calibrated to the root moment, gain 1)
    spec = load_design(TWO_MASS)
    ident = IdentifySpec(file="id.toml", design=str(TWO_MASS), columns=Columns(strain="moment_measured"))
    tab = read_table(two_mass_csv)
    tab = dataclasses.replace(tab, columns={k: v[:5000] for k, v in tab.columns.items()}, rows=5000)  # the first 15 s
    rec = record(tab, ident.columns)
    assert rec.kinds == ("motor", "moment")
    result = identify(rec, spec, ident)
    assert_recovered(result.estimates, result.standard_errors, truth_of(spec))


@pytest.mark.parametrize("signal", ["chirp", "prbs"])
def test_identify_an_arm_other_than_the_design(tmp_path, signal):
    # The truth: other masses, EI × 1.3, more friction, noisier sensors; the design it completes is the
    # shipped one (its masses' positions, its start values). On the PRBS record the white-residual
    # standard errors would leave CF's error at ~9σ; the reported (cluster-robust) ones cover it.
    from workbench.report.traces import excitation_csv
    from workbench.sim.excitation import run_excitation
    from workbench.spec.schema import ExcitationSpec
    from workbench.stages.design import design

    base = load_design(TWO_MASS)
    other = base.with_values({"arm.masses": [0.15, 0.09]})
    sc = ExcitationSpec(name="ident", signal=signal, payload=0.09, coulomb=0.35, stiffness_scale=1.3, noise=2e-4, duration=12.0)
    run = run_excitation(design(other, optimise=False), sc)
    csv = tmp_path / "other.csv"
    csv.write_text(excitation_csv(dataclasses.replace(run, design=str(TWO_MASS))))
    tab = read_table(csv)
    ident = from_verify_csv(tab, masses=None, design=None)
    result = identify(record(tab, ident.columns), base, ident)
    assert_recovered(
        result.estimates, result.standard_errors, truth_of(base, masses=[0.15, 0.09], stiffness_scale=1.3, coulomb=0.35)
    )


# -- bad data: one line, exit 2, nothing written -------------------------------------------------------


@pytest.fixture(scope="module")
def columns(two_mass_csv):
    tab = read_table(two_mass_csv)
    return tab


def _subset(tab, n=None, **replace):
    names = ["t", "current", "motor", "theta_1_measured", "theta_2_measured"]
    cols = {k: np.array(tab.columns[k][:n], dtype=object) for k in names}
    cols.update(replace)
    header = ["t [s]", "current [A]", "motor [rad]", "theta_1_measured [rad]", "theta_2_measured [rad]"]
    return header, list(zip(*(cols[k] for k in names), strict=True))


def _id_toml(tmp_path, **columns) -> Path:
    cols = {"time": "t", "current": "current", "motor": "motor", "masses": ["theta_1_measured", "theta_2_measured"], **columns}
    body = "\n".join(f"{k} = {json.dumps(v)}" for k, v in cols.items())
    p = tmp_path / "id.toml"
    p.write_text(f'[identify]\ndesign = "{TWO_MASS}"\n\n[columns]\n{body}\n')
    return p


@pytest.mark.parametrize(
    "case, expect",
    [
        ("missing column", "has no column 'curent' (data): did you mean 'current'?"),
        ("text cell", "column 'motor': row 12: 'abc' is not a number"),
        ("empty cell", "column 'theta_1_measured': row 7: is empty"),
        ("time backwards", "column 't': row 101: time"),
        ("irregular time", "the time is not uniform (expected uniform sampling, or --resample"),
        ("too short", "the record is too short"),
        ("saturated", "saturated throughout"),
        ("mode not excited", "mode 2 of the structure (40.01 rad/s, 6.37 Hz) is not excited"),
        ("unknown key", "id.toml: columns.strian: unknown key: did you mean 'strain'?"),
    ],
)
def test_bad_data_is_one_line_and_exit_2(cli, tmp_path, columns, case, expect):
    tab = columns
    extra = {}
    n = None
    rep = {}
    if case == "text cell":
        v = np.array(tab.columns["motor"], dtype=object)
        v[10] = "abc"
        rep["motor"] = v
    elif case == "empty cell":
        v = np.array(tab.columns["theta_1_measured"], dtype=object)
        v[5] = ""
        rep["theta_1_measured"] = v
    elif case == "time backwards":
        t = np.array(tab.columns["t"], dtype=object)
        t[99] = t[98]
        rep["t"] = t
    elif case == "irregular time":
        t = np.array(tab.columns["t"], dtype=float)
        t[500:] += 0.001
        rep["t"] = t.astype(object)
    elif case == "too short":
        n = 1000  # 3 s: 2.1 s to fit, the slowest mode's period is 1.04 s
    elif case == "saturated":
        rep["current"] = np.where(np.arange(tab.rows) % 3, 2.0, -2.0).astype(object)
    elif case == "mode not excited":  # a current that holds nothing near 40 rad/s
        rep["current"] = (0.5 * np.sin(2 * np.pi * 0.5 * np.asarray(tab.columns["t"]))).astype(object)
    elif case == "missing column":
        extra = {"current": "curent"}
    elif case == "unknown key":
        extra = {"strian": "moment"}
    header, rows = _subset(tab, n, **rep)
    csv = write_csv(tmp_path / "data.csv", header, rows)
    r = cli("identify", csv, "--spec", _id_toml(tmp_path, **extra), "--out", tmp_path / "out")
    assert r.code == 2, r.err
    lines = r.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in r.err, r.err
    assert expect in lines[0], lines[0]
    assert not (tmp_path / "out").exists()


def test_resampling_is_an_explicit_option(columns):
    tab = columns
    t = np.array(tab.columns["t"], dtype=float)
    t[500:] += 0.0015  # one step of 4.5 ms
    bad = dataclasses.replace(tab, columns={**tab.columns, "t": t})
    cols = Columns(masses=("theta_1_measured", "theta_2_measured"))
    with pytest.raises(DataError, match="not uniform"):
        record(bad, cols)
    rec = record(bad, cols, resample=True)
    assert rec.resampled and np.allclose(np.diff(rec.t), rec.period) and rec.period == pytest.approx(0.003)
    assert rec.t.size == tab.rows  # the record's end moved by one step, at the median step


# -- the identification experiment in a design file -----------------------------------------------------


def test_the_excitation_signals():
    from workbench.sim.excitation import excitation_plan, excitation_signal

    spec = load_design(TWO_MASS)
    plan = excitation_plan(spec, spec.excitations[0])
    assert plan.derived == ("band", "amplitude")
    # 0.3 × the lowest natural frequency (6.014 rad/s of (29)) to 1.5 × the highest mode (the free 45.4 rad/s)
    assert plan.band[0] == pytest.approx(0.3 * 6.014029 / (2 * np.pi), rel=1e-6)
    assert plan.band[1] == pytest.approx(1.5 * max(plan.free) / (2 * np.pi), rel=1e-9)
    assert plan.amplitude == pytest.approx(0.3 * 2.0 / 15.0)  # 0.3·i_max/A(1), A(1) = 17.442 − 2.442
    chirp = excitation_signal(plan, 10000)
    assert chirp[0] == 0.0 and abs(chirp[-1]) < 1e-3 * plan.amplitude and np.max(np.abs(chirp)) <= plan.amplitude
    prbs = excitation_signal(dataclasses.replace(plan, signal="prbs"), 10000)
    assert set(np.unique(prbs)) == {-plan.amplitude, 0.0, plan.amplitude}
    assert abs(np.mean(prbs[100:])) < 0.05 * plan.amplitude  # a maximum-length sequence is balanced to one bit
    # its period is 2^b − 1 clocks (a maximum-length sequence) and covers the band's low edge
    clock = max(1, int(round(1.0 / (2.5 * plan.band[1]) / plan.period)))
    bits = prbs[int(round(0.25 / plan.period)) :: clock]  # one value per clock, after the 0.25 s at rest
    period = next(k for k in range(1, bits.size - 64) if np.array_equal(bits[k : k + 64], bits[:64]))
    assert (period + 1) & period == 0 and period * clock * plan.period >= 1.0 / plan.band[0], period


@pytest.mark.parametrize(
    "extra, expect",
    [
        ("band = [2.0, 1.0]", "scenario.ident.band: [2, 1] Hz is empty"),
        ('signal = "sine"', "scenario.ident.signal: 'sine' is not a valid choice"),
        ("distance = 0.2", "scenario.ident.distance: unknown key"),
        (
            '[[check]]\nname = "x"\nquantity = "scenarios.ident.peak_current"\nmax = 2.0',
            "quantity: 'ident' is an identification experiment (expected identification.ident.peak_current)",
        ),
        (
            '[[check]]\nname = "x"\nquantity = "identification.ident.tip_rise_time"\nmax = 2.0',
            "'tip_rise_time' is not a scenario figure",
        ),
    ],
)
def test_a_bad_identification_scenario_is_one_line(cli, tmp_path, extra, expect):
    text = TWO_MASS.read_text() + f'\n[[scenario]]\nname = "ident"\nexperiment = "identification"\n{extra}\n'
    f = tmp_path / "d.toml"
    f.write_text(text)
    r = cli("verify", f, "--out", tmp_path / "out")
    assert r.code == 2 and expect in r.err and len(r.err.strip().splitlines()) == 1, r.err


def test_an_identification_experiment_is_not_swept(cli):
    r = cli("sweep", TWO_MASS, "--scenario", "identification", "--vary", "payload=0.1:0.2", "--samples", "4")
    assert r.code == 2 and "'identification' is an identification experiment" in r.err, r.err


@pytest.mark.skipif(CHROMIUM is None, reason="no Chromium here: .ci/run installs Debian's chromium; install it to run this test")
def test_the_identification_page_renders_in_headless_chromium(identified, tmp_path):
    out, d = identified
    assert page_problems(Path(d["files"]["page"]), out / "assets", tmp_path) == []


def test_the_free_stiffness_from_an_identification_file(cli, two_mass_csv, tmp_path):
    # every entry of the symmetric Q estimated (needs every Θ measured); the design path relative to ID.toml
    import os

    short = tmp_path / "short.csv"
    lines = two_mass_csv.read_text().splitlines()
    short.write_text("\n".join(lines[:3] + lines[3:5003]) + "\n")  # the comments, the header, the first 15 s
    idt = tmp_path / "id.toml"
    rel = os.path.relpath(TWO_MASS, tmp_path)
    idt.write_text(
        f'[identify]\ndesign = "{rel}"\nstiffness = "free"\n\n[columns]\nmasses = ["theta_1_measured", "theta_2_measured"]\n'
    )
    r = cli("identify", short, "--spec", idt, "--out", tmp_path / "out", "--json")
    assert r.code == 0, r.err
    d = json.loads(r.out)
    assert d["structure"]["estimated"] == ["mass_1", "mass_2", "Q_11", "Q_12", "Q_22", "inertia", "viscous", "coulomb"]
    assert_recovered(*from_json(d), truth_of(load_design(TWO_MASS)))
    # the strain-gauge-only record cannot give the free structure: one line, exit 2
    idt.write_text(f'[identify]\ndesign = "{rel}"\nstiffness = "free"\n\n[columns]\nstrain = "moment_measured"\n')
    r = cli("identify", short, "--spec", idt, "--out", tmp_path / "out2")
    assert r.code == 2 and "the free stiffness needs every mass angle measured" in r.err, r.err


def _record_of(design_path: Path, tmp_path: Path, duration: float, **truth) -> Path:
    """An identification record of ``design_path``'s arm (the engine, the design's controllers), as verify writes it."""
    from workbench.report.traces import excitation_csv
    from workbench.sim.excitation import run_excitation
    from workbench.spec.schema import ExcitationSpec
    from workbench.stages.design import design

    spec = load_design(design_path)
    sc = ExcitationSpec(name="ident", payload=float(spec.arm.masses[-1]), coulomb=spec.motor.coulomb, duration=duration, **truth)
    run = run_excitation(design(spec, optimise=False), sc)
    csv = tmp_path / f"{spec.meta.name}.csv"
    csv.write_text(excitation_csv(dataclasses.replace(run, design=str(design_path))))
    return csv


def test_identify_the_single_mass_arm(tmp_path):
    # n = 1 (Sec. 6.1: 54 g, EI·𝒜 = −2362.5 in g-units): the lever and the motor from one mass angle
    import workbench

    base = load_design(DESIGNS / "feliu-single-mass.toml")
    result = workbench.identify(_record_of(DESIGNS / "feliu-single-mass.toml", tmp_path, 12.0, noise=1e-4))  # the library's door
    truth = truth_of(base)
    assert_recovered(result.estimates, result.standard_errors, truth)


def test_bounds_and_a_design_without_a_motor(cli, two_mass_csv, tmp_path):
    short = tmp_path / "short.csv"
    lines = two_mass_csv.read_text().splitlines()
    short.write_text("\n".join(lines[:5003]) + "\n")
    idt = _id_toml(tmp_path)
    idt.write_text(idt.read_text() + "\n[bounds]\ninertia = [0.001, 0.002]\n")
    r = cli("identify", short, "--spec", idt, "--out", tmp_path / "out")
    assert r.code == 2 and "bounds.inertia: [0.001, 0.002] excludes the start value 0.005529" in r.err, r.err
    idt.write_text(idt.read_text().replace("[0.001, 0.002]", "[0.0055, 0.0056]"))
    r = cli("identify", short, "--spec", idt, "--out", tmp_path / "out", "--json")
    assert r.code == 0, r.err
    assert 0.0055 <= json.loads(r.out)["motor"]["inertia"] <= 0.0056
    r = cli("identify", short, "--design", bare_arm(tmp_path), "--out", tmp_path / "out3")
    assert r.code == 2 and "bare-arm.toml: motor: is missing" in r.err, r.err


def test_the_identification_record_is_the_controller_objects_own(two_mass_csv):
    # The compiled loop ran it; the numpy controller objects (InnerLoop.step with the compensation (4),
    # ArmBatch.step) driven by the recorded θ_mr reproduce its current and θ_m at every tick.
    replay_identification(load_design(TWO_MASS), two_mass_csv, 3000)


def test_a_new_design_identified_from_its_own_record(cli, tmp_path):
    # docs/tutorial.md, "Your first design": the template's identification experiment, identified, verifies as the template does
    r = cli("new", "flexible-arm", "--masses", "1")
    assert r.code == 0
    (tmp_path / "my-arm.toml").write_text(r.out)
    r = cli("verify", "my-arm.toml", "--json")
    assert r.code == 0, r.err
    then = json.loads(r.out)
    r = cli("identify", "reports/my-arm/scenario-identification.csv", "--json")
    assert r.code == 0, r.err
    r = cli("verify", "identified/my-arm-identified/my-arm-identified.toml", "--json")
    assert r.code == 0, r.err
    assert [(c["name"], c["passed"]) for c in json.loads(r.out)["checks"]] == [(c["name"], c["passed"]) for c in then["checks"]]


def test_a_torque_column_instead_of_the_current(cli, columns, tmp_path):
    # the record's input as the motor torque K·i (the design's torque unit), K from the design
    tab = columns
    n = 5000
    names = ["t", "motor", "theta_1_measured", "theta_2_measured"]
    tau = 2.184 * np.asarray(tab.columns["current"][:n])
    rows = zip(*(tab.columns[k][:n] for k in names), tau, strict=True)
    csv = write_csv(
        tmp_path / "tau.csv", ["t [s]", "motor [rad]", "theta_1_measured [rad]", "theta_2_measured [rad]", "tau"], rows
    )
    idt = tmp_path / "id.toml"
    idt.write_text(
        f'[identify]\ndesign = "{TWO_MASS}"\n\n[columns]\ntorque = "tau"\nmasses = ["theta_1_measured", "theta_2_measured"]\n'
    )
    r = cli("identify", csv, "--spec", idt, "--out", tmp_path / "out", "--json")
    assert r.code == 0, r.err
    assert_recovered(*from_json(json.loads(r.out)), truth_of(load_design(TWO_MASS)))
    idt.write_text(idt.read_text().replace('torque = "tau"', 'torque = "tau"\ncurrent = "current"'))
    r = cli("identify", csv, "--spec", idt, "--out", tmp_path / "out2")
    assert r.code == 2 and "columns.torque: is given together with current" in r.err, r.err


def test_a_fit_that_does_not_converge_reports_no_estimate(cli, columns, tmp_path, monkeypatch):
    # scipy's least squares stopped after one evaluation (status 0): exit 4, one line, nothing written
    import scipy.optimize

    real = scipy.optimize.least_squares
    monkeypatch.setattr(scipy.optimize, "least_squares", lambda *a, **k: real(*a, **{**k, "max_nfev": 1}))
    header, rows = _subset(columns, 4000)
    csv = write_csv(tmp_path / "data.csv", header, rows)
    r = cli("identify", csv, "--spec", _id_toml(tmp_path), "--out", tmp_path / "out")
    assert r.code == 4 and "did not converge" in r.err and "no estimate is reported" in r.err, r.err
    assert len(r.err.strip().splitlines()) == 1 and not (tmp_path / "out").exists()


def test_the_segments_fitted_in_groups_are_the_padded_fit(two_mass_csv, monkeypatch):
    # segment_fit fits the segments in groups of similar length, each group's arrays as long as its own
    # longest segment, instead of padding every one to the longest of all (a 100,000-row chirp: 29.5 s and
    # 576 MB before, 10.8 s and 294 MB after, the same JSON). Each segment's arithmetic is the same: here the
    # two give the same bits; the bound is the least-squares fit's own rounding, 1e-9 of the residuals' scale.
    import workbench.identification.fit as F
    from workbench.stages.identify import identify_file

    class Captured(Exception):
        pass

    got = {}

    def capture(*args):
        got["args"] = args
        raise Captured

    monkeypatch.setattr(F, "segment_fit", capture)
    with pytest.raises(Captured):
        identify_file(two_mass_csv)
    monkeypatch.undo()
    args = got["args"]
    seg = args[4]
    groups = F._length_groups(seg.length)
    assert len(groups) > 2 and seg.L > 4 * np.median(seg.length)  # short segments beside long ones
    assert [i for g in groups for i in range(g.start, g.stop)] == list(range(seg.start.size))
    assert all(seg.length[g].max() < 2 * seg.length[g].min() for g in groups)  # each longer than half the longest
    r, fitted, mask = F.segment_fit(*args)
    r0, fitted0, mask0 = F._segment_fit_padded(*args)
    assert np.array_equal(mask, mask0) and np.array_equal(np.isnan(fitted), np.isnan(fitted0))
    scale = np.abs(r0).max()
    np.testing.assert_allclose(r, r0, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(fitted[mask], fitted0[mask], rtol=1e-9, atol=1e-9 * np.abs(fitted0[mask]).max())
    assert not np.any(r[~mask])  # 0 outside a segment, as before
