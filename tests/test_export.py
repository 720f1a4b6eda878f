"""Issue 16: `workbench export` writes a flexible arm's controllers, and a manipulator's (casadi's
code generation of the engine's own controller (19)), as C99 that compiles warning-free under strict
flags and, replayed on the scenario CSVs verify wrote, commands the engine's current (torques) at
every tick to 1e-9 relative; closed around the engine's plant, it gives verify's figures."""

from __future__ import annotations

import csv
import json
import shutil
import subprocess

import numpy as np
import pytest
from conftest import DESIGNS, bare_arm, without_optimiser

FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2"]
EXPORTED = {
    "feliu-two-mass": ("adaptive-54g", "adaptive-133g", "nominal-133g", "adaptive-133g-rule", "adaptive-54g-qp"),
    "feliu-single-mass": None,
    "three-mass-arm": None,
}

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc (on every machine here and in CI)")


def _build(folder, prefix, *extra):
    exe = folder / f"replay{''.join(extra).replace('-', '_')}"
    p = subprocess.run(["gcc", *FLAGS, *extra, f"{prefix}.c", f"{prefix}_data.c", f"{prefix}_replay.c", "-lm", "-o", str(exe)], cwd=folder,
                       capture_output=True, text=True)  # fmt: skip
    assert p.returncode == 0 and p.stderr == "", p.stderr  # warning-free
    return exe


def _replay(exe, scenario, csv_path):
    p = subprocess.run([str(exe), scenario], stdin=open(csv_path), capture_output=True, text=True, check=True)
    return list(csv.DictReader(p.stdout.splitlines()))


def _until_fault(rows):
    """The rows before the replayed controller's first fault; after it every current is 0. A record that
    leaves the inputs' guards (Fig. 14's 15.73 g run diverges past a whole turn, then to NaN) faults the
    C controller, which the engine (a simulation, not a guard) does not: the replay is equal up to there."""
    first = next((i for i, r in enumerate(rows) if r["fault_replay"] != "0"), len(rows))
    assert all(float(r["current_replay"]) == 0.0 for r in rows[first:])
    return rows[:first], first < len(rows)


def _worst(rows):
    """The largest difference of the replayed current from the engine's, relative to the tick's current or,
    where the motor is at rest and the current is the small sum of the compensation's large terms (ℋ·Θ/K at the
    goal cancelling A(z)'s), to a thousandth of the run's peak: the size of the terms whose round-off it carries
    (the tuned three-mass arm at rest: 1.9e-7 A, differing by 1.1e-15 A, 2e-15 of its 0.62 A peak)."""
    a = np.array([float(r["current"]) for r in rows])
    b = np.array([float(r["current_replay"]) for r in rows])
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(a), 1e-3 * max(np.max(np.abs(a)), 1e-12))))


_without_optimiser = without_optimiser  # the shipped file without the optimisation (tests/conftest.py)


@pytest.mark.parametrize("name", list(EXPORTED))
def test_the_exported_controller_is_the_simulated_one(cli, reports, tmp_path, name):
    r = cli("export", _without_optimiser(name, tmp_path), "--out", "c", "--json")
    assert r.code == 0, r.err
    m = json.loads(r.out)
    folder, prefix = tmp_path / "c" / name, m["prefix"]
    assert m["scenarios"] == list(EXPORTED[name] or m["scenarios"]) and m["scenarios"]
    assert sorted(p.name for p in folder.iterdir()) == sorted([*m["files"], "export.json"])
    double = _build(folder, prefix)
    _build(folder, prefix, "-DNDEBUG")
    for sc in m["scenarios"]:
        rows, faulted = _until_fault(_replay(double, sc, reports / name / f"scenario-{sc}.csv"))
        assert faulted == (sc == "nominal-15g"), sc  # only the diverging run leaves the guards (Θ_1 past 2π at 0.68 s)
        assert len(rows) > (200 if faulted else 500) and _worst(rows) <= 1e-9, (sc, _worst(rows))
        # the reference the controller held and its estimate, too
        np.testing.assert_allclose(
            [float(x["theta_mr_replay"]) for x in rows], [float(x["motor_ref"]) for x in rows], rtol=1e-9, atol=1e-12
        )
        if sc.endswith("-qp"):  # phase 3's QP re-solved in C at the estimate: the engine's optimum to its conditioning.
            # The same kernels in both languages, but their data (the estimate, the model at it) carry the last bits of
            # numpy's and BLAS's sums, which move with the CPU; the shipped QP's optimum is determined by its data to
            # ~5e-13 rad (docs/explanation/decisions.md, "Why exact, and the effort weight"); held to 20x that (measured on other OpenBLAS
            # cores: up to 6.8e-13 rad, where this machine's default kernels give the same bits).
            np.testing.assert_allclose(
                [float(x["theta_mr_replay"]) for x in rows], [float(x["motor_ref"]) for x in rows], rtol=0, atol=1e-11
            )
    saturated = [x for x in rows if abs(float(x["current"])) >= 2.0]  # the amplifier's limit is exercised
    assert saturated or name != "feliu-two-mass"
    # measured here (issue 16, items 5 and 6): the step's cost over the first scenario, the sizes, and the
    # design's report page lists the export
    t = m["measured"]
    assert t["measured"] is True and t["scenario"] == m["scenarios"][0] and t["ticks"] > 500, t
    assert (
        0 < t["step_ns_median"] <= t["step_ns_worst"] < 1e9 * t["base_period_s"] and t["state_bytes"] > 0 and t["text_bytes"] > 0
    )
    timing = subprocess.run(
        [str(double), m["scenarios"][0], "--time"], stdin=open(reports / name / f"scenario-{m['scenarios'][0]}.csv"),
        capture_output=True, text=True, check=True,
    ).stdout.split()  # fmt: skip
    assert int(timing[0]) == t["ticks"] and int(timing[3]) == t["state_bytes"]
    # every scenario timed; the slowest tick of any (the two-mass QP's re-solve at its tuning tick) named
    assert sorted(t["scenarios"]) == sorted(m["scenarios"])
    assert t["worst_tick"]["step_ns"] == max(x["step_ns_worst"] for x in t["scenarios"].values())
    if name == "feliu-two-mass":
        assert t["worst_tick"]["scenario"] == "adaptive-54g-qp"
    page = (tmp_path / "reports" / name / "index.html").read_text()
    assert "Export (C99)" in page and f"{prefix}_step(state*, const inputs*, outputs*)" in page
    assert json.loads((tmp_path / "reports" / name / "verify.json").read_text())["export"]["measured"] == t


def test_a_float_build_and_its_deviation(cli, reports, tmp_path):
    # The float library compiles warning-free. Measured on nominal-133g: its current differs from
    # the engine's by ~1e-6 A (median) and under 1e-4 A at 99 % of the ticks; where the motor is
    # nearly at rest, float can read the sign of ω̂_m differently, and (4)'s friction term then
    # differs by exactly CF/K (0.132 A) for that tick. Both are asserted.
    r = cli("export", DESIGNS / "feliu-two-mass.toml", "--out", "f", "--precision", "float", "--no-measure", "--json")
    assert r.code == 0, r.err
    m = json.loads(r.out)
    exe = _build(tmp_path / "f" / "feliu-two-mass", m["prefix"])
    rows = _replay(exe, "nominal-133g", reports / "feliu-two-mass" / "scenario-nominal-133g.csv")
    d = np.array([abs(float(x["current"]) - float(x["current_replay"])) for x in rows])
    assert 0 < np.median(d) < 1e-5 and np.percentile(d, 99) < 1e-4, (np.median(d), np.percentile(d, 99))
    cf_k = 0.2883 / 2.184  # the friction term of (4): a flip of sgn(ω̂_m)
    assert np.all((d < 1e-3) | (np.abs(d - cf_k) < 1e-3)) and np.sum(d >= 1e-3) <= 3, d[d >= 1e-3]


@pytest.mark.parametrize(
    "args, line",
    [
        (["--prefix", "2bad"], "--prefix: '2bad' is not a C identifier"),
        (["--prefix", "int"], "--prefix: 'int' is not a C identifier"),
        (["--precision", "half"], "--precision: 'half' is not a precision"),
    ],
)
def test_bad_options_are_one_line(cli, tmp_path, args, line):
    r = cli("export", DESIGNS / "feliu-two-mass.toml", "--out", "c", *args)
    assert r.code == 2 and r.err.count("\n") == 1 and line in r.err, r.err
    assert not (tmp_path / "c").exists()


def test_what_cannot_be_exported_says_so(cli, tmp_path):
    r = cli("export", bare_arm(tmp_path), "--out", "c")
    assert r.code == 2 and r.err.count("\n") == 1 and "it declares no [[scenario]]" in r.err, r.err
    f = tmp_path / "failing.toml"
    f.write_text(
        (DESIGNS / "feliu-two-mass.toml").read_text() + '\n[[check]]\nname = "impossible"\nquantity = "outer.gain.0"\nmax = 0.0\n'
    )
    r = cli("export", f, "--out", "c")
    assert r.code == 2 and "does not verify (failed: impossible)" in r.err, r.err
    assert not (tmp_path / "c").exists() and not (tmp_path / "reports").exists()


SHIM = r"""
#include <stdlib.h>
#include "PREFIX.h"
void *shim_new(const char *name) {
    PREFIX_state *s = malloc(sizeof *s);
    PREFIX_init(s, PREFIX_scenario(name), NULL);
    return s;
}
double shim_tick(void *s, double theta_m, const double *Theta) {
    PREFIX_inputs in;
    PREFIX_outputs out;
    int j;
    in.theta_m = theta_m;
    for (j = 0; j < UPPER_N; j++) in.Theta[j] = Theta[j];
    if (PREFIX_play_scenario((PREFIX_state *)s)) return 1e300;  /* the scenario's run-time moves; refused: the test fails */
    PREFIX_step((PREFIX_state *)s, &in, &out);
    return out.current;
}
int shim_fault(void *s) { return ((PREFIX_state *)s)->fault; }
"""


def shim_library(folder, prefix: str):
    """The exported library of ``prefix`` in ``folder`` with :data:`SHIM`, compiled and loaded through ctypes."""
    import ctypes

    (folder / "shim.c").write_text(SHIM.replace("UPPER", prefix.upper()).replace("PREFIX", prefix))
    subprocess.run(["gcc", "-std=c99", "-O2", "-shared", "-fPIC", f"{prefix}.c", f"{prefix}_data.c", "shim.c", "-lm", "-o", "lib.so"], cwd=folder,
                   check=True)  # fmt: skip
    so = ctypes.CDLL(str(folder / "lib.so"))
    so.shim_new.restype = ctypes.c_void_p
    so.shim_tick.restype = ctypes.c_double
    so.shim_tick.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.POINTER(ctypes.c_double)]
    so.shim_fault.argtypes = [ctypes.c_void_p]
    return so


CLOSED = {
    # kept, re-placed by Ackermann in C, (35)/(36), the QP feedforward re-solved in C at the estimate
    "feliu-two-mass": ("nominal-133g", "adaptive-133g", "adaptive-133g-rule", "adaptive-54g-qp"),
    "three-mass-arm": ("move", "adaptive-150g"),
    "feliu-single-mass": ("nominal-15g", "adaptive-142g"),  # the minimum-phase loop (7)/(27)
}


@pytest.mark.parametrize("design", list(CLOSED))
def test_the_c_controller_closes_the_loop_on_the_engines_plant(cli, reports, tmp_path, design):
    # The compiled controller (ctypes) drives the engine's own arm (ArmBatch.step, friction events and
    # all) tick by tick: the tip follows verify's trace, and verify's figures come out the same.
    import ctypes

    import workbench
    from workbench.control.arm_controller import arm_controller
    from workbench.control.profiles import make_profile
    from workbench.metrics import overshoot, settling_time
    from workbench.sim.arm import arm_batch

    r = cli("export", _without_optimiser(design, tmp_path), "--out", "c", "--no-measure", "--json")
    assert r.code == 0, r.err
    m = json.loads(r.out)
    lib = tmp_path / "c" / design
    so = shim_library(lib, m["prefix"])
    spec = workbench.load_design(_without_optimiser(design, tmp_path))
    result = workbench.design(spec, optimise=False)
    arm, motor, n = spec.arm, spec.motor, spec.arm.n
    verified = json.loads((reports / design / "verify.json").read_text())
    for name in CLOSED[design]:
        sc = next(s for s in spec.scenarios if s.name == name)
        masses = np.array([arm.masses], dtype=float)
        masses[0, -1] = sc.payload
        plant = arm_batch(masses, arm.stiffness, arm.input, arm.coupling, motor.inertia, motor.viscous,
                          motor.torque_constant, np.array([sc.coulomb]), np.array([sc.stiffness_scale]), spec.inner.period)  # fmt: skip
        st, ctl = plant.initial(), so.shim_new(name.encode())
        rows = list(csv.DictReader(open(reports / design / f"scenario-{name}.csv")))
        tip = np.empty(len(rows))
        end = len(rows)  # the C controller's first fault (Fig. 14's diverging run leaves its guards): equal up to there
        for k in range(len(rows)):
            z = st.z[0]
            tip[k] = z[1 + n]
            theta = (ctypes.c_double * n)(*z[2 : 2 + n])
            st = plant.step(st, np.array([so.shim_tick(ctl, z[0], theta)]))
            if so.shim_fault(ctl):
                end = k
                break
        assert end == len(rows) or name == "nominal-15g", (name, end)
        if end < len(rows):  # it faulted where the arm had swung past a whole turn: the engine's record says so
            assert end > 200 and max(abs(float(x)) for x in rows[end]["theta_1"].split()) > 2 * np.pi
            continue
        ref_tip = np.array([float(x["tip"]) for x in rows])
        np.testing.assert_allclose(tip, ref_tip, rtol=0, atol=1e-9)  # rad, at every tick
        fig = next(s for s in verified["scenarios"] if s["name"] == name)
        tip_ref = np.array([float(x["tip_ref"]) for x in rows])
        prof = make_profile(sc.profile, sc.distance, sc.move_time, spec.outer.period, sc.transition)
        k0 = arm_controller(result, sc, prof.duration).schedule.k_eval  # where verify's figures start
        t = np.arange(len(rows))[k0:] * spec.inner.period
        ours = {
            "max_tip_error": float(np.max(np.abs(tip - tip_ref)[k0:])),
            "tip_overshoot": float(overshoot(tip[None, k0:], np.array([sc.distance]), 0.0)[0]),
            "tip_settling_time": float(settling_time(t - t[0], tip[None, k0:], np.array([sc.distance]), y0=0.0, band=0.01)[0]),
        }
        compared = 0
        for key, value in ours.items():
            if fig[key] is None:  # verify reports null for a figure of a diverged or never-settling run
                assert not np.isfinite(value) or fig["stable"] is False, (name, key, value)
                continue
            np.testing.assert_allclose(value, fig[key], rtol=1e-6, atol=1e-12, err_msg=f"{name} {key}")
            compared += 1
        assert compared >= 1


HWANG_SHIM = r"""
#include <stdlib.h>
#include "PREFIX.h"
void *shim_new(const char *name) {
    PREFIX_state *s = malloc(sizeof *s);
    PREFIX_init(s, PREFIX_scenario(name));
    return s;
}
void shim_tick(void *s, const double *q, const double *dq, double *torque) {
    PREFIX_inputs in;
    PREFIX_outputs out;
    int j;
    for (j = 0; j < 3; j++) { in.q[j] = q[j]; in.dq[j] = dq[j]; }
    PREFIX_step((PREFIX_state *)s, &in, &out);
    for (j = 0; j < 3; j++) torque[j] = out.torque[j];
}
"""


def _hwang_files(vr, folder, precision="double"):
    from workbench.stages.export import export

    r = export(vr, precision=precision)
    folder.mkdir(parents=True)
    for name, text in r.files.items():
        (folder / name).write_text(text)
    return r.prefix


def _hwang_build(folder, prefix, *extra):
    exe = folder / f"replay{''.join(extra).replace('-', '_')}"
    srcs = [f"{prefix}.c", f"{prefix}_data.c", f"{prefix}_law.c", f"{prefix}_replay.c"]
    p = subprocess.run(["gcc", *FLAGS, *extra, *srcs, "-lm", "-o", str(exe)], cwd=folder, capture_output=True, text=True)
    assert p.returncode == 0 and p.stderr == "", p.stderr  # warning-free, casadi's generated law included
    return exe


def _torque_deviation(rows) -> float:
    ok = [r for r in rows if r["T1"]]
    a = np.array([[float(r[f"T{j}"]) for j in "123"] for r in ok])
    b = np.array([[float(r[f"T{j}_replay"]) for j in "123"] for r in ok])
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(a), 1e-9)))


def test_the_exported_manipulator_controller_is_the_simulated_one(hwang_verified, reports, tmp_path):
    # Hwang's controller (19) with the laws (32)/(47)/(38), the reference model and the moving frame of the
    # path, by casadi's code generation of the engine's own expressions: replaying every scenario CSV
    # gives the engine's torques at every period to 1e-9 relative (measured: equal). (The CLI's export
    # path is the kinds' one, exercised by the flexible arm's tests.)
    from workbench.stages.export import export

    folder = tmp_path / "c"
    prefix = _hwang_files(hwang_verified, folder)
    m = {"scenarios": list(export(hwang_verified).scenarios)}
    names = ["free-simplified", "free-full", "free-fixed", "loaded-3kg", "loaded-3kg-unknown", "loaded-3kg-unknown-fixed"]
    assert m["scenarios"] == names
    assert sorted(p.name for p in folder.iterdir()) == sorted(
        [
            "README.md",
            f"{prefix}.h",
            f"{prefix}.c",
            f"{prefix}_config.h",
            f"{prefix}_data.c",
            f"{prefix}_law.c",
            f"{prefix}_replay.c",
            f"{prefix}_timing.h",
        ]
    )
    double = _hwang_build(folder, prefix)
    _hwang_build(folder, prefix, "-DNDEBUG")
    for sc in m["scenarios"]:
        rows = _replay(double, sc, reports / "hwang-3dof" / f"scenario-{sc}.csv")
        assert len(rows) > 5000 and _torque_deviation(rows) <= 1e-9, (sc, _torque_deviation(rows))


def test_the_manipulator_float_build(hwang_verified, reports, tmp_path):
    # The float library compiles warning-free; its torques against the double engine's (measured, README).
    folder = tmp_path / "f"
    prefix = _hwang_files(hwang_verified, folder, "float")
    rows = [
        r
        for r in _replay(_hwang_build(folder, prefix), "loaded-3kg", reports / "hwang-3dof" / "scenario-loaded-3kg.csv")
        if r["T1"]
    ]
    a = np.array([[float(r[f"T{j}"]) for j in "123"] for r in rows])
    b = np.array([[float(r[f"T{j}_replay"]) for j in "123"] for r in rows])
    dev = np.max(np.abs(a - b)) / np.max(np.abs(a))  # measured: 1.1e-4 N·m at worst against a 15.7 N·m peak
    assert 0 < dev < 1e-4, dev


def test_the_c_manipulator_controller_closes_the_loop_on_the_engines_arm(hwang_verified, reports, tmp_path):
    # The compiled controller (ctypes) drives the engine's own arm (the RK4 substeps with the true load)
    # period by period: the hand follows verify's trace and verify's maximum deviation comes out the same.
    import ctypes

    from workbench.sim.manipulator import UNITS, controller_functions, controller_references

    folder = tmp_path / "d"
    prefix = _hwang_files(hwang_verified, folder)
    (folder / "shim.c").write_text(HWANG_SHIM.replace("PREFIX", prefix))
    subprocess.run(["gcc", "-std=c99", "-O2", "-shared", "-fPIC", f"{prefix}.c", f"{prefix}_data.c", f"{prefix}_law.c", "shim.c", "-lm", "-o", "lib.so"],
                   cwd=folder, check=True)  # fmt: skip
    so = ctypes.CDLL(str(folder / "lib.so"))
    so.shim_new.restype = ctypes.c_void_p
    vec = ctypes.c_double * 3
    design = hwang_verified.design
    spec = design.spec
    _, plant, _ = controller_functions(design)
    refs = controller_references(design, any(s.law == "full" for s in spec.scenarios))
    verified = json.loads((reports / "hwang-3dof" / "verify.json").read_text())
    name = "loaded-3kg-unknown"  # the load put on the hand at load_time, unknown to g(q): the adaptive law copes
    sc = next(s for s in spec.scenarios if s.name == name)
    par = np.array([sc.load, UNITS[sc.length_unit], 1.0, 0.0, float(sc.load_in_gravity), sc.load_time])
    rows = list(csv.DictReader(open(reports / "hwang-3dof" / f"scenario-{name}.csv")))
    x = np.array([float(rows[0][k]) for k in ("q1", "q2", "q3", "dq1", "dq2", "dq3")])
    ctl = ctypes.c_void_p(so.shim_new(name.encode()))
    F = design.functions
    dev = np.empty(len(rows))
    for k in range(len(rows)):
        T = vec()
        so.shim_tick(ctl, vec(*x[:3]), vec(*x[3:]), T)
        dev[k] = np.linalg.norm(np.asarray(F["r"](x[:3])).ravel() - design.reference.r[k])
        x = np.asarray(plant(x, np.array(T[:]), par, refs[k])).ravel()
        if k + 1 < len(rows):
            recorded = np.array([float(rows[k + 1][c]) for c in ("q1", "q2", "q3", "dq1", "dq2", "dq3")])
            np.testing.assert_allclose(x, recorded, rtol=1e-9, atol=1e-11, err_msg=f"period {k + 1}")
    fig = next(s for s in verified["scenarios"] if s["name"] == name)
    np.testing.assert_allclose(1e3 * np.max(dev), fig["max_error_mm"], rtol=1e-6)


def test_the_exported_manipulator_follows_any_path(reports, tmp_path):
    # Issue 26: the C reads the path as samples (t, r_d, ṙ_d, J_s, J̇_s per period), so a non-circular path
    # exports like the circle: the blended polyline's free-arm scenarios replay to the engine's torques
    # (1e-9 relative, as Hwang's circle).
    import workbench

    vr = workbench.verify(workbench.load_design(DESIGNS / "elbow-pick-place.toml"))
    folder = tmp_path / "c"
    prefix = _hwang_files(vr, folder)
    exe = _hwang_build(folder, prefix)
    for sc in ("free-simplified", "free-full"):
        rows = _replay(exe, sc, reports / "elbow-pick-place" / f"scenario-{sc}.csv")
        assert len(rows) > 6000 and _torque_deviation(rows) <= 1e-9, (sc, _torque_deviation(rows))
