"""Design files of manipulators (Hwang 1985) → :class:`ManipulatorDesignSpec`.

Besides the schema, loading checks what makes a design impossible before anything
is computed or written: the path must lie inside the arm's reach and clear of
its singular poses, and the speed along it within the hand's ``max_acceleration``
(the joint path is followed along it, see
:func:`workbench.synthesis.trajectory.joint_path`).
"""

from __future__ import annotations

import numpy as np

from workbench.control.registries import ADAPTATION_LAWS
from workbench.errors import DesignFileError
from workbench.figures import MANIPULATOR_FIGURES
from workbench.spec.reader import Table, readonly
from workbench.spec.schema import (
    LAWS,
    LENGTH_UNITS,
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

UNITS = tuple(LENGTH_UNITS)
SCENARIO_FIGURES = MANIPULATOR_FIGURES  # declared once, in workbench.figures
#: At most this many controller periods per run (memory: 25 logged signals per period and member).
MAX_PERIODS = 200_000


def parse_manipulator(root: Table, meta: Meta, file: str) -> ManipulatorDesignSpec:
    """Validate the tables of a manipulator design (``[design]`` already read into ``meta``)."""
    from workbench.spec.load import no_duplicate_names, read_check, read_paper

    arm = _arm(root.table("arm"))
    traj = _trajectory(root.table("trajectory"))
    model = _model(root.table("reference_model"))
    adapt = _adaptation(root.table("adaptation"))
    ctl = _controller(root.table("controller"), traj)
    study_t = root.table("study", required=False)
    study = _study(study_t, traj) if study_t is not None else None
    paper = tuple(read_paper(t) for t in root.tables("paper"))
    scenarios = tuple(_scenario(t, adapt) for t in root.tables("scenario"))
    names = [sc.name for sc in scenarios]
    for i, nm in enumerate(names):
        if nm in names[:i]:
            raise DesignFileError(f"'{nm}' is used twice", file=file, key=f"scenario[{i}].name", expected="unique scenario names")
    for sc in scenarios:
        if sc.baseline is not None and (sc.baseline not in names or sc.baseline == sc.name):
            raise DesignFileError(
                f"names '{sc.baseline}', which is not another scenario",
                file=file,
                key=f"scenario.{sc.name}.baseline",
                expected="the name of another [[scenario]]: " + (", ".join(n for n in names if n != sc.name) or "none declared"),
            )
    checks = tuple(read_check(t, set(names), SCENARIO_FIGURES) for t in root.tables("check"))
    no_duplicate_names(checks, file)
    root.finish()
    spec = root.build(
        ManipulatorDesignSpec,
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
    return spec


def _arm(t: Table) -> ManipulatorArmSpec:
    arm = t.build(
        ManipulatorArmSpec,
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
    """The path (its ``kind``'s keys, workbench.paths) and the speed along it: ``duration`` or a
    cruise ``speed``, the ``profile`` and its ``ramp``; ``revolutions`` only on a closed path."""
    from workbench.paths import parse_path
    from workbench.paths.timing import SPEED_PROFILES, duration_for_speed

    path = parse_path(t)
    rest = t.read(TrajectorySpec, skip=("duration", "speed", "ramp", "revolutions"))
    if path.closed:
        revs = t.number("revolutions", default=1.0, positive=True, maximum=1000.0)
    elif t.has("revolutions"):
        raise t.error("revolutions", f"is for closed paths; this {path.kind} is open", "no revolutions (or closed = true)")
    else:
        revs = 1.0
    length = path.length * revs
    if t.has("duration") and t.has("speed"):
        raise t.error("speed", "is given beside duration", "the move's duration (s) or its cruise speed (m/s), not both")
    if not (t.has("duration") or t.has("speed")):
        raise t.error("duration", "is missing", "the move's duration (s), or speed = its cruise speed (m/s)")
    ramps = SPEED_PROFILES[rest["profile"]].ramps
    if not ramps and t.has("ramp"):
        raise t.error(
            "ramp", f"does not apply to the {rest['profile']} profile (it has no cruise)", "no ramp, or another profile"
        )
    speed = t.number("speed", required=False, positive=True)
    if speed is None:
        duration = t.number("duration", positive=True)
        ramp = t.number("ramp", default=duration / 4, positive=True)
    else:
        ramp = t.number("ramp", default=length / speed / 3, positive=True)  # ramp = duration / 4, as with a duration
        duration = duration_for_speed(rest["profile"], length, speed, ramp)
    if not ramps:
        ramp = duration / 4  # unused by the profile; kept so that a retimed design scales alike
    tr = t.build(TrajectorySpec, **rest, path=path, revolutions=revs, duration=duration, speed=speed, ramp=ramp)
    t.finish()
    return tr


def _model(t: Table) -> ReferenceModelSpec:
    m = t.build(
        ReferenceModelSpec,
        lam1=t.vector("A1", length=3, positive=True),
        lam2=t.vector("A2", length=3, positive=True),
        gam1=t.vector("Gamma1", length=3, positive=True),
        gam2=t.vector("Gamma2", length=3, positive=True),
    )
    t.finish()
    return m


def _adaptation(t: Table) -> AdaptationGainsSpec:
    return t.whole(AdaptationGainsSpec)


def _controller(t: Table, tr: TrajectorySpec) -> ControllerSpec:
    c = t.build(
        ControllerSpec, **t.read(ControllerSpec), torque_limit=t.vector("torque_limit", length=3, positive=True, required=False)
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
    if t.has("laws") and t.has("law"):
        raise t.error("laws", "is given beside law", "one adaptive law (law) or a list of them (laws)")
    if t.has("laws"):
        v = t.raw("laws")
        adaptive = [x for x in LAWS if ADAPTATION_LAWS[x].adapts]
        if not isinstance(v, list) or not v or not all(isinstance(x, str) and x in adaptive for x in v):
            raise t.error("laws", f"is {v!r}", 'a list of adaptive laws, e.g. ["simplified", "full"] (fixed gains always run)')
        laws = tuple(dict.fromkeys(v))
    else:
        laws = (t.string("law", default="simplified", choices=tuple(LAWS)),)
    s = t.build(
        StudySpec,
        durations=tuple(float(x) for x in durations),
        length_units=tuple(_units(t, "length_units")),
        laws=laws,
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


def _scenario(t: Table, adapt: AdaptationGainsSpec) -> ManipulatorScenarioSpec:
    from workbench.spec.load import read_name

    name = read_name(t)
    off = t.vector("initial_offset", length=3, required=False)
    sc = t.build(
        ManipulatorScenarioSpec,
        name=name,
        **t.read(ManipulatorScenarioSpec, defaults={"length_unit": adapt.length_unit}),
        initial_offset=off if off is not None else readonly(np.zeros(3)),
        baseline=t.string("baseline", required=False),
    )
    t.finish()
    return sc
