"""Straight legs through waypoints, each corner replaced by a circular arc of radius ``blend``.

Why circular arcs (not clothoids or quintics): the law (19) with (38)/(47) reads δr_s and δṙ_s,
which need r_d continuous to its first derivative and J_s continuous — an arc tangent to both
legs gives both. The curvature steps from 0 to 1/blend where an arc begins, so r̈_d = κṡ² steps
by ṡ²/blend there: the arm meets it as a step of the force it needs, which the reference model
(21) and the adaptation take up as they take up any disturbance (the shipped elbow-arm design
measures what it costs: its checks). A curvature-continuous blend would smooth that step but
has no closed-form arc length; the arc keeps the path's arc length exact.

An arc at corner P_i between unit directions a (in) and b (out), turning by θ = ∠(a, b), starts
d = blend·tan(θ/2) before the corner and ends d after it; d must not exceed half the shorter
adjoining leg (else two blends would overlap). A closed polyline adds the leg back to the first
point, blends every corner, and starts at the middle of its first leg.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.paths import Path, register

__all__ = ["Polyline", "parse_polyline", "waypoints"]


@dataclass(frozen=True, eq=False)
class Polyline(Path):
    kind = "polyline"
    points: np.ndarray = None
    blend: float = 0.0
    #: pieces: (s0, length, kind 0 line / 1 arc, p (start point or arc centre), a (direction or −n), b (— or a), R)
    pieces: tuple = ()

    def _point(self, s):
        s0 = np.array([p[0] for p in self.pieces])
        idx = np.clip(np.searchsorted(s0, s, side="right") - 1, 0, len(self.pieces) - 1)
        r, r1, r2, r3 = (np.zeros((s.size, 3)) for _ in range(4))
        for k, (start, _, arc, p, a, b, R) in enumerate(self.pieces):
            m = idx == k
            if not m.any():
                continue
            u = (s[m] - start)[:, None]
            if not arc:
                r[m], r1[m] = p + u * a, a
                continue
            c, sn = np.cos(u / R), np.sin(u / R)
            # r = C + R(−n cos(u/R) + a sin(u/R)), with n the inward normal at the arc's start
            r[m] = p + R * (a * sn - b * c)
            r1[m] = a * c + b * sn
            r2[m] = (b * c - a * sn) / R
            r3[m] = -(a * c + b * sn) / R**2
        return r, r1, r2, r3

    def summary(self) -> str:
        shut = "closed " if self.closed else ""
        return f"{shut}polyline through {len(self.points)} points, corners blended by {self.blend:g} m arcs ({self.length:.4g} m)"

    def describe(self) -> dict:
        return {"points": np.asarray(self.points), "blend": self.blend, "closed": self.closed}


def waypoints(t, name: str = "points", least: int = 2) -> np.ndarray:
    """``points = [[x, y, z], …]`` (m): at least ``least`` of them, no two consecutive the same."""
    v = t.raw(name, required=True)
    if not isinstance(v, list) or not all(isinstance(row, list) for row in v):
        raise t.error(name, "is not a list of points", "[[x, y, z], …] in m")
    if len(v) < least:
        raise t.error(name, f"has {len(v)} point{'s' * (len(v) != 1)}", f"at least {least} points [x, y, z]")
    P = t.matrix(name)
    if P.shape[1] != 3:
        raise t.error(name, f"has points of {P.shape[1]} coordinates", "[x, y, z] each (m)")
    return distinct(t, name, P)


def distinct(t, name: str, P: np.ndarray, closed: bool = False) -> np.ndarray:
    """``P`` with no two consecutive waypoints within 1 µm (nor the last and the first of a closed path)."""
    gap = np.linalg.norm(np.diff(P, axis=0), axis=1)
    same = np.flatnonzero(gap < 1e-6)
    if same.size:
        i = int(same[0])
        raise t.error(f"{name}[{i + 1}]", f"repeats {name}[{i}] = {_m(P[i])}", "consecutive waypoints at least 1 µm apart")
    if closed and np.linalg.norm(P[-1] - P[0]) < 1e-6:
        raise t.error(
            f"{name}[{len(P) - 1}]", "repeats the first point", "a closed path lists each point once (closed = true joins them)"
        )
    return P


def _m(p) -> str:
    return "(" + ", ".join(f"{x:.4g}" for x in p) + ") m"


@register("polyline")
def parse_polyline(t) -> Polyline:
    """``points`` (≥ 2; ≥ 3 closed), ``blend`` (m, the corners' arc radius), ``closed``."""
    closed = t.boolean("closed", default=False)
    P = waypoints(t, least=3 if closed else 2)
    distinct(t, "points", P, closed)
    blend = t.number("blend", default=0.0, nonnegative=True)
    return polyline(P, blend, closed, t.error)


def polyline(P: np.ndarray, blend: float, closed: bool, error) -> Polyline:
    """The blended polyline through ``P``; ``error(key, message, expected)`` makes the exception a bad
    corner raises (the file's table, or a sweep's option)."""
    if closed:
        M = 0.5 * (P[0] + P[1])
        route = np.vstack([M, P[1:], P[0], M])
        names = [*range(1, len(P)), 0]
    else:
        route = P
        names = list(range(1, len(P) - 1))
    legs = np.diff(route, axis=0)
    L = np.linalg.norm(legs, axis=1)
    full = np.linalg.norm(np.diff(np.vstack([P, P[:1]]) if closed else P, axis=0), axis=1)  # the legs as given
    dirs = legs / L[:, None]
    pieces = []
    s = 0.0
    at = route[0]
    for j, i in enumerate(names):  # the corner between leg j and leg j + 1
        a, b = dirs[j], dirs[j + 1]
        theta = float(np.arccos(np.clip(a @ b, -1.0, 1.0)))
        if theta < 1e-9:
            continue  # collinear: no corner
        if theta > np.pi - 1e-6:
            raise error(f"points[{i}]", "turns the path back on itself (180°)", "corners of less than 180°")
        if blend == 0:
            raise error("blend", f"is 0: the tangent jumps by {np.degrees(theta):.1f}° at points[{i}]", "a corner radius > 0 (m)")
        d = blend * np.tan(theta / 2)
        shorter = min(full[(i - 1) % len(full)], full[i % len(full)]) if closed else min(full[i - 1], full[i])
        if d > 0.5 * shorter * (1 + 1e-12):
            raise error(
                "blend",
                f"{blend:g} m needs {d:.4g} m of each leg at points[{i}] (a {np.degrees(theta):.1f}° corner), "
                f"more than half the shorter adjoining leg ({shorter:.4g} m)",
                f"blend ≤ {0.5 * shorter / np.tan(theta / 2):.4g} m there",
            )
        corner = route[j + 1]
        A = corner - d * a
        straight = float(np.linalg.norm(A - at))
        if straight > 0:
            pieces.append((s, straight, False, at, dirs[j], None, 0.0))
            s += straight
        n = b - (a @ b) * a
        n /= np.linalg.norm(n)
        pieces.append((s, blend * theta, True, A + blend * n, a, n, blend))
        s += blend * theta
        at = corner + d * b
    last = float(np.linalg.norm(route[-1] - at))
    if last > 0:
        pieces.append((s, last, False, at, dirs[-1], None, 0.0))
        s += last
    return Polyline(length=s, closed=closed, points=P, blend=blend, pieces=tuple(pieces))
