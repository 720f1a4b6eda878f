"""A flexible arm's design file (Feliu et al. 1989) → its validated :class:`DesignSpec`: the tables
``[arm]``, ``[motor]``, ``[inner]``, ``[outer]``, ``[feedforward]``, ``[sensors]``, ``[[scenario]]``,
``[default_checks]``, ``[tune]`` (docs/reference/design-files.md)."""

from __future__ import annotations

import numpy as np

from workbench.errors import DesignError
from workbench.spec.load import MAX_MASSES, no_duplicate_names, read_check, read_name, read_paper
from workbench.spec.reader import Table, readonly
from workbench.spec.schema import (
    ArmSpec,
    DefaultChecksSpec,
    DesignSpec,
    ExcitationSpec,
    FeedforwardSpec,
    InnerSpec,
    Meta,
    MotorSpec,
    OuterSpec,
    PDSpec,
    ScenarioSpec,
    SensorSpec,
    TuneSpec,
)

__all__ = ["parse_flexible_arm"]


def parse_flexible_arm(root: Table, meta: Meta, file: str) -> DesignSpec:
    """A flexible arm's design file (Feliu et al. 1989), its tables read from ``root``."""
    arm = _arm(root.table("arm"))
    outer = _outer(root.table("outer"), arm.n)
    motor_t = root.table("motor", required=False)
    motor = _motor(motor_t) if motor_t is not None else None
    inner_t = root.table("inner", required=False)
    inner = _inner(inner_t) if inner_t is not None else None
    if inner is not None:  # the rules between tables (DesignSpec), before the rest is read
        root.build(DesignSpec, path=file, meta=meta, arm=arm, outer=outer, motor=motor, inner=inner)
    paper = tuple(read_paper(t) for t in root.tables("paper"))
    sens_t = root.table("sensors", required=False)
    sensors = _sensors(sens_t) if sens_t is not None else SensorSpec()
    adapt_t = root.table("adaptation", required=False)
    payload_range = None
    if adapt_t is not None:
        pr = adapt_t.vector("payload_range", length=2, positive=True)
        payload_range = (float(pr[0]), float(pr[1]))
        adapt_t.finish()
    ff_t = root.table("feedforward", required=False)
    feedforward = _feedforward(ff_t) if ff_t is not None else FeedforwardSpec()
    read = [_scenario(t, arm, motor, sensors) for t in root.tables("scenario")]
    scenarios = tuple(sc for sc in read if isinstance(sc, ScenarioSpec))
    excitations = tuple(sc for sc in read if isinstance(sc, ExcitationSpec))
    names = [sc.name for sc in scenarios]
    checks = tuple(read_check(t, set(names), excitations={x.name for x in excitations}) for t in root.tables("check"))
    no_duplicate_names(checks, file)
    tune_t = root.table("tune", required=False)
    tune = None
    if tune_t is not None:
        tune = _with_names(tune_t, TuneSpec, "tunables", 'e.g. ["R2", "inner.coupling_gain"]')
    dc_t = root.table("default_checks", required=False)
    default_checks = _default_checks(dc_t) if dc_t is not None else DefaultChecksSpec()
    root.finish()
    return root.build(
        DesignSpec,
        path=file,
        meta=meta,
        arm=arm,
        outer=outer,
        motor=motor,
        inner=inner,
        paper=paper,
        sensors=sensors,
        scenarios=scenarios,
        checks=checks,
        payload_range=payload_range,
        feedforward=feedforward,
        excitations=excitations,
        default_checks=default_checks,
        tune=tune,
    )


def _default_checks(t: Table) -> DefaultChecksSpec:
    values = t.read(DefaultChecksSpec)
    off_t = t.table("off", required=False)
    off = []
    if off_t is not None:
        for name in list(off_t.data):
            off.append((name, off_t.string(name)))
        off_t.finish()
    t.finish()
    return t.build(DefaultChecksSpec, off=tuple(off), **values)


def _feedforward(t: Table) -> FeedforwardSpec:
    return t.whole(FeedforwardSpec)


def _with_names(t: Table, cls, key: str, example: str):
    """A spec of ``cls`` read from ``t``: its rules' parameters, and ``key``, a list of names (the spec's
    own rules say which names), kept as a tuple; the table finished."""
    got = t.raw(key)
    if got is not None and not (isinstance(got, list) and all(isinstance(x, str) for x in got)):
        raise t.error(key, "is not a list of names", example)
    values = t.read(cls)
    t.finish()
    return t.build(cls, **values, **({key: tuple(got)} if got is not None else {}))


def _sensors(t: Table) -> SensorSpec:
    return _with_names(t, SensorSpec, "measured", 'e.g. ["theta_m", "root_strain"]')


#: The quantity heads whose second part names an element of a list by its ``name``.
def _scenario(t: Table, arm: ArmSpec, motor: MotorSpec | None, sensors: SensorSpec) -> ScenarioSpec | ExcitationSpec:
    name = read_name(t)
    inherited = {  # a scenario's defaults that are the design's own values
        "coulomb": motor.coulomb if motor else 0.0,
        "noise": sensors.noise,
        "lowpass": sensors.lowpass,
        "fit": sensors.fit,
    }
    if t.raw("experiment") == "identification":
        inherited = {"coulomb": inherited["coulomb"], "noise": sensors.noise, "payload": float(arm.masses[-1])}
        band = t.vector("band", length=2, required=False, nonnegative=True)
        band = (0.0, 0.0) if band is None else (float(band[0]), float(band[1]))
        sc = t.build(ExcitationSpec, name=name, band=band, **t.read(ExcitationSpec, defaults=inherited))
        t.finish()
        return sc
    moves = ()
    if t.has("moves"):
        m = t.matrix("moves")
        if m.shape[1] != 3:
            raise t.error("moves", f"has rows of {m.shape[1]} numbers", "[t_start s, goal rad, move_time s] per move")
        for key in ("distance", "move_time"):
            if t.has(key):
                raise t.error(key, "is given with moves", "either moves or one distance and move_time")
        moves = tuple((float(a), float(b), float(c)) for a, b, c in m)
        for i, (t0, _, T) in enumerate(moves):  # before anything is derived from them
            if t0 < 0 or T <= 0:
                raise t.error(f"moves[{i}]", f"is [{t0:g}, {moves[i][1]:g}, {T:g}]", "[t_start ≥ 0 s, goal rad, move_time > 0 s]")
        inherited |= {"distance": moves[-1][1], "move_time": max(c for _, _, c in moves)}
    sc = t.build(ScenarioSpec, name=name, moves=moves, **t.read(ScenarioSpec, defaults=inherited))
    t.finish()
    return sc


def _arm(t: Table) -> ArmSpec:
    masses = t.vector("masses", positive=True)
    n = len(masses)
    if n > MAX_MASSES:
        raise t.error("masses", f"has {n} masses", f"at most {MAX_MASSES} lumped masses")
    if t.has("lengths"):
        for k in ("stiffness", "input", "coupling"):
            if t.has(k):
                raise t.error(
                    k, "is given together with arm.lengths", "either lengths + EI (geometry) or stiffness + input (+ coupling)"
                )
        from workbench.plants.geometry import arm_matrices_from_geometry

        lengths = t.vector("lengths", length=n, positive=True)
        EI = t.number("EI", positive=True)
        t.finish()
        stiffness, inp, coupling = (readonly(a) for a in arm_matrices_from_geometry(lengths, EI))
        _check_restoring(t, masses, stiffness)
        return t.build(ArmSpec, masses=masses, stiffness=stiffness, input=inp, coupling=coupling, lengths=lengths, EI=EI)
    stiffness = t.matrix("stiffness", shape=(n, n))
    inp = t.vector("input", length=n)
    coupling = t.vector("coupling", length=n + 1, required=False)
    t.finish()
    _check_restoring(t, masses, stiffness)
    if not np.any(inp):
        raise DesignError(
            "is all zeros: the motor does not move the beam", file=t.file, key="arm.input", expected="a non-zero EI·B"
        )
    return t.build(ArmSpec, masses=masses, stiffness=stiffness, input=inp, coupling=coupling)


def _check_restoring(t: Table, masses: np.ndarray, stiffness: np.ndarray) -> None:
    """ℳ⁻¹·EI·𝒜 must have real negative eigenvalues: every mode has a restoring force."""
    w = np.linalg.eigvals(stiffness / masses[:, None])
    scale = max(np.max(np.abs(w)), np.finfo(float).tiny)
    bad = [x for x in w if x.real > -1e-13 * scale or abs(x.imag) > 1e-6 * scale]
    if bad:
        x = bad[0]
        raise DesignError(
            f"has no restoring force for every mode (eigenvalue {x.real:.6g}{x.imag:+.3g}j of M⁻¹·EI·A)",
            file=t.file,
            key="arm.stiffness",
            expected="M⁻¹·EI·A with real negative eigenvalues (a stiff beam, (1))",
        )


def _outer(t: Table, n: int) -> OuterSpec:
    values = t.read(OuterSpec)
    raw = t.raw("R1", required=True)
    if isinstance(raw, list) and raw and all(isinstance(r, list) for r in raw):
        R1 = t.matrix("R1", shape=(2 * n, 2 * n))
        if not np.allclose(R1, R1.T, rtol=1e-12, atol=0):
            raise t.error("R1", "is not symmetric", "a symmetric positive semi-definite 2n×2n matrix")
    else:
        R1 = readonly(np.diag(t.vector("R1", length=2 * n, nonnegative=True)))
    if np.min(np.linalg.eigvalsh(R1)) < -1e-12 * max(1.0, np.max(np.abs(R1))):
        raise t.error("R1", "is not positive semi-definite", "R1 ⪰ 0")
    pd_t = t.table("pd", required=False)
    pd = None
    if pd_t is not None:
        pd = pd_t.whole(PDSpec)
    t.finish()
    return t.build(OuterSpec, R1=R1, pd=pd, **values)


def _motor(t: Table) -> MotorSpec:
    return t.whole(MotorSpec)


def _coeffs(t: Table, name: str) -> tuple[float, float]:
    v = t.vector(name, length=2)
    return (float(v[0]), float(v[1]))


def _inner(t: Table) -> InnerSpec:
    values = t.read(InnerSpec)
    spec = t.build(InnerSpec, A=_coeffs(t, "A"), B=_coeffs(t, "B"), **values)
    t.finish()
    return spec
