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
    for law in range(len(FRICTION_LAWS)):  # scalars (the compiled engine's) give the arrays' numbers
        assert [float(friction_sign(float(x), law, 0.3)) for x in w[:-1]] == list(friction_sign(w[:-1], law, 0.3))


@pytest.mark.parametrize("law", ["deadband", "smooth"])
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
def test_the_exported_c_runs_the_same_law(cli, tmp_path):
    from test_export import _build, _replay, _worst

    f = tmp_path / "smooth.toml"
    text = TWO_MASS.read_text().replace("[inner]\n", '[inner]\ncompensation = "smooth"\ncompensation_width = 0.5\n', 1)
    assert 'compensation = "smooth"' in text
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
