"""The helix, and the circle of Hwang's Fig. 3 as the helix of pitch 0.

r(φ) = c + Rz(α)·Ry(β)·(ρ sin φ, −ρ cos φ, h φ), h = pitch/(2π), arc length s = w(φ − φ_0),
w = √(ρ² + h²). Its curvature ρ/w² and torsion h/w² are constant, so the Frenet frame is smooth
and in closed form: T = R(ρ cos φ, ρ sin φ, h)/w, N = R(−sin φ, cos φ, 0) (towards the axis),
B = T×N = R(−h cos φ, −h sin φ, ρ)/w. With h = 0 these rows are exactly J_s of (49)
(tests/test_mrac.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.paths import FrenetPath, InThePaper, register

__all__ = ["Helix", "rotation", "parse_circle", "parse_helix"]


def rotation(alpha: float, beta: float) -> np.ndarray:
    """Rz(α)·Ry(β): the plane of C (Fig. 3), or the helix' axis along its third column."""
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    return np.array([[ca, -sa, 0], [sa, ca, 0], [0, 0, 1]]) @ np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])


@dataclass(frozen=True, eq=False)
class Helix(FrenetPath):
    """A helix about the axis R·e_z through ``center``; ``pitch`` = 0 is the circle C of Fig. 3."""

    center: np.ndarray = None
    radius: float = 0.0
    pitch: float = 0.0  # m per turn
    alpha: float = 0.0  # rad
    beta: float = 0.0
    start: float = 0.0  # φ_0, rad

    @property
    def kind(self) -> str:  # type: ignore[override]
        return "circle" if self.closed else "helix"

    @property
    def size(self) -> float:
        return self.radius

    @property
    def _h(self) -> float:
        return self.pitch / (2 * np.pi)

    @property
    def _w(self) -> float:
        return float(np.hypot(self.radius, self._h))

    def _phi(self, s):
        return self.start + s / self._w

    def _vec(self, x, y, z):
        return np.stack([x, y, z], axis=1) @ rotation(self.alpha, self.beta).T

    def _point(self, s):
        phi = self._phi(s)
        c, sn, z = np.cos(phi), np.sin(phi), np.zeros_like(phi)
        rho, h, w = self.radius, self._h, self._w
        r = np.asarray(self.center, dtype=float) + self._vec(rho * sn, -rho * c, h * (phi - self.start))
        r1 = self._vec(rho * c, rho * sn, h + z) / w
        r2 = self._vec(-rho * sn, rho * c, z) / w**2
        r3 = self._vec(-rho * c, -rho * sn, z) / w**3
        return r, r1, r2, r3

    def _frame(self, s):
        phi = self._phi(s)
        c, sn, z = np.cos(phi), np.sin(phi), np.zeros_like(phi)
        rho, h, w = self.radius, self._h, self._w
        _, T, T1, T2 = self._point(s)
        N, N1, N2 = self._vec(-sn, c, z), self._vec(-c, -sn, z) / w, self._vec(sn, -c, z) / w**2
        B, B1, B2 = (
            self._vec(-h * c, -h * sn, rho + z) / w,
            self._vec(h * sn, -h * c, z) / w**2,
            self._vec(h * c, h * sn, z) / w**3,
        )
        return np.stack([T, N, B], 1), np.stack([T1 * 1.0, N1, B1], 1), np.stack([T2, N2, B2], 1)

    def summary(self) -> str:
        c = ", ".join(f"{x:.4g}" for x in self.center)
        where = f"centre ({c}) m, α = {np.degrees(self.alpha):.4g}°, β = {np.degrees(self.beta):.4g}°"
        if self.closed:
            return f"circle of radius {self.radius:g} m, {where}"
        return f"helix of radius {self.radius:g} m, pitch {self.pitch:g} m, {self.describe()['turns']:.4g} turns, {where}"

    def describe(self) -> dict:
        d = {
            "center": np.asarray(self.center),
            "radius": self.radius,
            "alpha_deg": float(np.degrees(self.alpha)),
            "beta_deg": float(np.degrees(self.beta)),
            "start_deg": float(np.degrees(self.start)),
        }
        if not self.closed:
            d.update(pitch=self.pitch, turns=self.length / (2 * np.pi * self._w))
        return d


def _angles(t):
    return (
        float(np.radians(t.number("alpha_deg", default=0.0))),
        float(np.radians(t.number("beta_deg", default=0.0))),
        float(np.radians(t.number("start_deg", default=0.0))),
    )


@register("circle", InThePaper(figure="Fig. 3", symbol="C", frame="(49)"))
def parse_circle(t) -> Helix:
    """``radius``, ``center``, ``alpha_deg``, ``beta_deg`` (Fig. 3), ``start_deg`` (φ at t = 0)."""
    rho = t.number("radius", positive=True)
    center = t.vector("center", length=3)
    al, be, st = _angles(t)
    return Helix(length=2 * np.pi * rho, closed=True, center=center, radius=rho, pitch=0.0, alpha=al, beta=be, start=st)


@register("helix")
def parse_helix(t) -> Helix:
    """``center`` (of the first turn's circle), ``radius``, ``pitch`` (m per turn, either sign),
    ``turns``, the axis' direction ``alpha_deg``, ``beta_deg`` (as the circle's), ``start_deg``."""
    rho = t.number("radius", positive=True)
    center = t.vector("center", length=3)
    pitch = t.number("pitch")
    if pitch == 0:
        raise t.error("pitch", "is 0: that is a circle", 'a rise per turn ≠ 0 (m), or kind = "circle"')
    turns = t.number("turns", positive=True, maximum=1000.0)
    al, be, st = _angles(t)
    w = np.hypot(rho, pitch / (2 * np.pi))
    return Helix(length=2 * np.pi * w * turns, closed=False, center=center, radius=rho, pitch=pitch, alpha=al, beta=be, start=st)
