"""Issue 31, item 3: every printed quantity carries the unit its file declares (workbench/spec/units.py's
rule), never one guessed from another quantity's unit; a gain margin says which way it goes."""

from __future__ import annotations

import json

import pytest
from conftest import DESIGNS

import workbench
from workbench.spec.units import declared_units


@pytest.mark.parametrize(
    "name, mass, torque",
    [
        ("feliu-single-mass", "g", "lb·in"),  # the motor's lb·in once made the payload print in lb
        ("feliu-two-mass", "lb", "lb·in"),
        ("two-mass-observer", "lb", "lb·in"),
        ("three-mass-arm", "kg", "N·m"),
        ("hwang-3dof", "kg", "N·m"),
    ],
)
def test_the_shipped_files_declare_their_units(name, mass, torque):
    u = declared_units(workbench.load_design(DESIGNS / f"{name}.toml").meta.units)
    assert (u.mass, u.torque) == (mass, torque)


def test_what_a_units_string_does_not_settle_is_said_so():
    u = declared_units("whatever the lab uses")
    assert (u.mass, u.torque) == (None, None)
    assert u.mass_label() == "the file's mass unit" and u.torque_label() == "the file's torque unit"
    assert declared_units("beam: oz (mass); motor: mN·m (torque)") == type(u)("oz", "mN·m")


def test_the_single_mass_payload_prints_in_grams(cli, tmp_path):
    golden = json.loads((DESIGNS.parent / "tests" / "golden" / "feliu-single-mass.verify.json").read_text())
    from io import StringIO

    from rich.console import Console

    from workbench.kinds.flexible_arm import tables as tables_flexible_arm

    buf = StringIO()
    tables_flexible_arm.flexible_arm_scenarios(Console(file=buf, width=200), golden)
    assert "payload (g)" in buf.getvalue() and "(lb)" not in buf.getvalue()


def test_the_identification_record_names_the_torque_unit(reports):
    head = (reports / "feliu-two-mass" / "scenario-identification.csv").read_text().splitlines()
    header = next(ln for ln in head if not ln.startswith("#"))
    assert "moment [lb·in]" in header and "[torque]" not in header


def test_a_gain_margin_says_which_way():
    from workbench.quantities import gain_margins

    num = lambda x, d: f"{x:.{d}g}"  # noqa: E731
    assert gain_margins({"gain_margin": 2.311, "gain_margin_low": 0.0}, num) == "gain up ×2.311, no lower limit"
    assert gain_margins({"gain_margin": 2.292, "gain_margin_low": 0.438}, num) == "gain up ×2.292, down ×0.438"
