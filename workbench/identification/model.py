"""The grey-box model of (1)–(3) that ``workbench identify`` fits: physical parameters → the design's matrices.

The masses sit on a cantilever clamped at the hub (:mod:`workbench.plants.geometry`): with
X = diag(x_i) their positions and 𝒦 the beam's stiffness in the deflections, EI·𝒜 = −X⁻¹𝒦X and
ℋ = −1ᵀX𝒦X. Write ρ_i = c·x_i² (c the factor between the beam's units and the motor's torque
unit: 1 in SI, 1/386.09 for pound-mass with lb·in) and Q = c·X𝒦X, symmetric positive definite. Then

    EI·𝒜 = −diag(ρ)⁻¹·Q,   EI·ℬ = −EI·𝒜·1,   ℋ = −1ᵀQ,   h_{n+1} = 1ᵀQ1,

every row of [EI·𝒜 | EI·ℬ] sums to zero and the coupling (3) is the beam's own root moment. The
levers ρ are *known*: the design the data completes gives them (ρ solves EI·𝒜ᵀ·ρ = ℋ for its beam,
i.e. where its masses sit). With them the masses are identifiable from the motor's torque balance
(2): m_i and Q cannot trade a common factor, because Q reaches the motor through ℋ. The unknowns:

- ``masses`` m_1..m_n (each, or held);
- the stiffness: ``scale`` — Q = κ·Q₀, Q₀ the design's (the beam's shape known, EI not), one number;
  or ``free`` — every entry of the symmetric Q (n(n+1)/2 numbers; needs every Θ measured);
- the motor (2): inertia J, viscous V, Coulomb CF; the torque constant K is known (a datasheet's):
  the data fix every torque only up to the factor K.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.errors import DesignError
from workbench.plants.arm import arm_generator

__all__ = ["Structure", "levers", "structure_of", "Physical", "SYMMETRY"]

#: How far from symmetric Q = −diag(ρ)·EI·𝒜 of a design may be (relative to its largest entry) and still
#: be read as a cantilever's: design files print their matrices to five or six digits.
SYMMETRY = 1e-3


def levers(spec) -> tuple[np.ndarray, np.ndarray]:
    """(ρ, Q₀) of the design's beam (module docstring); raises when its beam is not a cantilever's."""
    arm = spec.arm
    A = np.asarray(arm.stiffness, dtype=float)
    if arm.coupling is None:
        raise DesignError(
            "the design gives no coupling (3): where its masses sit cannot be derived",
            file=spec.path, key="arm.coupling", expected="h_1..h_{n+1}, or lengths and EI",
        )  # fmt: skip
    H = np.asarray(arm.coupling[: arm.n], dtype=float)
    rho = np.linalg.solve(A.T, H)
    Q0 = -rho[:, None] * A
    asym = float(np.max(np.abs(Q0 - Q0.T)) / np.max(np.abs(Q0)))
    if not np.all(rho > 0) or asym > SYMMETRY:  # a file prints its matrices to a few digits: not to the last bit
        raise DesignError(
            f"its beam is not a clamped beam's: the coupling (3) is not the root moment of (1) "
            f"(levers ρ = {np.array2string(rho, precision=4)}, X·EI·𝒜·X⁻¹ asymmetric by {asym:.2g})",
            file=spec.path, key="arm", expected="EI·𝒜, EI·ℬ and ℋ of one cantilever (docs/how-to/identification.md)",
        )  # fmt: skip
    return rho, 0.5 * (Q0 + Q0.T)


@dataclass(frozen=True)
class Physical:
    """One point of the model: the design contract's own parameters (the file's units)."""

    masses: np.ndarray
    Q: np.ndarray
    rho: np.ndarray
    inertia: float
    viscous: float
    coulomb: float
    torque_constant: float

    @property
    def stiffness(self) -> np.ndarray:
        """EI·𝒜 of (1)."""
        return -self.Q / self.rho[:, None]

    @property
    def input(self) -> np.ndarray:
        """EI·ℬ of (1)."""
        return -self.stiffness.sum(axis=1)

    @property
    def coupling(self) -> np.ndarray:
        """(ℋ, h_{n+1}) of (3)."""
        return np.concatenate([-self.Q.sum(axis=0), [self.Q.sum()]])

    def generator(self) -> np.ndarray:
        """ż = M·(z, i, σ·CF) of :func:`workbench.plants.arm.arm_generator` (moving motor)."""
        return arm_generator(
            self.masses, self.stiffness, self.input, self.coupling, self.inertia, self.viscous, self.torque_constant, 1.0
        )[0]


@dataclass(frozen=True)
class Structure:
    """Which parameters are estimated, and the map from the fit's vector p to :class:`Physical`.

    p holds log-ratios to the start for the positive parameters that set the modes (masses, κ or
    Q's diagonal, J), ratios for Q's off-diagonal, and steps of ``friction_scale`` for V and CF
    (linear: a friction coefficient may be near 0, where a log-ratio loses its gradient; bounded
    below by 0, :meth:`lower`); p = 0 is the start.
    """

    n: int
    stiffness: str  # "scale" | "free"
    estimate: tuple[str, ...]  # the names of p's entries, in order
    start: Physical
    friction_scale: tuple[float, float]  # (V, CF): the size of one unit of p

    def lower(self) -> np.ndarray:
        """p's lower bounds: V ≥ 0 and CF ≥ 0, the rest free."""
        s, (sv, sc) = self.start, self.friction_scale
        return np.array(
            [-s.viscous / sv if k == "viscous" else (-s.coulomb / sc if k == "coulomb" else -np.inf) for k in self.estimate]
        )

    def physical(self, p: np.ndarray) -> Physical:
        s = self.start
        v = dict(zip(self.estimate, p, strict=True))
        masses = s.masses * np.exp([v.get(f"mass_{i + 1}", 0.0) for i in range(self.n)])
        if self.stiffness == "scale":
            Q = s.Q * np.exp(v.get("stiffness_scale", 0.0))
        else:
            Q = s.Q.copy()
            for i in range(self.n):
                for j in range(i, self.n):
                    key = f"Q_{i + 1}{j + 1}"
                    if key in v:
                        Q[i, j] = Q[j, i] = s.Q[i, j] * (np.exp(v[key]) if i == j else 1.0 + v[key])
        return Physical(
            masses=masses,
            Q=Q,
            rho=s.rho,
            inertia=s.inertia * np.exp(v.get("inertia", 0.0)),
            viscous=s.viscous + self.friction_scale[0] * v.get("viscous", 0.0),
            coulomb=s.coulomb + self.friction_scale[1] * v.get("coulomb", 0.0),
            torque_constant=s.torque_constant,
        )

    def vector(self, ph: Physical) -> np.ndarray:
        """p of a physical point (the inverse of :meth:`physical` on the estimated entries)."""
        s = self.start
        out = []
        for name in self.estimate:
            if name.startswith("mass_"):
                i = int(name[5:]) - 1
                out.append(np.log(ph.masses[i] / s.masses[i]))
            elif name == "stiffness_scale":
                out.append(np.log(ph.Q[0, 0] / s.Q[0, 0]))
            elif name.startswith("Q_"):
                i, j = int(name[2]) - 1, int(name[3]) - 1
                out.append(np.log(ph.Q[i, j] / s.Q[i, j]) if i == j else ph.Q[i, j] / s.Q[i, j] - 1.0)
            elif name == "inertia":
                out.append(np.log(ph.inertia / s.inertia))
            elif name == "viscous":
                out.append((ph.viscous - s.viscous) / self.friction_scale[0])
            elif name == "coulomb":
                out.append((ph.coulomb - s.coulomb) / self.friction_scale[1])
        return np.asarray(out, dtype=float)

    def with_start(self, start: Physical) -> Structure:
        return Structure(self.n, self.stiffness, self.estimate, start, self.friction_scale)

    def holding(self, *names: str) -> Structure:
        """The same structure with ``names`` held at the start."""
        return Structure(
            self.n, self.stiffness, tuple(x for x in self.estimate if x not in names), self.start, self.friction_scale
        )


def structure_of(start: Physical, *, stiffness: str, known: set[str], coulomb: bool = True) -> Structure:
    """The structure estimating everything but ``known`` (names: ``masses``, ``mass_i``, ``inertia``,
    ``viscous``, ``coulomb``, ``stiffness``); ``coulomb=False`` holds CF (a linear fit)."""
    n = start.masses.size
    names = [f"mass_{i + 1}" for i in range(n) if "masses" not in known and f"mass_{i + 1}" not in known]
    if "stiffness" not in known:
        if stiffness == "scale":
            names.append("stiffness_scale")
        else:
            names += [f"Q_{i + 1}{j + 1}" for i in range(n) for j in range(i, n)]
    names += [k for k in ("inertia", "viscous") if k not in known]
    if coulomb and "coulomb" not in known:
        names.append("coulomb")
    K = start.torque_constant
    scales = (max(start.viscous, 1e-3 * K), max(start.coulomb, 1e-2 * K))
    return Structure(n, stiffness, tuple(names), start, scales)
