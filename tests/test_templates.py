"""Issue 20, item 3: `workbench new` prints design files that design and verify as they stand."""

from __future__ import annotations

import pytest

import workbench
from workbench.kinds.flexible_arm.template import MAX_TEMPLATE_MASSES, flexible_arm_template


def test_new_flexible_arm_verifies_as_it_stands(cli, tmp_path):
    # The issue's own words: `workbench new flexible-arm > x.toml && workbench verify x.toml` exits 0.
    r = cli("new", "flexible-arm")
    assert r.code == 0 and r.err == ""
    (tmp_path / "x.toml").write_text(r.out)
    v = cli("verify", "x.toml", "--no-report")
    assert v.code == 0, v.out + v.err


@pytest.mark.parametrize("masses", range(1, MAX_TEMPLATE_MASSES + 1))
def test_every_offered_mass_count_passes_its_checks(tmp_path, masses):
    # Each count the command offers, by matrices and by geometry (the same beam): the whole sampled
    # loop stable, the move stable and at the goal. Also: both forms give the same model.
    loops = []
    for geometry in (False, True):
        f = tmp_path / f"arm-{geometry}.toml"
        f.write_text(flexible_arm_template(masses, geometry))
        vr = workbench.verify(workbench.load_design(f))
        assert vr.passed, [(c.name, c.value) for c in vr.checks if not c.passed]
        # the default checks included (issue 29): the margins at both break points and the saturation share
        names = {c.name for c in vr.checks}
        assert {"default: gain margin ≥ ×2 at θ_mr", "default: gain margin ≥ ×2 at the current"} <= names
        assert "default: move saturated ≤ 5 % of the run" in names
        # no saturation anywhere, and the identification's motor loop (the tip loop open) not growing
        warns = vr.quantities["warnings"]
        assert not [w for w in warns if "exceeds" in w or "motor loop alone" in w], warns
        loops.append(vr.quantities["loop"]["spectral_radius"])
    assert loops[0] == pytest.approx(loops[1], abs=1e-5)  # the matrices are printed to 6 digits


def test_new_refuses_what_it_does_not_offer(cli):
    for args, line in ((("robot",), "'robot' is not a kind of design"), (("flexible-arm", "--masses", "9"), "1 to 5")):
        r = cli("new", *args)
        assert r.code == 2 and r.err.count("\n") == 1 and line in r.err and r.out == "", r.err


def test_new_manipulator_verifies_as_it_stands(cli, tmp_path):
    r = cli("new", "manipulator")
    assert r.code == 0
    (tmp_path / "m.toml").write_text(r.out)
    v = cli("verify", "m.toml", "--no-report", "--json")
    assert v.code == 0, v.err
