"""Paths the hand follows (Hwang 1985, Sec. 2): one :class:`Path` interface, one module per shape.

Every path is parametrised by its arc length s (m) and offers its point and the derivatives of
r(s) by s (:meth:`Path.point`), and its moving frame J_s(s) with dJ_s/ds, d²J_s/ds²
(:meth:`Path.frame`). Everything downstream — the desired motion r_d(t), ṙ_d, r̈_d and J_s, J̇_s,
J̈_s (:func:`workbench.synthesis.trajectory.reference`), the joint path, the controller (19) in
casadi and its exported C — reads these samples, so a new shape is one module here: a
:class:`Path` subclass and its ``parse`` registered in :data:`PATHS`.

The frame (docs/explanation/paths.md). Hwang's J_s (49) on the circle is the Frenet frame
(tangent, principal normal towards the centre, binormal): the circle and the helix, whose
curvature is constant and non-zero, keep it (:class:`FrenetPath`). On a straight segment the
principal normal is undefined and at an inflection it flips, so every other path uses the
rotation-minimising frame (RMF): the normal U turns only as much as the tangent forces it,
U' = −(U·T')T, so the frame never twists about the tangent. It is integrated by the double
reflection method of Wang, Jüttler, Zheng & Liu (ACM TOG 27(1), 2008), globally O(h⁴), on a grid
of at most :data:`RMF_STEP` m merged with the samples asked for; its derivatives are then
analytic in T, T', T'' (:func:`rmf_derivatives`).

May import: numpy, scipy; no other workbench package (the lowest layer: ``tests/test_layers.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy as np

__all__ = ["Path", "FrenetPath", "PATHS", "InThePaper", "in_the_paper", "register", "parse_path", "rmf", "rmf_derivatives",
           "RMF_STEP"]  # fmt: skip

#: The double reflection's largest grid step (m): its global error is O(h⁴) (measured in
#: tests/test_paths.py: below 1e-10 rad against the exact RMF of a 3 cm arc).
RMF_STEP = 5e-4
#: Below this curvature (1/m) a point counts as straight (no principal normal).
STRAIGHT = 1e-9

#: kind name → the module's ``parse(table) -> Path``, filled by :func:`register`.
PATHS: dict[str, object] = {}


class InThePaper(NamedTuple):
    """Where Hwang's paper draws a shape, for the tables and pages: its figure, its symbol, its frame's
    equation ("" where the paper has none: the shape is the design file's)."""

    figure: str = ""
    symbol: str = ""
    frame: str = ""


#: kind name → :class:`InThePaper`, filled by :func:`register`.
PAPER: dict[str, InThePaper] = {}


def register(kind: str, paper: InThePaper = InThePaper()):
    """Decorator: ``parse(t)`` builds the path of ``kind`` from the ``[trajectory]`` table ``t``;
    ``paper``: where the paper draws it, if it does."""

    def deco(parse):
        PATHS[kind] = parse
        PAPER[kind] = paper
        return parse

    return deco


def in_the_paper(kind: str) -> InThePaper:
    """Where the paper draws the shape ``kind`` (all "" for a shape it does not)."""
    _load()
    return PAPER.get(kind, InThePaper())


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


@dataclass(frozen=True, eq=False)
class Path:
    """A smooth curve r(s), 0 ≤ s ≤ ``length``; a ``closed`` one repeats (s taken modulo its length)."""

    kind: ClassVar[str] = ""
    length: float
    closed: bool

    # -- what a shape provides --------------------------------------------------------------
    def _point(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """r, dr/ds, d²r/ds², d³r/ds³ at 0 ≤ s ≤ length, each (N, 3)."""
        raise NotImplementedError

    def describe(self) -> dict:
        """The path's parameters for the JSON (SI)."""
        return {}

    def summary(self) -> str:
        """One line for a table: what the path is, in its own terms."""
        return f"{self.kind}, {self.length:.4g} m long"

    # -- what every path offers -------------------------------------------------------------
    def local(self, s) -> np.ndarray:
        """The distance along the path's own parametrisation of the run's arc length ``s``."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        if self.closed:
            return np.mod(s, self.length)
        return np.clip(s, 0.0, self.length)

    def point(self, s):
        """r(s) and its first three derivatives by s (the run's s: a closed path wraps)."""
        return self._point(self.local(s))

    def frame(self, s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """J_s(s) (rows: tangent, normal, binormal), dJ_s/ds, d²J_s/ds², each (N, 3, 3).

        ``s`` must not decrease (the run's samples): the rotation-minimising frame is
        integrated along the run from s = 0."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        _, T, T1, T2 = self.point(s)
        U = rmf(self, s)
        return rmf_derivatives(T, T1, T2, U)

    @property
    def size(self) -> float:
        """A length that says how large the path is (m): the radius of a circle as long as it."""
        return self.length / (2 * np.pi)

    def curvature(self, s) -> np.ndarray:
        """κ(s) = |d²r/ds²| (1/m)."""
        return np.linalg.norm(self.point(s)[2], axis=1)

    def start_normal(self) -> np.ndarray:
        """U at s = 0: the principal normal where the path curves at its start; on a straight start
        the principal normal of the first curved point (the RMF is constant along a straight
        piece, so the frame then meets that bend normal-first); on a path that never curves, the
        direction perpendicular to it closest to −z (down)."""
        probe = np.linspace(0.0, self.length, 4001)
        _, T, T1, _ = self._point(probe)
        k = np.linalg.norm(T1, axis=1)
        curved = np.flatnonzero(k > STRAIGHT)
        T0 = T[0]
        if curved.size:
            n = T1[curved[0]] / k[curved[0]]
        else:
            n = np.array([0.0, 0.0, -1.0]) if abs(T0[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        n = n - np.dot(n, T0) * T0
        return n / np.linalg.norm(n)


@dataclass(frozen=True, eq=False)
class FrenetPath(Path):
    """A path of constant non-zero curvature whose frame is Frenet's, in closed form (the circle, the helix)."""

    def _frame(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        raise NotImplementedError

    def frame(self, s):
        return self._frame(self.local(s))


def rmf(path: Path, s: np.ndarray) -> np.ndarray:
    """The rotation-minimising normal U(s) at the (non-decreasing) run samples ``s``, by double
    reflection (Wang et al. 2008, Algorithm 1) from :meth:`Path.start_normal` at s = 0.

    Each step reflects r_i in the plane normal to v1 = x_{i+1} − x_i, then in the plane normal to
    v2 = T_{i+1} − t_i^L, where t_i^L is T_i reflected like r_i. v1, v2 and their weights 2/|v|² do not
    depend on r and are computed for the whole grid at once; only the two reflections of r run in
    order, on Python floats (a tenth of the time of the same steps on 3-vectors of numpy)."""
    s = np.asarray(s, dtype=float)
    if np.any(np.diff(s) < 0) or s[0] < 0:
        raise ValueError("the frame is integrated along the run: s must start ≥ 0 and not decrease")
    top = float(s[-1])
    grid = np.union1d(np.linspace(0.0, top, max(2, int(np.ceil(top / RMF_STEP)) + 1)), s)
    x, T, _, _ = path.point(grid)
    v1 = np.diff(x, axis=0)
    c1 = np.sum(v1 * v1, axis=1)
    moves = c1 > 0  # a step of zero length (a repeated sample) leaves r as it is
    w1 = np.divide(2.0, c1, out=np.zeros_like(c1), where=moves)
    tL = T[:-1] - (w1 * np.sum(v1 * T[:-1], axis=1))[:, None] * v1
    v2 = T[1:] - tL
    c2 = np.sum(v2 * v2, axis=1)
    w2 = np.divide(2.0, c2, out=np.zeros_like(c2), where=moves & (c2 > 0))
    U = np.empty_like(T)
    r0, r1, r2 = (float(c) for c in path.start_normal())
    U[0] = r0, r1, r2
    rows = zip(v1.tolist(), w1.tolist(), v2.tolist(), w2.tolist(), strict=True)
    for i, ((a0, a1, a2), wa, (b0, b1, b2), wb) in enumerate(rows, start=1):
        k = wa * (a0 * r0 + a1 * r1 + a2 * r2)
        r0, r1, r2 = r0 - k * a0, r1 - k * a1, r2 - k * a2
        k = wb * (b0 * r0 + b1 * r1 + b2 * r2)
        r0, r1, r2 = r0 - k * b0, r1 - k * b1, r2 - k * b2
        U[i] = r0, r1, r2
    at = np.searchsorted(grid, s)
    U, T = U[at], T[at]
    return _unit(U - np.sum(U * T, axis=1, keepdims=True) * T)


def rmf_derivatives(T, T1, T2, U) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """J_s = (T, U, V = T×U) and its s-derivatives, from the tangent's T' = d²r/ds², T'' = d³r/ds³.

    A rotation-minimising normal turns only along T: U' = −(U·T')T, hence (with T·T' = 0)
    U'' = −(U·T'')T − (U·T')T', V' = T'×U + T×U', V'' = T''×U + 2T'×U' + T×U''.
    """
    U = U - np.sum(U * T, axis=1, keepdims=True) * T
    U = _unit(U)
    V = np.cross(T, U)
    uT1 = np.sum(U * T1, axis=1, keepdims=True)
    U1 = -uT1 * T
    U2 = -np.sum(U * T2, axis=1, keepdims=True) * T - uT1 * T1
    V1 = np.cross(T1, U) + np.cross(T, U1)
    V2 = np.cross(T2, U) + 2 * np.cross(T1, U1) + np.cross(T, U2)
    return np.stack([T, U, V], axis=1), np.stack([T1, U1, V1], axis=1), np.stack([T2, U2, V2], axis=1)


def parse_path(t) -> Path:
    """The path a ``[trajectory]`` table describes (its ``kind``, default ``"circle"``)."""
    _load()
    kind = t.string("kind", default="circle", choices=tuple(PATHS))
    return PATHS[kind](t)


def _load() -> None:
    """Import every module of this package: each registers its shapes (a new shape is a new module)."""
    import importlib
    import pkgutil

    for m in pkgutil.iter_modules(__path__):
        importlib.import_module(f"{__name__}.{m.name}")
