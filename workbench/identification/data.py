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
#: A header cell: ``name`` or ``name [unit]`` (the one grammar of a record's header).
_HEADER = re.compile(r"^\s*(?P<name>[A-Za-z_][A-Za-z0-9_.\-]*)\s*(\[\s*(?P<unit>[^\[\]]*?)\s*\])?\s*$")
#: The rows a record may have: a million (an hour at 3.6 ms per sample, five minutes at 300 µs).
MAX_RECORD_ROWS = 1_000_000
#: A recorded angle beyond this (rad) is not an angle of an arm; one whose largest value is below
#: MIN_SIGNAL carries no signal (below any encoder's count): both are a record in the wrong units.
MAX_ANGLE = 1e4
MIN_SIGNAL = 1e-12
#: Comment lines before the header.
MAX_COMMENT_LINES = 1000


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


def _count_lines(path, file: str) -> int:
    """Lines of the file (its last one unterminated: refused), read in 8 MiB blocks: no more than the
    bound's worth is counted, a NUL byte is refused where it is."""
    lines, at, last = 0, 0, b"\n"
    with open(path, "rb") as fh:
        while block := fh.read(8 << 20):
            nul = block.find(b"\0")
            if nul >= 0:
                raise DataError(f"holds a NUL byte (byte {at + nul:,}): not a text record", file=file)
            lines += block.count(b"\n")
            at += len(block)
            last = block[-1:]
            if lines > MAX_RECORD_ROWS + MAX_COMMENT_LINES + 1:
                raise DataError(
                    f"has more than {MAX_RECORD_ROWS:,} rows", file=file,
                    expected=f"a record of at most {MAX_RECORD_ROWS:,} rows (decimate or split it)",
                )  # fmt: skip
    if at and last != b"\n":
        raise DataError("ends inside a row (no line end after the last): cut short?", file=file, expected="a whole CSV")
    return lines


def read_table(path: str | Path) -> CsvTable:
    """Every column of a CSV as floats, streamed into arrays (the memory is the arrays': 8 bytes a cell).

    One :class:`DataError` (file, row or column, what is wrong) for: not a regular file or above
    :data:`~workbench.spec.files.RECORD_BYTES`; more than :data:`MAX_RECORD_ROWS` rows (refused
    before any is parsed); a NUL byte; a last row without its line end; a header cell that is not
    ``name [unit]``; a name given twice; a quoted cell that spans lines; a row of another width.
    A UTF-8 byte-order mark is accepted. A cell that is not a number is an error only where the
    column is used (``bad``)."""

    from workbench.spec.files import RECORD_BYTES, file_problem_before_reading

    file = str(path)
    problem = file_problem_before_reading(path, RECORD_BYTES)
    if problem is not None:
        raise DataError(problem, file=file)
    lines = _count_lines(path, file)
    meta: dict = {}
    try:
        with open(path, encoding="utf-8-sig", newline="") as fh:
            row_no = 0
            header_line = ""
            while True:
                line = fh.readline()
                row_no += 1
                if not line.startswith("#"):
                    header_line = line
                    break
                if row_no > MAX_COMMENT_LINES:
                    raise DataError(f"has more than {MAX_COMMENT_LINES} comment lines", file=file)
                k, _, v = line[1:].partition(":")
                meta[k.strip()] = v.strip()
            head = next(csv.reader([header_line]), [])
            if not any(c.strip() for c in head):
                raise DataError("has no header row", file=file, expected="a CSV whose first row names its columns")
            names, units = [], {}
            for c, cell in enumerate(head, start=1):
                m = _HEADER.match(cell)
                if m is None:
                    raise DataError(
                        f"column {c}: '{cell[:40]}' is not a column name", file=file,
                        expected="name or name [unit]: letters, digits, '_', '.', '-'",
                    )  # fmt: skip
                if m["name"] in units:
                    raise DataError(
                        f"column {c}: '{m['name']}' is named twice (also column {names.index(m['name']) + 1})", file=file,
                        expected="each column named once",
                    )  # fmt: skip
                names.append(m["name"])
                units[m["name"]] = m["unit"] or ""
            width = len(names)
            data = np.empty((max(lines - row_no, 0), width))
            bad: dict = {}
            n = 0
            for r in csv.reader(fh):
                row_no += 1
                if not r:
                    continue
                if len(r) != width:
                    raise DataError(f"row {row_no} has {len(r)} fields", file=file, expected=f"{width}, as the header")
                if n >= data.shape[0]:  # a quoted cell spanning lines makes fewer rows than lines, never more
                    raise DataError(f"row {row_no}: more rows than lines", file=file)
                out = data[n]
                for j, cell in enumerate(r):
                    if "\n" in cell or "\r" in cell:
                        raise DataError(f"row {row_no}, column '{names[j]}': a quoted cell spans lines", file=file,
                                        expected="one number per cell")  # fmt: skip
                    try:
                        out[j] = float(cell)
                    except ValueError:
                        out[j] = np.nan
                        if names[j] not in bad:
                            bad[names[j]] = (row_no, cell[:40])
                n += 1
    except UnicodeDecodeError as exc:
        raise DataError(f"is not UTF-8 text (byte {exc.start} of a block)", file=file) from None
    except csv.Error as exc:
        raise DataError(f"is not a CSV: {exc}", file=file) from None
    except OSError as exc:
        raise DataError(f"cannot be read: {exc.strerror or exc}", file=file) from None
    cols = {nm: np.ascontiguousarray(data[:n, j]) for j, nm in enumerate(names)}
    return CsvTable(file=file, columns=cols, units=units, meta=meta, rows=n, bad=bad)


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
    for nm, v in zip((cols.motor, *cols.masses), outs, strict=True):  # an angle in rad: neither astronomic nor nil
        big = float(np.max(np.abs(v)))
        if big > MAX_ANGLE or 0 < big < MIN_SIGNAL or (big == 0 and nm != cols.motor):
            what = f"reaches {big:.3g} rad" if big > MAX_ANGLE else f"never exceeds {big:.3g} rad"
            raise DataError(
                f"{what}: not an angle of an arm in motion (wrong units?)", file=tab.file, key=f"column '{nm}'",
                expected=f"angles between {MIN_SIGNAL:g} and {MAX_ANGLE:g} rad, in the unit the header or [units] states",
            )  # fmt: skip
    if cols.strain:
        outs.append(raw[cols.strain] * cols.strain_gain)
    return Record(
        file=tab.file, t=t, period=h, current=current, motor=motor, outputs=np.column_stack(outs), kinds=kinds,
        columns=tuple(names[1:]), modes=friction_modes(motor, stuck_tolerance), resampled=bool(np.any(irregular)),
    )  # fmt: skip
