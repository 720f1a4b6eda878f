"""A recorded experiment, read and checked: the CSV and what its columns are.

A CSV that ``workbench verify`` wrote for an identification experiment names its columns and
their units in its header (``current [A]``) and its design in a first comment line
(``# design: designs/feliu-two-mass.toml``); any other CSV is described by an identification file
(:mod:`workbench.spec.identification`). Bad data is one :class:`~workbench.errors.DataError`
naming the file, the column and the row.
"""

from __future__ import annotations

import csv
import dataclasses
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from workbench.errors import DataError

__all__ = ["CsvTable", "Record", "read_table", "record"]

#: Unit factors to the workbench's (s, rad, A).
UNITS = {
    "time": {"s": 1.0, "ms": 1e-3},
    "angle": {"rad": 1.0, "mrad": 1e-3, "deg": np.pi / 180},
    "current": {"A": 1.0, "mA": 1e-3},
}
_HEADER = re.compile(r"^\s*(?P<name>[^\[\]]*?)\s*(\[(?P<unit>[^\]]*)\])?\s*$")


@dataclass(frozen=True, eq=False)
class CsvTable:
    """The CSV as read: ``columns`` by name (without a unit; NaN where a cell is not a number), their
    ``units`` (or ""), the comment lines' ``meta`` (``key: value``), and ``bad``: per column, its first
    cell that is not a number (row, text) — an error only when the column is used."""

    file: str
    columns: dict
    units: dict
    meta: dict
    rows: int
    bad: dict = dataclasses.field(default_factory=dict)


def read_table(path: str | Path) -> CsvTable:
    """Every column of a CSV as floats; one :class:`DataError` for a non-numeric or empty cell."""
    file = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DataError("no such file", file=file) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(f"cannot be read: {exc}", file=file) from None
    lines = text.splitlines()
    meta = {}
    while lines and lines[0].startswith("#"):
        k, _, v = lines.pop(0)[1:].partition(":")
        meta[k.strip()] = v.strip()
    rows = list(csv.reader(lines))
    if not rows or not any(rows[0]):
        raise DataError("has no header row", file=file, expected="a CSV whose first row names its columns")
    names, units = [], {}
    for h in rows[0]:
        m = _HEADER.match(h)
        names.append(m["name"])
        units[m["name"]] = (m["unit"] or "").strip()
    body = [r for r in rows[1:] if r]
    cols = {nm: np.empty(len(body)) for nm in names}
    bad: dict = {}
    for i, r in enumerate(body):
        if len(r) != len(names):
            raise DataError(f"row {i + 2} has {len(r)} fields", file=file, expected=f"{len(names)}, as the header")
        for nm, cell in zip(names, r, strict=True):
            try:
                cols[nm][i] = float(cell)
            except ValueError:
                cols[nm][i] = np.nan
                bad.setdefault(nm, (i + 2, cell))
    return CsvTable(file=file, columns=cols, units=units, meta=meta, rows=len(body), bad=bad)


@dataclass(frozen=True, eq=False)
class Record:
    """A uniformly sampled record in s, rad, A: ``outputs`` (N, p) for the model outputs ``kinds``
    (``motor``, ``mass_j``, ``moment``), ``current`` the held current, ``modes`` the friction mode
    of each step read from the encoder (:func:`~workbench.identification.fit.friction_modes`)."""

    file: str
    t: np.ndarray
    period: float
    current: np.ndarray
    motor: np.ndarray
    outputs: np.ndarray
    kinds: tuple[str, ...]
    columns: tuple[str, ...]
    modes: tuple
    resampled: bool


def _column(tab: CsvTable, name: str, what: str) -> np.ndarray:
    if name not in tab.columns:
        import difflib

        near = difflib.get_close_matches(name, list(tab.columns), n=1)
        raise DataError(
            f"has no column '{name}' ({what})",
            file=tab.file,
            expected=f"did you mean '{near[0]}'?" if near else f"one of: {', '.join(tab.columns)}",
        )
    if name in tab.bad:
        row, cell = tab.bad[name]
        what = "is empty (a diverged run? a gap?)" if not cell.strip() else f"'{cell}' is not a number"
        raise DataError(f"row {row}: {what}", file=tab.file, key=f"column '{name}'")
    v = tab.columns[name]
    bad = np.flatnonzero(~np.isfinite(v))
    if bad.size:
        raise DataError(f"row {bad[0] + 2}: is not finite (NaN or inf)", file=tab.file, key=f"column '{name}'")
    return v


def _factor(tab: CsvTable, name: str, quantity: str, given: str | None) -> float:
    unit = given or tab.units.get(name) or next(iter(UNITS[quantity]))
    if quantity == "current" and unit not in UNITS["current"]:
        raise DataError(f"unit '{unit}' is not a current", file=tab.file, key=f"column '{name}'", expected="A or mA")
    table = UNITS[quantity]
    if unit not in table:
        raise DataError(f"unit '{unit}' is not known", file=tab.file, key=f"column '{name}'", expected=" or ".join(table))
    return table[unit]


def record(tab: CsvTable, cols, *, resample: bool = False, stuck_tolerance: float = 0.0, torque_constant: float = 1.0) -> Record:
    """The record ``cols`` (:class:`~workbench.spec.identification.Columns`) names, in s, rad and A (a
    torque column is divided by ``torque_constant``).

    Raises :class:`DataError` for a missing or non-finite column, time that does not increase or is
    not uniform (unless ``resample``: then linear interpolation onto the median step).
    """
    from workbench.identification.fit import friction_modes

    t = _column(tab, cols.time, "time") * _factor(tab, cols.time, "time", cols.time_unit)
    if t.size < 2:
        raise DataError(f"has {t.size} rows", file=tab.file, expected="a record of many samples")
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.flatnonzero(dt <= 0)[0])
        raise DataError(
            f"row {i + 3}: time {t[i + 1]:g} s does not increase (after {t[i]:g} s)", file=tab.file, key=f"column '{cols.time}'"
        )
    h = float(np.median(dt))
    irregular = np.abs(dt - h) > 1e-6 * h + 1e-9
    source = cols.torque or cols.current
    names = [source, cols.motor, *cols.masses, *([cols.strain] if cols.strain else [])]
    kinds = ("motor", *(f"mass_{j + 1}" for j in range(len(cols.masses))), *(("moment",) if cols.strain else ()))
    raw = {nm: _column(tab, nm, "data") for nm in names}
    if np.any(irregular):
        if not resample:
            i = int(np.flatnonzero(irregular)[0])
            raise DataError(
                f"row {i + 3}: the step is {dt[i]:g} s where the median is {h:g} s: the time is not uniform",
                file=tab.file, key=f"column '{cols.time}'", expected="uniform sampling, or --resample (linear interpolation)",
            )  # fmt: skip
        grid = t[0] + h * np.arange(int(np.floor((t[-1] - t[0]) / h + 1e-9)) + 1)
        raw = {nm: np.interp(grid, t, v) for nm, v in raw.items()}
        t = grid
    ang = lambda nm: raw[nm] * _factor(tab, nm, "angle", cols.angle_unit)  # noqa: E731
    if cols.torque:
        current = raw[cols.torque] / torque_constant
    else:
        current = raw[cols.current] * _factor(tab, cols.current, "current", cols.current_unit)
    motor = ang(cols.motor)
    outs = [motor, *(ang(nm) for nm in cols.masses)]
    if cols.strain:
        outs.append(raw[cols.strain] * cols.strain_gain)
    return Record(
        file=tab.file, t=t, period=h, current=current, motor=motor, outputs=np.column_stack(outs), kinds=kinds,
        columns=tuple(names[1:]), modes=friction_modes(motor, stuck_tolerance), resampled=bool(np.any(irregular)),
    )  # fmt: skip
