"""A C² cubic spline through waypoints taught with a pendant (scipy's ``CubicSpline``).

The spline r(u) is interpolated over the chord length u of the waypoints (not-a-knot ends; a
closed spline is periodic through the first point again). Its arc length s(u) = ∫|r'(u)|du is
computed with 8-point Gauss–Legendre on eight sub-intervals of every knot interval (the speed
|r'| is a smooth square root of a quartic there); u(s) is inverted by Newton's method on that
quadrature to |s(u) − s| ≤ 1e-12·length. The stated tolerance on s is :data:`ARC_TOL` (tested
against a four-times finer quadrature in tests/test_paths.py).

The derivatives by s follow by the chain rule with u_s = 1/|r_u|:
r_s = r_u u_s, r_ss = r_uu u_s² + r_u u_ss, r_sss = r_uuu u_s³ + 3 r_uu u_s u_ss + r_u u_sss,
u_ss = −(r_u·r_uu)/g², u_sss = (4(r_u·r_uu)²/g³ − (|r_uu|² + r_u·r_uuu)/g²)·u_s, g = |r_u|².
r_uuu is constant on each knot interval, so d³r/ds³ — and d²J_s/ds², which only the full law's
A_p of (17) reads — steps at the knots; J_s and dJ_s/ds are continuous.
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass
from pathlib import Path as FilePath

import numpy as np

from workbench.paths import Path, register
from workbench.paths.polyline import distinct, waypoints

__all__ = ["Spline", "parse_spline", "ARC_TOL", "read_points_file"]

#: Arc-length accuracy (relative to the path's length) of the quadrature.
ARC_TOL = 1e-10
_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)
_SUB = 8
#: Units a points file's header may give: the factor to metres.
FILE_UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "in": 0.0254}
MAX_POINTS = 100_000


@dataclass(frozen=True, eq=False)
class Spline(Path):
    kind = "spline"
    points: np.ndarray = None
    source: str = "inline"
    spline: object = None
    u_grid: np.ndarray = None  # sub-interval ends in u
    s_grid: np.ndarray = None  # arc length there

    def _speed(self, u):
        return np.linalg.norm(self.spline(u, 1), axis=-1)

    def _arc(self, u: np.ndarray) -> np.ndarray:
        """s(u): the table's value at the sub-interval start plus Gauss–Legendre over the rest."""
        j = np.clip(np.searchsorted(self.u_grid, u, side="right") - 1, 0, self.u_grid.size - 2)
        a = self.u_grid[j]
        half = 0.5 * (u - a)
        nodes = a[:, None] + half[:, None] * (_GL_X + 1)
        return self.s_grid[j] + half * (self._speed(nodes) @ _GL_W)

    def parameter(self, s: np.ndarray) -> np.ndarray:
        """u(s) by Newton on the quadrature, from the table's linear interpolation."""
        u = np.interp(s, self.s_grid, self.u_grid)
        for _ in range(8):
            err = self._arc(u) - s
            u = u - err / self._speed(u)
            if np.max(np.abs(err), initial=0.0) <= 1e-12 * self.length:
                break
        return np.clip(u, self.u_grid[0], self.u_grid[-1])

    def _point(self, s):
        u = self.parameter(s)
        r = self.spline(u)
        ru, ruu, ruuu = (self.spline(u, k) for k in (1, 2, 3))
        g = np.sum(ru * ru, axis=1)
        us = 1 / np.sqrt(g)
        d = np.sum(ru * ruu, axis=1)
        uss = -d / g**2
        usss = (4 * d**2 / g**3 - (np.sum(ruu * ruu, axis=1) + np.sum(ru * ruuu, axis=1)) / g**2) * us
        c = lambda x: x[:, None]  # noqa: E731
        r1 = ru * c(us)
        r2 = ruu * c(us**2) + ru * c(uss)
        r3 = ruuu * c(us**3) + 3 * ruu * c(us * uss) + ru * c(usss)
        return r, r1, r2, r3

    def summary(self) -> str:
        shut = "closed " if self.closed else ""
        src = "" if self.source == "inline" else f" of {self.source}"
        return f"{shut}C² cubic spline through the {len(self.points)} waypoints{src} ({self.length:.4g} m)"

    def describe(self) -> dict:
        return {"points": np.asarray(self.points), "closed": self.closed, "points_from": self.source}


def spline_through(P: np.ndarray, closed: bool, source: str = "inline") -> Spline:
    """The C² spline through the waypoints ``P`` (m) and its arc-length table."""
    from scipy.interpolate import CubicSpline

    pts = np.vstack([P, P[:1]]) if closed else P
    u = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))]
    sp = CubicSpline(u, pts, bc_type="periodic" if closed else "not-a-knot")
    ug = np.unique(np.concatenate([np.linspace(u[i], u[i + 1], _SUB + 1) for i in range(u.size - 1)]))
    a, b = ug[:-1], ug[1:]
    half = 0.5 * (b - a)
    nodes = a[:, None] + half[:, None] * (_GL_X + 1)
    pieces = half * (np.linalg.norm(sp(nodes, 1), axis=-1) @ _GL_W)
    sg = np.r_[0.0, np.cumsum(pieces)]
    return Spline(length=float(sg[-1]), closed=closed, points=P, source=source, spline=sp, u_grid=ug, s_grid=sg)


_HEAD = re.compile(r"^\s*([xyz])\s*(?:\[\s*([^\]]*?)\s*\]|\(\s*([^)]*?)\s*\)|_([A-Za-z]+))?\s*$")


def read_points_file(t, name: str) -> tuple[np.ndarray, str]:
    """``points_file``: a CSV relative to the design file, header ``x [mm],y [mm],z [mm]`` (or
    ``x (m)``, ``x_cm``; units m, cm, mm, in; no unit: m), one waypoint a row."""
    rel = t.string(name)
    here = FilePath(t.file).parent if t.file and not t.file.startswith("<") else FilePath.cwd()
    f = (here / rel).resolve()
    if not f.is_file():
        raise t.error(name, f"'{rel}' does not exist (looked for {f})", "a CSV file of waypoints, relative to the design file")
    if f.stat().st_size > 64 * MAX_POINTS:
        raise t.error(name, f"'{rel}' is {f.stat().st_size / 1e6:.1f} MB", f"at most {MAX_POINTS:,} waypoints")
    try:
        text = f.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise t.error(name, f"'{rel}' cannot be read as text ({type(exc).__name__})", "a UTF-8 CSV file") from None
    rows = [r for r in csv.reader(text.splitlines()) if any(c.strip() for c in r)]
    if not rows:
        raise t.error(name, f"'{rel}' is empty", "a header x,y,z (with units) and one waypoint a row")
    scale = []
    for j, (cell, axis) in enumerate(zip(rows[0], "xyz", strict=False)):
        m = _HEAD.match(cell)
        if not m or m.group(1) != axis:
            raise t.error(
                name, f"'{rel}' column {j + 1} is headed '{cell.strip()}'", f"'{axis}' with its unit, e.g. '{axis} [mm]'"
            )
        unit = next((g for g in m.groups()[1:] if g), "m")
        if unit not in FILE_UNITS:
            raise t.error(name, f"'{rel}' gives the unit '{unit}' for {axis}", "one of " + ", ".join(FILE_UNITS))
        scale.append(FILE_UNITS[unit])
    if len(rows[0]) != 3 or len(scale) != 3:
        raise t.error(name, f"'{rel}' has {len(rows[0])} columns", "three: x, y, z")
    pts = []
    for i, row in enumerate(rows[1:], start=2):
        if len(row) != 3:
            raise t.error(name, f"'{rel}' line {i} has {len(row)} fields", "x, y, z (a truncated file?)")
        try:
            vals = [float(c) for c in row]
        except ValueError:
            raise t.error(name, f"'{rel}' line {i} is not numeric: {','.join(row)[:40]}", "three numbers") from None
        if not all(np.isfinite(vals)) or max(abs(v) for v in vals) > 1e6:
            raise t.error(name, f"'{rel}' line {i} holds {','.join(row)[:40]}", "finite coordinates")
        pts.append([v * k for v, k in zip(vals, scale, strict=True)])
    return np.array(pts).reshape(-1, 3), rel


@register("spline")
def parse_spline(t) -> Spline:
    """``points = [[x, y, z], …]`` (≥ 4, m) or ``points_file = "taught.csv"``; ``closed``."""
    closed = t.boolean("closed", default=False)
    if t.has("points") and t.has("points_file"):
        raise t.error("points_file", "is given beside points", "the waypoints inline (points) or from a file, not both")
    if t.has("points_file"):
        P, src = read_points_file(t, "points_file")
        key = "points_file"
        if len(P) < 4:
            raise t.error(key, f"'{src}' holds {len(P)} waypoint{'s' * (len(P) != 1)}", "at least 4 for a spline")
        gap = np.linalg.norm(np.diff(P, axis=0), axis=1)
        same = np.flatnonzero(gap < 1e-6)
        if same.size:
            raise t.error(
                key,
                f"'{src}' repeats the waypoint of line {same[0] + 2} on line {same[0] + 3}",
                "consecutive waypoints at least 1 µm apart",
            )
    else:
        P, src = waypoints(t, least=4), "inline"
    distinct(t, "points", P, closed)
    return spline_through(P, closed, src)
