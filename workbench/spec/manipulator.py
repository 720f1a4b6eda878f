"""Design files of manipulators (Hwang 1985) → :class:`ManipulatorDesignSpec`.

Besides the schema, loading checks what makes a design impossible before anything
is computed or written: the circle C must lie inside the arm's reach and clear of
its singular poses (the joint path is followed along C, see
:func:`workbench.synthesis.trajectory.joint_path`).
"""

from __future__ import annotations

import numpy as np

from workbench.errors import DesignFileError
from workbench.spec.reader import Table, readonly
from workbench.spec.schema import (
    AdaptationGainsSpec,
    ControllerSpec,
    ManipulatorArmSpec,
    ManipulatorDesignSpec,
    ManipulatorScenarioSpec,
    Meta,
    ReferenceModelSpec,
    StudySpec,
    TrajectorySpec,
)

__all__ = ["parse_manipulator", "SCENARIO_FIGURES", "LAWS", "UNITS", "LENGTH_UNITS"]

#: The laws of a scenario: (38), (47), fixed gains (32).
LAWS = ("full", "simplified", "fixed")
#: The length units the controller's δr_s, δṙ_s and v may be expressed in, with their size in m.
LENGTH_UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001}
UNITS = tuple(LENGTH_UNITS)
#: Figures every manipulator scenario produces (the keys a check may name under scenarios.<name>.)
SCENARIO_FIGURES = (
    "stable",
    "max_error_mm",
    "rms_error_mm",
    "final_error_mm",
    "max_error_change_mm",
    "max_error_ratio",
    "peak_torque",
    "blowup_time",
)
#: At most this many controller periods per run (memory: 25 logged signals per period and member).
MAX_PERIODS = 200_000


def parse_manipulator(root: Table, meta: Meta, file: str) -> ManipulatorDesignSpec:
    """Validate the tables of a manipulator design (``[design]`` already read into ``meta``)."""
    from workbench.spec.load import _check, _paper

    arm = _arm(root.table("arm"))
    traj = _trajectory(root.table("trajectory"))
    model = _model(root.table("reference_model"))
    adapt = _adaptation(root.table("adaptation"))
    ctl = _controller(root.table("controller"), traj)
    study_t = root.table("study", required=False)
    study = _study(study_t, traj) if study_t is not None else None
    paper = tuple(_paper(t) for t in root.tables("paper"))
    scenarios = tuple(_scenario(t, adapt, traj) for t in root.tables("scenario"))
    names = [sc.name for sc in scenarios]
    for i, nm in enumerate(names):
        if nm in names[:i]:
            raise DesignFileError(f"'{nm}' is used twice", file=file, key=f"scenario[{i}].name", expected="unique scenario names")
    for i, sc in enumerate(scenarios):
        if sc.baseline is not None and (sc.baseline not in names or sc.baseline == sc.name):
            raise DesignFileError(
                f"names '{sc.baseline}', which is not another scenario",
                file=file,
                key=f"scenario[{i}].baseline",
                expected="the name of another [[scenario]]: " + (", ".join(n for n in names if n != sc.name) or "none declared"),
            )
    checks = tuple(_check(t, set(names), SCENARIO_FIGURES) for t in root.tables("check"))
    root.finish()
    spec = ManipulatorDesignSpec(
        path=file,
        meta=meta,
        arm=arm,
        trajectory=traj,
        model=model,
        adaptation=adapt,
        controller=ctl,
        study=study,
        paper=paper,
        scenarios=scenarios,
        checks=checks,
    )
    _check_reachable(spec)
    return spec


def _check_reachable(spec: ManipulatorDesignSpec) -> None:
    """C inside the workspace and clear of singular poses, at every controller period
    (the study's revolution times change the speed along C, not the poses)."""
    from workbench.plants.manipulator import manipulator_functions
    from workbench.synthesis.manipulator import arm_params
    from workbench.synthesis.trajectory import joint_path, reference

    tr = spec.trajectory
    F = manipulator_functions(arm_params(spec.arm))
    n = int(round((tr.duration + tr.hold) / spec.controller.period)) + 1
    ref = reference(tr, np.arange(n) * spec.controller.period)
    joint_path(F, ref, tr.elbow, tr.max_condition, file=spec.path)


def _arm(t: Table) -> ManipulatorArmSpec:
    arm = ManipulatorArmSpec(
        a=t.vector("a", length=3),
        s=t.vector("s", length=3),
        alpha=readonly(np.radians(t.vector("alpha_deg", length=3))),
        offset=readonly(np.radians(t.vector("offset_deg", length=3))),
        masses=t.vector("masses", length=3, positive=True),
        com=t.matrix("com", shape=(3, 3)),
        gyration=_positive_matrix(t, "gyration"),
        gravity=t.number("gravity", default=9.81, nonnegative=True),
        hand=t.vector("hand", length=3),
    )
    if not np.any(arm.hand):
        raise t.error("hand", "is the origin of frame 3 (the elbow)", "the hand point in frame 3, e.g. [0, 0, 0.30] m")
    t.finish()
    return arm


def _positive_matrix(t: Table, name: str) -> np.ndarray:
    m = t.matrix(name, shape=(3, 3))
    bad = np.argwhere(~(m > 0))
    if bad.size:
        i, j = bad[0]
        raise t.error(name, f"[{i}][{j}] = {m[i, j]:g} is not positive", "radii of gyration > 0 (m)")
    return m


def _trajectory(t: Table) -> TrajectorySpec:
    duration = t.number("duration", positive=True)
    tr = TrajectorySpec(
        radius=t.number("radius", positive=True),
        center=t.vector("center", length=3),
        alpha=float(np.radians(t.number("alpha_deg"))),
        beta=float(np.radians(t.number("beta_deg"))),
        start=float(np.radians(t.number("start_deg", default=0.0))),
        revolutions=t.number("revolutions", default=1.0, positive=True),
        duration=duration,
        ramp=t.number("ramp", default=duration / 4, positive=True),
        hold=t.number("hold", default=1.0, nonnegative=True),
        elbow=t.string("elbow", default="up", choices=("up", "down")),
        max_condition=t.number("max_condition", default=1e3, positive=True),
    )
    if not 2 * tr.ramp <= tr.duration:
        raise t.error("ramp", f"{tr.ramp:g} s is more than half of duration = {tr.duration:g} s", "ramp ≤ duration / 2")
    if not tr.max_condition > 1:
        raise t.error("max_condition", f"{tr.max_condition:g} is not above 1", "a condition-number bound > 1, e.g. 1000")
    t.finish()
    return tr


def _model(t: Table) -> ReferenceModelSpec:
    m = ReferenceModelSpec(
        lam1=t.vector("A1", length=3, positive=True),
        lam2=t.vector("A2", length=3, positive=True),
        gam1=t.vector("Gamma1", length=3, positive=True),
        gam2=t.vector("Gamma2", length=3, positive=True),
    )
    t.finish()
    return m


def _adaptation(t: Table) -> AdaptationGainsSpec:
    a = AdaptationGainsSpec(
        G_p=t.number("G_p", nonnegative=True),
        G_i=t.number("G_i", positive=True),
        gamma_p=t.number("gamma_p", positive=True),
        gamma_v=t.number("gamma_v", positive=True),
        gamma_k=t.number("gamma_k", positive=True),
        length_unit=t.string("length_unit", choices=UNITS),
    )
    t.finish()
    return a


def _controller(t: Table, tr: TrajectorySpec) -> ControllerSpec:
    c = ControllerSpec(
        period=t.number("period", positive=True),
        substeps=t.integer("substeps", default=2, minimum=1, expected="a whole number of RK4 steps per period ≥ 1"),
        torque_limit=t.vector("torque_limit", length=3, positive=True, required=False),
    )
    periods = (tr.duration + tr.hold) / c.period
    if periods > MAX_PERIODS:
        raise t.error(
            "period",
            f"{c.period:g} s gives {periods:.3g} periods over trajectory.duration + hold",
            f"at most {MAX_PERIODS} periods per run (each logs 25 signals per member)",
        )
    t.finish()
    return c


def _study(t: Table, tr: TrajectorySpec) -> StudySpec:
    durations = t.vector("durations", positive=True)
    s = StudySpec(
        durations=tuple(float(x) for x in durations),
        length_units=tuple(_units(t, "length_units")),
        law=t.string("law", default="simplified", choices=LAWS),
    )
    t.finish()
    return s


def _units(t: Table, name: str) -> list[str]:
    v = t.raw(name, required=True)
    if not isinstance(v, list) or not v or not all(isinstance(x, str) for x in v):
        raise t.error(name, "is not a list of unit names", 'e.g. ["m", "cm", "mm"]')
    for x in v:
        if x not in UNITS:
            raise t.error(name, f"'{x}' is not a length unit", "one of " + ", ".join(map(repr, UNITS)))
    return v


def _scenario(t: Table, adapt: AdaptationGainsSpec, tr: TrajectorySpec) -> ManipulatorScenarioSpec:
    from workbench.spec.load import NAME_RE

    name = t.string("name")
    if not NAME_RE.match(name):
        raise t.error("name", f"'{name}' is not a valid name", "lower-case letters, digits and '-'")
    off = t.vector("initial_offset", length=3, required=False)
    sc = ManipulatorScenarioSpec(
        name=name,
        law=t.string("law", choices=LAWS),
        load=t.number("load", default=0.0, nonnegative=True),
        length_unit=t.string("length_unit", default=adapt.length_unit, choices=UNITS),
        load_in_gravity=t.boolean("load_in_gravity", default=False),
        load_time=t.number("load_time", default=0.0, nonnegative=True),
        initial_offset=off if off is not None else readonly(np.zeros(3)),
        baseline=t.string("baseline", required=False),
    )
    if sc.load_time >= tr.duration + tr.hold:
        raise t.error("load_time", f"{sc.load_time:g} s is after the run ends", f"a time before {tr.duration + tr.hold:g} s")
    if np.linalg.norm(sc.initial_offset) >= tr.radius:
        raise t.error("initial_offset", "is as large as the circle", f"an offset (m) well below radius = {tr.radius:g} m")
    t.finish()
    return sc
