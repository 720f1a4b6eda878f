"""Issue 29, item 5: the verdicts every flexible arm gets (``[default_checks]``, docs/reference/design-files.md, "Verdicts"):
the whole loop's margins at both break points, saturation while the analysis assumes the linear
loop, and θ_m's limit cycle; a failing default check fails verify; each one off or loosened says
why; the reports index shows the warnings beside PASS/FAIL."""

from __future__ import annotations

import json

import pytest
from conftest import DESIGNS, SHIPPED

import workbench
from workbench.checks import default_checks

THREE = DESIGNS / "three-mass-arm.toml"


def _without_defaults(text: str) -> str:
    out, skip = [], False
    for line in text.splitlines():
        if line.startswith("["):
            skip = line.strip() in ("[default_checks]", "[default_checks.off]")
        if not skip:
            out.append(line)
    return "\n".join(out) + "\n"


def test_every_flexible_arm_gets_them():
    spec = workbench.load_design(DESIGNS / "feliu-two-mass.toml")
    names = [c.name for c in default_checks(spec)]
    # margins off (the paper's design, with its reason); saturation for the stable-expected scenarios only
    assert not any("margin" in n for n in names)
    assert "default: adaptive-133g saturated ≤ 8 % of the run" in names
    assert not any("adaptive-133g-rule" in n for n in names)  # the file expects it to diverge
    bare = workbench.load_design(DESIGNS / "hwang-3dof.toml")
    assert default_checks(bare) == ()  # a manipulator: none (no [inner])


def test_a_failing_default_check_fails_verify(cli, tmp_path):
    # the two-mass arm without its [default_checks]: the paper's design fails the defaults (12.4° at θ_mr, the
    # 133 g experiment saturated 7 % of its run, the motor's limit cycle), and verify exits 1 although every
    # check of the file passes
    f = tmp_path / "two.toml"
    f.write_text(_without_defaults((DESIGNS / "feliu-two-mass.toml").read_text()))
    r = cli("verify", f, "--json", "--no-report")
    assert r.code == 1, r.err
    d = json.loads(r.out)
    failed = {c["name"] for c in d["checks"] if not c["passed"]}
    assert {
        "default: phase margin ≥ 30° at θ_mr",
        "default: adaptive-133g saturated ≤ 5 % of the run",
        "default: adaptive-54g θ_m limit cycle ≤ 1 mrad",
    } <= failed, failed
    assert all(c["name"].startswith("default") for c in d["checks"] if not c["passed"])


def test_the_tuned_three_mass_arm_passes_them_all():
    # docs/explanation/decisions.md, "Tuning goals": tuned, the three-mass arm meets ×2 and 30° at both break points, and its motor
    # no longer hunts (0 mrad at the end of both runs): no default check is off or loosened
    spec = workbench.load_design(THREE)
    assert spec.default_checks.off == () and spec.default_checks.gain_margin == 2.0 and spec.default_checks.phase_margin == 30.0
    vr = workbench.verify(spec)
    assert vr.passed, [(c.name, c.value) for c in vr.checks if not c.passed]
    m = vr.quantities["loop"]["margins"]
    assert min(m["reference"]["gain_margin"], m["current"]["gain_margin"]) > 2.4
    assert min(m["reference"]["phase_margin"], m["current"]["phase_margin"]) > 35


@pytest.mark.parametrize(
    "table, line",
    [
        ('[default_checks.off]\nmargins = ""', "default_checks.off.margins: has no reason"),
        ('[default_checks.off]\nmarginz = "x"', "default_checks.off.marginz: is not a default check"),
        ("[default_checks]\nphase_margin = 20", "default_checks.reason: is missing for phase_margin"),
        ("[default_checks]\nsaturation_share = 0.5", "default_checks.reason: is missing for saturation_share"),
        ("[default_checks]\ngain_margin = 0.9", "default_checks.gain_margin: 0.9 is not above 1"),
    ],
)
def test_turning_one_off_says_why(cli, tmp_path, table, line):
    f = tmp_path / "three.toml"
    f.write_text(_without_defaults(THREE.read_text()) + "\n" + table + "\n")
    r = cli("design", f)
    assert r.code == 2 and r.err.count("\n") == 1 and line in r.err, r.err


def test_the_shipped_designs_say_why(reports):
    for path in SHIPPED:
        d = json.loads((reports / path.stem / "verify.json").read_text())
        dc = d.get("default_checks")
        if dc is None:
            assert "mrac" in d  # a manipulator: no motor loop, no default checks
            continue
        assert all(len(why) > 40 for why in dc["off"].values()), dc  # a reason, not a word
        page = (reports / path.stem / "index.html").read_text()
        for name in dc["off"]:
            assert f"default check {name} turned off" in page
    index = (reports / "index.html").read_text()
    assert "<th>warnings</th><th>worst warning</th>" in index
    assert "the commanded current exceeds" in index  # the two-mass arm's saturated phases, beside its PASS
