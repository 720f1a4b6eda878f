"""Issue 16 (part): `workbench export` writes a flexible arm's controllers as C99 that compiles
warning-free under strict flags and, replayed on the scenario CSVs verify wrote, commands the
engine's current at every tick to 1e-9 relative."""

from __future__ import annotations

import csv
import json
import shutil
import subprocess

import numpy as np
import pytest
from conftest import DESIGNS

FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2"]
EXPORTED = {"feliu-two-mass": ("adaptive-54g", "nominal-133g", "adaptive-133g-rule"), "feliu-single-mass": None}

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc (on every machine here and in CI)")


def _build(folder, prefix, *extra):
    exe = folder / f"replay{''.join(extra).replace('-', '_')}"
    p = subprocess.run(["gcc", *FLAGS, *extra, f"{prefix}.c", f"{prefix}_replay.c", "-lm", "-o", str(exe)], cwd=folder,
                       capture_output=True, text=True)  # fmt: skip
    assert p.returncode == 0 and p.stderr == "", p.stderr  # warning-free
    return exe


def _replay(exe, scenario, csv_path):
    p = subprocess.run([str(exe), scenario], stdin=open(csv_path), capture_output=True, text=True, check=True)
    return list(csv.DictReader(p.stdout.splitlines()))


def _worst(rows):
    a = np.array([float(r["current"]) for r in rows])
    b = np.array([float(r["current_replay"]) for r in rows])
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(a), 1e-12)))


def _without_optimiser(name, tmp_path):
    """The shipped file, without the inner-loop optimisation (which only reports: the loops simulated
    use the file's A(z), B(z), so the controllers and the CSVs are the same) — to keep the test fast."""
    text = (DESIGNS / f"{name}.toml").read_text()
    if "optimise = true" not in text:
        return DESIGNS / f"{name}.toml"
    text = text.replace("optimise = true", "optimise = false").replace(
        'quantity = "inner.optimised.settling_time"', 'quantity = "inner.settling_time"'
    )
    f = tmp_path / f"{name}.toml"
    f.write_text(text)
    return f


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
        rows = _replay(double, sc, reports / name / f"scenario-{sc}.csv")
        assert len(rows) > 500 and _worst(rows) <= 1e-9, (sc, _worst(rows))
        # the reference the controller held and its estimate, too
        np.testing.assert_allclose(
            [float(x["theta_mr_replay"]) for x in rows], [float(x["motor_ref"]) for x in rows], rtol=1e-9, atol=1e-12
        )
    saturated = [x for x in rows if abs(float(x["current"])) >= 2.0]  # the amplifier's limit is exercised
    assert saturated or name == "feliu-single-mass"


def test_a_float_build_and_its_deviation(cli, reports, tmp_path):
    # The float library compiles warning-free. Measured on nominal-133g: its current differs from
    # the engine's by ~1e-6 A (median) and under 1e-4 A at 99 % of the ticks; where the motor is
    # nearly at rest, float can read the sign of ω̂_m differently, and (4)'s friction term then
    # differs by exactly CF/K (0.132 A) for that tick. Both are asserted.
    r = cli("export", DESIGNS / "feliu-two-mass.toml", "--out", "f", "--precision", "float", "--json")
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
    for design, line in (("hwang-3dof", "a manipulator's controller (19) cannot be exported yet"),
                         ("three-mass-arm", "it declares no [[scenario]]")):  # fmt: skip
        r = cli("export", DESIGNS / f"{design}.toml", "--out", "c")
        assert r.code == 2 and r.err.count("\n") == 1 and line in r.err, r.err
    f = tmp_path / "failing.toml"
    f.write_text(
        (DESIGNS / "feliu-two-mass.toml").read_text() + '\n[[check]]\nname = "impossible"\nquantity = "outer.gain.0"\nmax = 0.0\n'
    )
    r = cli("export", f, "--out", "c")
    assert r.code == 2 and "does not verify (failed: impossible)" in r.err, r.err
    assert not (tmp_path / "c").exists()
