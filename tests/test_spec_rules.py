"""A spec cannot be built invalid: the rules of workbench/spec/rules.py, declared once in the
schema, hold for the loader, for dataclasses.replace and for specs built in Python."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import DESIGNS

import workbench
from workbench.spec import schema
from workbench.spec.reader import Table
from workbench.spec.rules import RuleError, rules_of

TWO = workbench.load_design(DESIGNS / "feliu-two-mass.toml")
HWANG = workbench.load_design(DESIGNS / "hwang-3dof.toml")
R = dataclasses.replace


@pytest.mark.parametrize(
    "build, line",
    [
        (lambda: R(TWO.motor, inertia=-1.0), "motor.inertia: -1 is not positive (expected a value > 0)"),
        (lambda: R(TWO.inner, settle_band=1.5), "inner.settle_band: 1.5 is not a fraction"),
        (lambda: R(TWO.inner, delay=-1), "inner.delay: -1 is below 0"),
        (lambda: R(TWO.outer, R2=0.0), "outer.R2: 0 is not positive"),
        (lambda: R(TWO.sensors, fit=4), "sensors.fit: 4 is even"),
        (lambda: R(TWO.scenarios[0], fit=8), "scenario.adaptive-54g.fit: 8 is even"),
        (
            lambda: R(TWO.scenarios[0], retune="rulez"),
            "scenario.adaptive-54g.retune: 'rulez' is not a valid choice: did you mean 'rule'?",
        ),
        (lambda: R(TWO.scenarios[0], payload=float("nan")), "scenario.adaptive-54g.payload: is nan (expected a finite number)"),
        (lambda: R(TWO.feedforward, method="qp", motor_max=np.inf, rate_max=np.inf), "feedforward.method: 'qp' needs bounds"),
        (lambda: R(TWO.arm, masses=np.array([0.1, -0.2])), "arm.masses[1]: -0.2 is not positive"),
        (
            lambda: R(TWO, outer=R(TWO.outer, period=0.0045)),
            "outer.period: 0.0045 s is not a whole multiple of inner.period = 0.003 s",
        ),
        (lambda: R(TWO, motor=None), "motor: is missing"),
        (lambda: R(TWO, scenarios=(*TWO.scenarios, TWO.scenarios[0])), "scenario[5].name: 'adaptive-54g' is used twice"),
        (
            lambda: R(TWO, feedforward=R(TWO.feedforward, method="analytic", motor_max=np.inf, rate_max=np.inf)),
            "scenario.adaptive-54g-qp.feedforward: asks for the QP feedforward without bounds",
        ),
        (lambda: R(HWANG.trajectory, ramp=HWANG.trajectory.duration), "trajectory.ramp:"),
        (lambda: R(HWANG.scenarios[0], law="fast"), "is not a valid choice"),
        (lambda: R(HWANG.controller, substeps=0), "controller.substeps: 0 is below 1"),
        (lambda: R(HWANG.arm, hand=np.zeros(3)), "arm.hand: is the origin of frame 3"),
        (lambda: R(HWANG.arm, gyration=-HWANG.arm.gyration), "arm.gyration[0][0]:"),
        (lambda: R(HWANG.model, lam1=np.array([1.0, 0.0, 1.0])), "reference_model.A1[1]: 0 is not positive"),
        (lambda: R(HWANG.study, length_units=("km",)), "study.length_units: 'km' is not a length unit"),
        (lambda: R(HWANG.checks[0], expect="yes", max=None, min=None), "expect: is str"),
        (
            lambda: R(
                TWO.checks[0], min=2.0, max=1.0, expect=None, values=None, min_decay=None, min_damping=None, max_frequency=None
            ),
            "min: 2 is above max = 1",
        ),
    ],
)
def test_replace_cannot_build_an_invalid_spec(build, line):
    with pytest.raises(RuleError) as exc:
        build()
    assert line in exc.value.line()


def test_the_shipped_specs_satisfy_their_rules():
    # Every spec object of the shipped designs rebuilt field for field passes its rules.
    for spec in (TWO, HWANG):
        for part in dataclasses.fields(spec):
            v = getattr(spec, part.name)
            for obj in v if isinstance(v, tuple) else (v,):
                if dataclasses.is_dataclass(obj):
                    R(obj)


@pytest.mark.parametrize(
    "cls", [schema.OuterSpec, schema.FeedforwardSpec, schema.SensorSpec, schema.InnerSpec, schema.ScenarioSpec]
)
def test_the_reader_takes_its_defaults_from_the_schema(cls):
    # Defaults are declared once: reading a table that omits a parameter gives the field's default.
    fields = {f.name: f for f in dataclasses.fields(cls)}
    with_default = [n for n in rules_of(cls) if fields[n].default is not dataclasses.MISSING]
    assert with_default  # every class here has some
    got = Table({}, "t", "f.toml").read(cls, skip=[n for n in rules_of(cls) if n not in with_default])
    assert got == {n: fields[n].default for n in with_default}


def test_errors_name_things_as_the_file_does(tmp_path):
    # Issue 20, item 5: an element of [[scenario]] / [[check]] by its name, a key's case named, and a
    # suggestion shown as one ("did you mean …?"), not as "(expected did you mean …?)".
    from workbench.errors import DesignFileError

    text = (DESIGNS / "feliu-two-mass.toml").read_text()
    cases = [
        (text.replace('controller = "adaptive"', 'controller = "adaptiv"', 1),
         "scenario.adaptive-54g.controller: 'adaptiv' is not a valid choice: did you mean 'adaptive'?"),
        (text.replace('name = "LQR poles of (34) within 1 %"\nquantity = "outer.closed_loop_poles"',
                      'name = "LQR poles of (34) within 1 %"\nquantity = "outer.closed_loop_pols"'),
         'check["LQR poles of (34) within 1 %"].quantity: names an unknown quantity'),
    ]  # fmt: skip
    geo = (DESIGNS / "three-mass-arm.toml").read_text().replace("EI = 2.0", "ei = 2.0")
    cases.append((geo, "arm.EI: is missing: found 'ei': keys are case-sensitive, write 'EI'"))
    for i, (t, line) in enumerate(cases):
        f = tmp_path / f"e{i}.toml"
        f.write_text(t)
        with pytest.raises(DesignFileError) as e:
            import workbench

            workbench.verify(workbench.load_design(f))
        assert line in e.value.line(), e.value.line()
        assert "(expected did you mean" not in e.value.line()
