"""Design file (TOML) → validated :class:`DesignSpec`."""

from __future__ import annotations

import difflib
import re
import tomllib

import numpy as np

from workbench.errors import DesignError, DesignFileError
from workbench.figures import EXCITATION_FIGURES, SCENARIO_FIGURES, SCENARIO_FLAGS  # noqa: F401  (declared once)
from workbench.spec.reader import Table, readonly
from workbench.spec.schema import (
    ArmSpec,
    CheckSpec,
    DefaultChecksSpec,
    DesignSpec,
    ExcitationSpec,
    FeedforwardSpec,
    InnerSpec,
    Meta,
    MotorSpec,
    OuterSpec,
    PaperValue,
    PDSpec,
    ScenarioSpec,
    SensorSpec,
    TuneSpec,
)

__all__ = ["parse_flexible_arm"]

NAME_RE = re.compile(r"^[a-z0-9]+(-[a-z0-9]+)*$")
#: A design's or a scenario's name becomes a file name: at most this long.
MAX_NAME = 64
#: Lumped masses at most (Part I's arms have up to 3; the model's polynomials are of degree 2n).
MAX_MASSES = 10


def read_name(t: Table) -> str:
    """The ``name`` of a design or a scenario: lower-case words joined by single '-', ≤ MAX_NAME long."""
    name = t.string("name")
    if not NAME_RE.match(name):
        raise t.error("name", f"'{name}' is not a valid name", "lower-case letters, digits and single '-', e.g. 'feliu-two-mass'")
    if len(name) > MAX_NAME:
        raise t.error("name", f"is {len(name)} characters long", f"at most {MAX_NAME} (it names files)")
    return name


def require_scenario(spec, name: str, key: str) -> None:
    """``name`` must be one of ``spec``'s scenarios: else one line naming the nearest (exit 2)."""
    from workbench.errors import OptionError

    names = [sc.name for sc in spec.scenarios]
    if name in [x.name for x in getattr(spec, "excitations", ())]:
        raise OptionError(
            f"'{name}' is an identification experiment (no closed-loop controller to run)", key=key,
            expected="one of " + (", ".join(names) or "none declared") + "; its record is verify's scenario CSV",
        )  # fmt: skip
    if name not in names:
        near = difflib.get_close_matches(name, names, n=1)
        raise OptionError(
            f"no scenario '{name}' in {spec.path}",
            key=key,
            expected=f"did you mean '{near[0]}'?" if near else "one of " + (", ".join(names) or "none declared"),
        )


def parse_value(raw: str):
    """A ``--set`` value as TOML reads it (``1``, ``0.2``, ``[1, 2, 0, 0]``, ``true``, ``"x"``); a bare
    word that is not TOML (``adaptive``) is that string."""
    from workbench.errors import OptionError

    try:
        data = tomllib.loads(f"v = {raw}")
    except tomllib.TOMLDecodeError:
        if "\n" in raw or "\r" in raw or "=" in raw:
            raise OptionError(
                f"{raw!r} is not one TOML value", key="--set", expected="one value: a number, a list, true/false or a string"
            ) from None
        return raw
    except RecursionError:
        raise OptionError("the value is nested too deeply", key="--set", expected="a value a few levels deep") from None
    if list(data) != ["v"]:  # a newline let a second key in
        raise OptionError(
            f"{raw!r} is not one TOML value", key="--set", expected="one value: a number, a list, true/false or a string"
        )
    return data["v"]


def apply_overrides(data: dict, overrides, file: str) -> tuple:
    """Set each dotted ``key`` of ``overrides`` (a mapping or (key, value) pairs) in the file's data.

    ``scenario.NAME.key`` (and ``check.NAME.key``) address the ``[[scenario]]`` of that name; a
    table the file does not have is created (its keys are then validated like the file's). Returns
    the pairs applied, values as read."""
    from workbench.errors import OptionError

    pairs = tuple(overrides.items()) if hasattr(overrides, "items") else tuple(overrides)
    out = []
    for key, raw in pairs:
        value = parse_value(raw) if isinstance(raw, str) else raw
        parts = key.split(".")
        if len(parts) < 2 or not all(parts):
            raise OptionError(f"'{key}' is not a dotted key", key="--set", expected="TABLE.KEY=VALUE, e.g. outer.R2=1")
        node = data
        i = 0
        while i < len(parts) - 1:
            part = parts[i]
            here = node.get(part)
            if isinstance(here, list):  # an array of tables: the next part is an element's name
                if i + 1 >= len(parts) - 1:
                    raise OptionError(f"'{key}' names no [[{part}]]", key="--set", expected=f"{part}.NAME.KEY=VALUE")
                name = parts[i + 1]
                found = [t for t in here if isinstance(t, dict) and t.get("name") == name]
                if not found:
                    names = ", ".join(str(t.get("name")) for t in here if isinstance(t, dict))
                    raise OptionError(f"'{key}': {file} has no [[{part}]] named '{name}'", key="--set", expected=names or None)
                node = found[0]
                i += 2
                continue
            if here is None:
                here = node[part] = {}
            elif not isinstance(here, dict):
                raise OptionError(f"'{key}': {'.'.join(parts[: i + 1])} is not a table", key="--set")
            node = here
            i += 1
        node[parts[-1]] = value
        out.append((key, value))
    return tuple(out)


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
    paper = tuple(_paper(t) for t in root.tables("paper"))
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
    checks = tuple(_check(t, set(names), excitations={x.name for x in excitations}) for t in root.tables("check"))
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
NAMED_LISTS = ("scenarios.", "identification.")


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


def _check(
    t: Table, scenario_names: set[str], figures: tuple[str, ...] = SCENARIO_FIGURES, excitations: frozenset | set = frozenset()
) -> CheckSpec:
    name = t.string("name")
    quantity = t.string("quantity")
    parts = quantity.split(".")
    if parts[0] == "scenarios" and len(parts) > 2 and parts[1] in excitations:
        raise t.error(
            "quantity", f"'{parts[1]}' is an identification experiment", f"identification.{parts[1]}.{'.'.join(parts[2:])}"
        )
    if parts[0] == "identification":  # an identification experiment's figures, as a scenario's
        scenario_names, figures = set(excitations), EXCITATION_FIGURES
        parts = ["scenarios", *parts[1:]]
    if parts[0] == "scenarios":
        figure = ".".join(parts[2:])
        if len(parts) < 3:
            raise t.error(
                "quantity", f"'{quantity}' is not scenarios.<name>.<figure>", "e.g. scenarios.adaptive-54g.max_tip_error"
            )
        if parts[1] not in scenario_names:
            import difflib

            near = difflib.get_close_matches(parts[1], sorted(scenario_names), n=1)
            hint = (
                f"did you mean '{near[0]}'?"
                if near
                else f"one of: {', '.join(sorted(scenario_names)) or 'no scenarios declared'}"
            )
            raise t.error("quantity", f"names an unknown scenario '{parts[1]}'", hint)
        if figure not in figures:
            import difflib

            near = difflib.get_close_matches(figure, figures, n=1)
            raise t.error(
                "quantity",
                f"'{figure}' is not a scenario figure",
                f"did you mean '{near[0]}'?" if near else ", ".join(figures),
            )
    raw_values = t.raw("values")
    values = t.matrix("values", required=False) if raw_values is not None else None
    if values is not None and (values.ndim != 2 or values.shape[1] != 2):
        raise t.error("values", "is not a list of [re, im] pairs", "[[re, im], …]")
    ck = t.build(
        CheckSpec,
        name=name,
        quantity=quantity,
        max=t.number("max", required=False),
        min=t.number("min", required=False),
        expect=t.raw("expect"),
        min_decay=t.number("min_decay", required=False),
        min_damping=t.number("min_damping", required=False, nonnegative=True),
        max_frequency=t.number("max_frequency", required=False, positive=True),
        values=values,
        tolerance=t.number("tolerance", required=False, positive=True),
        where=t.string("where", default=""),
    )
    if parts[0] == "scenarios":  # the figures' types are known: the flags, and numbers
        criterion_fits_figure(ck, figure in SCENARIO_FLAGS, t)
    t.finish()
    return ck


def criterion_fits_figure(ck: CheckSpec, flag: bool, t: Table, poles: bool = False) -> None:
    """A check's criterion must suit its quantity: a pole region or listed poles for a list of
    poles, ``expect = true/false`` for a flag, bounds or a number for a number."""
    region = any(getattr(ck, k) is not None for k in ("min_decay", "min_damping", "max_frequency"))
    if (region or ck.values is not None) and not poles:
        what = "a flag" if flag else "a number"
        raise t.error("quantity", f"'{ck.quantity}' is {what}, not a list of poles", "max, min or expect for it")
    if poles and (ck.max is not None or ck.min is not None or ck.expect is not None):
        raise t.error(
            "quantity", f"'{ck.quantity}' is a list of poles", "a pole region (min_decay, min_damping, max_frequency) or values"
        )
    if flag and (ck.max is not None or ck.min is not None):
        raise t.error("max" if ck.max is not None else "min", f"is a bound on a flag ('{ck.quantity}')", "expect = true or false")
    if not flag and not poles and isinstance(ck.expect, bool):
        raise t.error("expect", f"is {str(ck.expect).lower()} for a number ('{ck.quantity}')", "max, min, or expect = a number")


def no_duplicate_names(checks: tuple[CheckSpec, ...], file: str) -> None:
    names = [c.name for c in checks]
    for i, nm in enumerate(names):
        if nm in names[:i]:
            raise DesignFileError(f"'{nm}' is used twice", file=file, key=f"check[{i}].name", expected="unique check names")


def read_meta(t: Table, kinds: tuple[str, ...]) -> Meta:
    """``[design]``: name, title, the ``kind`` (one of ``kinds``), source and units."""
    name = read_name(t)
    meta = Meta(
        name=name,
        title=t.string("title"),
        kind=t.string("kind", choices=kinds),
        source=t.string("source", default=""),
        units=t.string("units", default=""),
    )
    t.finish()
    return meta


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


def _paper(t: Table) -> PaperValue:
    key = t.string("key")
    raw = t.raw("value", required=True)
    if isinstance(raw, list) and raw and isinstance(raw[0], list):
        value = t.matrix("value")
    elif isinstance(raw, list):
        value = t.vector("value")
    else:
        value = readonly(np.array([t.number("value")]))
    pv = PaperValue(key=key, value=value, where=t.string("where"), note=t.string("note", default=""))
    t.finish()
    return pv
