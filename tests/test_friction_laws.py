"""Issue 29, item 4: the friction term of (4) as a choice (``[inner] compensation``), one law for the
numpy controller objects, the compiled engine and the exported C, and the motor encoder's counts
(``[sensors] encoder_resolution``)."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from conftest import DESIGNS, replay_identification

from workbench.control.laws import FRICTION_LAWS, friction_sign

TWO_MASS = DESIGNS / "feliu-two-mass.toml"


def test_the_laws():
    w = np.array([-3.0, -0.5, -0.1, 0.0, 0.1, 0.5, 3.0, np.nan])
    np.testing.assert_array_equal(friction_sign(w, 0, 0.3), np.nan_to_num(np.sign(w)))  # the paper's relay
    np.testing.assert_array_equal(friction_sign(w, 1, 0.3), [-1, -1, 0, 0, 0, 1, 1, 0])  # a deadband
    np.testing.assert_allclose(friction_sign(w, 2, 1.0), [-1, -0.5, -0.1, 0, 0.1, 0.5, 1, np.nan])  # saturated linear
    e = np.array([0.01, -0.01, 0.0005, -0.002, 0.004, 0.0, 0.0, 0.0])  # the error law: near rest, (θ_mr − θ_m)/width
    np.testing.assert_allclose(friction_sign(w, 3, 0.3, e, 0.002), [-1, -1, 0.25, -1, 1, 1, 1, 0])
    for law in range(len(FRICTION_LAWS)):  # scalars (the compiled engine's) give the arrays' numbers
        assert [float(friction_sign(float(x), law, 0.3, float(y), 0.002)) for x, y in zip(w[:-1], e[:-1], strict=True)] == list(
            friction_sign(w[:-1], law, 0.3, e[:-1], 0.002)
        )


@pytest.mark.parametrize("law", ["deadband", "smooth", "error"])
def test_the_engine_runs_the_controller_objects_law(cli, tmp_path, law):
    # The compiled loop with a remedy and a counting encoder, against the numpy controller objects
    # (InnerLoop.step, ArmBatch.step) driven by the recorded θ_mr: the same current at every tick.
    import workbench
    from workbench.control.arm_controller import inner_loop

    q = 2e-4
    sets = [
        "--set",
        f"inner.compensation={law}",
        "--set",
        "inner.compensation_width=0.5",
        "--set",
        f"sensors.encoder_resolution={q}",
    ]
    r = cli("verify", TWO_MASS, *sets, "--out", "out", "--no-report", "--json")
    assert r.code in (0, 1), r.err
    spec = workbench.load_design(
        TWO_MASS, overrides={"inner.compensation": law, "inner.compensation_width": 0.5, "sensors.encoder_resolution": q}
    )
    il = inner_loop(spec)
    assert il.compensation.friction == law and il.compensation.width == 0.5
    replay_identification(spec, tmp_path / "out" / "feliu-two-mass" / "scenario-identification.csv", 2000, encoder=q)


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
@pytest.mark.parametrize("law", ["smooth", "error"])
def test_the_exported_c_runs_the_same_law(cli, tmp_path, law):
    from test_export import _build, _replay, _worst

    f = tmp_path / f"{law}.toml"
    text = TWO_MASS.read_text().replace("[inner]\n", f'[inner]\ncompensation = "{law}"\ncompensation_width = 0.5\n', 1)
    assert f'compensation = "{law}"' in text
    kept, in_check = [], False  # without its checks: export needs passing ones, and the remedy moves the residuals
    for line in text.splitlines():
        if line.startswith("["):
            in_check = line.strip() == "[[check]]"
        if not in_check:
            kept.append(line)
    text = "\n".join(kept) + "\n"  # the check marking adaptive-133g-rule as diverging went with them:
    text = text.replace(
        "[default_checks.off]\n", '[default_checks.off]\nsaturation = "its diverging scenario is no longer marked"\n'
    )
    f.write_text(text)
    r = cli("verify", f, "--out", "rep", "--no-report")
    assert r.code in (0, 1), r.err
    r = cli("export", f, "--out", "c", "--no-measure", "--json")
    assert r.code == 0, r.err
    m = json.loads(r.out)
    exe = _build(tmp_path / "c" / "feliu-two-mass", m["prefix"])
    rows = _replay(exe, "nominal-133g", tmp_path / "rep" / "feliu-two-mass" / "scenario-nominal-133g.csv")
    assert len(rows) > 500 and _worst(rows) <= 1e-9


def test_the_error_law_ends_the_single_mass_hunting():
    # Issue 29, item 4's done-when: the single-mass arm's motor hunts 24 mrad peak-to-peak at the end of
    # nominal-54g with the paper's relay; with the error law (default width: two counts of the 1 mrad exact
    # encoder) it is inside the width: measured 0.99 mrad (24× less), the tip's 0.74 → 0.24 mrad.
    import workbench
    from workbench.sim.scenario import run_scenario

    pp = {}
    for law in ("sign", "error"):
        spec = workbench.load_design(DESIGNS / "feliu-single-mass.toml", {"inner.compensation": law})
        res = workbench.design(spec, optimise=False)
        run = run_scenario(res, next(sc for sc in spec.scenarios if sc.name == "nominal-54g"), trace=False)
        pp[law] = float(run.figures["residual_motor_pp"][0])
    assert pp["sign"] > 0.02 and pp["error"] <= pp["sign"] / 10 and pp["error"] <= 2e-3, pp
