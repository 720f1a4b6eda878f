"""Identification files (``ID.toml``): what a recorded CSV holds and what ``workbench identify`` estimates.

::

    [identify]
    design = "../designs/feliu-two-mass.toml"   # the design it completes (relative to this file)
    stiffness = "scale"        # "scale": EI·(the design's beam shape), "free": every entry of Q
    validation = 0.3           # 3 of 10 blocks of the record, spread over it, are held out
    segment = 2.0              # s, the longest segment of the prediction-error fit
    resample = false           # true: a non-uniform time column is interpolated onto its median step

    [columns]                  # the CSV's column names (the header's, without a "[unit]")
    time = "t"
    current = "current"        # the current the amplifier delivered, held over each sample ...
    # torque = "tau"           # ... or the motor torque K·i instead (the design's torque unit)
    motor = "motor"            # θ_m, the encoder
    masses = ["theta_1_measured", "theta_2_measured"]   # Θ (optional)
    strain = "moment_measured" # a root strain gauge (optional) ...
    strain_gain = 1.0          # ... × this = the root moment C_t of (3), the design's torque unit

    [units]                    # when the header gives none: time "s"|"ms", angle "rad"|"mrad"|"deg", current "A"|"mA"
    angle = "rad"

    [known]                    # held, not estimated (default: the torque constant, from the design)
    torque_constant = 2.184
    # inertia = 0.0055, viscous = 0.012, coulomb = 0.29, masses = [0.12, 0.12], stiffness_scale = 1.0

    [bounds]                   # optional, [low, high] in the design's units
    inertia = [0.001, 0.02]

The same structure comes from a CSV that ``verify`` wrote (:func:`from_verify_csv`), with
``--masses N``.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from workbench.errors import DesignFileError
from workbench.spec.reader import Table

__all__ = ["Columns", "IdentifySpec", "load_identification", "from_verify_csv", "KNOWN", "BOUNDED"]

#: What ``[known]`` may hold.
KNOWN = ("torque_constant", "inertia", "viscous", "coulomb", "masses", "stiffness_scale")
#: What ``[bounds]`` may bound.
BOUNDED = ("inertia", "viscous", "coulomb", "stiffness_scale")


@dataclass(frozen=True)
class Columns:
    """The CSV's columns and the units of those whose header gives none."""

    time: str = "t"
    current: str = "current"
    torque: str | None = None  # instead of the current: the motor torque K·i, the design's torque unit
    motor: str = "motor"
    masses: tuple[str, ...] = ()
    strain: str | None = None
    strain_gain: float = 1.0
    time_unit: str | None = None
    angle_unit: str | None = None
    current_unit: str | None = None


@dataclass(frozen=True)
class IdentifySpec:
    """An identification file, validated (module docstring). ``design`` is a path as given,
    resolved against the file's folder."""

    file: str
    design: str
    columns: Columns
    stiffness: str = "scale"
    validation: float = 0.3
    segment: float = 2.0
    resample: bool = False
    stuck_tolerance: float = 0.0
    known: dict = field(default_factory=dict)
    bounds: dict = field(default_factory=dict)


def load_identification(path: str | Path, *, resample: bool | None = None) -> IdentifySpec:
    """Read ``ID.toml``; one :class:`DesignFileError` (file, key, what, expected) for anything wrong."""
    from workbench.spec.files import IDENTIFY_BYTES, read_text_checked

    file = str(path)
    text = read_text_checked(path, IDENTIFY_BYTES, DesignFileError)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DesignFileError(f"not valid TOML: {exc}", file=file) from None
    except RecursionError:
        raise DesignFileError("is nested too deeply to be an identification file", file=file,
                              expected="tables and arrays a few levels deep") from None  # fmt: skip
    root = Table(data, "", file)
    root.finish(also_allowed=("identify", "columns", "units", "known", "bounds"))
    ident = root.table("identify")
    design = ident.string("design")
    base = Path(path).parent
    design_path = str(base / design) if not Path(design).is_absolute() else design
    out = dict(
        stiffness=ident.string("stiffness", default="scale", choices=("scale", "free")),
        validation=ident.number("validation", default=0.3, nonnegative=True, maximum=0.8),
        segment=ident.number("segment", default=2.0, positive=True),
        resample=ident.boolean("resample", default=False) if resample is None else resample,
        stuck_tolerance=ident.number("stuck_tolerance", default=0.0, nonnegative=True),
    )
    ident.finish()
    c = root.table("columns")
    masses = c.raw("masses")
    if masses is not None and (not isinstance(masses, list) or not all(isinstance(m, str) for m in masses)):
        raise c.error("masses", "is not a list of column names", '["theta_1", "theta_2"]')
    u = root.table("units", required=False) or Table({}, "units", file)
    torque = c.string("torque", required=False)
    if torque is not None and c.has("current"):
        raise c.error("torque", "is given together with current", "one input column: current (A) or torque (K·i)")
    cols = Columns(
        time=c.string("time", default="t"),
        current=c.string("current", default="current"),
        torque=torque,
        motor=c.string("motor", default="motor"),
        masses=tuple(masses or ()),
        strain=c.string("strain", required=False),
        strain_gain=c.number("strain_gain", default=1.0),
        time_unit=u.string("time", required=False, choices=("s", "ms")),
        angle_unit=u.string("angle", required=False, choices=("rad", "mrad", "deg")),
        current_unit=u.string("current", required=False, choices=("A", "mA")),
    )
    c.finish()
    u.finish()
    if not cols.masses and not cols.strain:
        raise c.error("masses", "no column of the beam is named", "masses = [...] (Θ) and/or strain = '...' (a root gauge)")
    used = [cols.time, cols.torque or cols.current, cols.motor, *cols.masses, *([cols.strain] if cols.strain else [])]
    twice = next((x for i, x in enumerate(used) if x in used[:i]), None)
    if twice is not None:
        raise c.error(
            "masses" if twice in cols.masses else "motor", f"names column '{twice}' twice", "each signal its own column"
        )
    known = {}
    kt = root.table("known", required=False)
    if kt is not None:
        for k in KNOWN:
            if k == "masses":
                v = kt.vector("masses", positive=True, required=False)
            else:
                v = kt.number(k, required=False, positive=k != "coulomb", nonnegative=True)
            if v is not None:
                known[k] = v
        kt.finish()
    bounds = {}
    bt = root.table("bounds", required=False)
    if bt is not None:
        for k in BOUNDED:
            v = bt.vector(k, length=2, nonnegative=True, required=False)
            if v is not None:
                if not v[0] < v[1]:
                    raise bt.error(k, f"[{v[0]:g}, {v[1]:g}] is empty", "[low, high] with low < high")
                bounds[k] = (float(v[0]), float(v[1]))
        bt.finish()
    return IdentifySpec(file=file, design=design_path, columns=cols, known=known, bounds=bounds, **out)


def from_verify_csv(tab, *, masses: int | None, design: str | None, resample: bool = False) -> IdentifySpec:
    """The identification a CSV that ``verify`` wrote describes itself: its header's columns, the design
    its first comment line names (or ``design``), the first ``masses`` measured mass angles."""
    from workbench.errors import DataError

    path = design or tab.meta.get("design")
    if not path:
        raise DataError(
            "names no design (no '# design: …' line) and no --spec was given", file=tab.file,
            expected="--spec ID.toml, or --design FILE for a CSV that verify wrote",
        )  # fmt: skip
    if not Path(path).exists() and (Path(tab.file).parent / ".." / ".." / path).exists():
        path = str(Path(tab.file).parent / ".." / ".." / path)  # reports/<name>/x.csv beside designs/
    import re

    measured = re.compile(r"^theta_([1-9][0-9]{0,2})_measured$")  # theta_<j>_measured, j = 1, 2, …
    have = sorted((c for c in tab.columns if measured.match(c)), key=lambda c: int(measured.match(c)[1]))
    odd = [c for c in tab.columns if c.startswith("theta_") and c.endswith("_measured") and not measured.match(c)]
    if odd:
        raise DataError(
            f"column '{odd[0]}' is not theta_<j>_measured", file=tab.file, expected="theta_1_measured, theta_2_measured, …"
        )
    if [int(measured.match(c)[1]) for c in have] != list(range(1, len(have) + 1)):
        raise DataError(
            f"the measured mass angles are {', '.join(have)}",
            file=tab.file,
            expected="theta_1_measured … theta_n_measured, none missing",
        )
    n = len(have) if masses is None else masses
    if n > len(have):
        raise DataError(
            f"has {len(have)} measured mass angles, --masses asks for {n}", file=tab.file, expected=f"--masses ≤ {len(have)}"
        )
    if n < 1:
        raise DataError(
            "has no measured mass angle (theta_j_measured)", file=tab.file, expected="--spec ID.toml naming the columns"
        )
    return IdentifySpec(
        file=tab.file, design=path, columns=Columns(masses=tuple(have[:n])), resample=resample,
    )  # fmt: skip
