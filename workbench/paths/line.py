"""A straight line from ``start`` to ``end``: r(s) = start + s·T. Its RMF is constant (a weld seam)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.paths import Path, register

__all__ = ["Line", "parse_line"]


@dataclass(frozen=True, eq=False)
class Line(Path):
    kind = "line"
    start: np.ndarray = None
    end: np.ndarray = None

    def _point(self, s):
        T = (np.asarray(self.end) - np.asarray(self.start)) / self.length
        z = np.zeros((s.size, 3))
        return np.asarray(self.start) + s[:, None] * T, z + T, z, z

    def summary(self) -> str:
        f = lambda p: "(" + ", ".join(f"{x:.4g}" for x in p) + ")"  # noqa: E731
        return f"line from {f(self.start)} to {f(self.end)} m ({self.length:.4g} m)"

    def describe(self) -> dict:
        return {"start": np.asarray(self.start), "end": np.asarray(self.end)}


@register("line")
def parse_line(t) -> Line:
    """``start = [x, y, z]``, ``end = [x, y, z]`` (m)."""
    a, b = t.vector("start", length=3), t.vector("end", length=3)
    n = float(np.linalg.norm(b - a))
    if not n > 1e-6:
        raise t.error("end", f"is {1e3 * n:.3g} mm from start", "an end at least 1 µm from the start (m)")
    return Line(length=n, closed=False, start=a, end=b)
