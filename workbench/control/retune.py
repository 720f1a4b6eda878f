"""The retuning of Λ for a payload estimate (Sec. 5.2.2): named strategies, one registry.

ρ = m̂_n/m_n. ``rule`` is the paper's law (35)/(36), λ'_i = ρ·(1 + λ_i) − 1 for the
position gains and λ'_j = ρ·λ_j for the velocity gains, applied to every gain as printed;
``tip-rule`` applies it to the tip's two gains only (λ_n, λ_2n: the gains of the mass whose
value changed; the whole sampled loop shows the literal reading unstable on the two-mass
arm from about 80 g, docs/explanation/decisions.md, "Retuning"); ``poles`` re-places all 2n
closed-loop poles of (14) with the new tip mass at the nominal ones (the last bullet
of 5.2.2); ``none`` keeps Λ. A scenario's ``retune`` names one of :data:`RETUNE_METHODS`
(validated when the file is read).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from workbench.errors import DesignError
from workbench.plants.beam import state_matrices
from workbench.polynomials import match_roots

if TYPE_CHECKING:  # types only: the controllers sit below the file reader
    from workbench.spec.schema import ArmSpec

__all__ = ["RetuneMethod", "RETUNE_METHODS", "state_matrices", "retune_gain", "pole_map", "PoleMap"]


@dataclass(frozen=True)
class RetuneMethod:
    """A way to retune Λ for ρ: ``gains(gain, rho, arm, poles)`` → Λ' (one row per ρ)."""

    name: str
    summary: str
    #: Whether it re-places the poles of (14) (what a Λ designed on the whole sampled loop does not have).
    places_poles = False

    def gains(self, gain: np.ndarray, rho, arm=None, poles=None) -> np.ndarray:
        raise NotImplementedError


@dataclass(frozen=True)
class _Keep(RetuneMethod):
    def gains(self, gain, rho, arm=None, poles=None):
        return np.broadcast_to(gain, np.shape(rho) + gain.shape).copy()


@dataclass(frozen=True)
class _Rule(RetuneMethod):
    def gains(self, gain, rho, arm=None, poles=None):
        r = np.asarray(rho, dtype=float)
        n = gain.size // 2
        out = np.broadcast_to(gain, r.shape + gain.shape).copy()
        out[..., :n] = r[..., None] * (1 + gain[:n]) - 1  # (35)
        out[..., n:] = r[..., None] * gain[n:]  # (36)
        return out


@dataclass(frozen=True)
class _TipRule(RetuneMethod):
    """(35)/(36) on the tip's gains only (λ_n and λ_2n; for two masses λ2, λ4), the others kept."""

    def gains(self, gain, rho, arm=None, poles=None):
        r = np.asarray(rho, dtype=float)
        n = gain.size // 2
        out = np.broadcast_to(gain, r.shape + gain.shape).copy()
        out[..., n - 1] = r * (1 + gain[n - 1]) - 1  # (35), the tip's position gain
        out[..., 2 * n - 1] = r * gain[2 * n - 1]  # (36), the tip's velocity gain
        return out


@dataclass(frozen=True)
class _Poles(RetuneMethod):
    places_poles = True

    def gains(self, gain, rho, arm=None, poles=None):
        r = np.asarray(rho, dtype=float)
        if r.ndim:
            if r.size == 0:
                return np.empty(r.shape + gain.shape)
            return np.stack([self.gains(gain, x, arm, poles) for x in r.ravel()]).reshape(r.shape + gain.shape)
        from workbench.control.placement import place  # scipy's place_poles (YT) for one input, bit for bit

        A, B = state_matrices(arm, float(r) * arm.masses[-1])
        try:
            return place(A, B, np.atleast_1d(np.squeeze(np.asarray(poles)))).ravel()
        except Exception as exc:  # noqa: BLE001 - python-control raises several types
            raise DesignError(f"cannot re-place the poles for ρ = {float(r):.4g}: {exc}", key="scenario.retune") from None


#: Every retune method by its name in a design file.
RETUNE_METHODS: dict[str, RetuneMethod] = {
    m.name: m
    for m in (
        _Rule("rule", "(35)/(36) as printed"),
        _TipRule("tip-rule", "(35)/(36) on the tip's gains only (λ_n, λ_2n)"),
        _Poles("poles", "re-place the 2n poles of (14) at the nominal ones"),
        _Keep("none", "keep Λ"),
    )
}


# -- moved from workbench/synthesis/adaptation.py (issue 32: controllers built at run time belong with the controllers) --

RETUNE = tuple(RETUNE_METHODS)


def retune_gain(gain: np.ndarray, rho, method: str, arm: ArmSpec | None = None, poles=None) -> np.ndarray:
    """Λ' for ρ = m̂_n/m_n by the retune method named ``method`` (:mod:`workbench.control.retune`).

    ``rho`` a number (returns Λ', (2n,)) or an array of them (returns one row per ρ).
    """
    return RETUNE_METHODS[method].gains(np.asarray(gain, dtype=float), rho, arm, poles)


@dataclass(frozen=True, eq=False)
class PoleMap:
    """Closed-loop poles of (14) over a payload range, per tuning method."""

    payloads: np.ndarray
    nominal: np.ndarray
    poles: dict  # method → (len(payloads), 2n) complex
    max_deviation: dict  # method → max over payloads and poles of |p' − p|/|p|

    def to_dict(self) -> dict:
        return {
            "payloads": self.payloads,
            "nominal_poles": [[float(p.real), float(p.imag)] for p in self.nominal],
            "max_deviation": self.max_deviation,
            "poles": {k: [[[float(p.real), float(p.imag)] for p in row] for row in v] for k, v in self.poles.items()},
        }


def pole_map(arm: ArmSpec, gain: np.ndarray, nominal_poles: np.ndarray, payloads: np.ndarray) -> PoleMap:
    """Poles of A(m) − B·Λ'(m) for each payload m, with Λ' by each method."""
    poles = {m: [] for m in RETUNE}
    dev = {}
    for method in RETUNE:
        worst = 0.0
        for m in payloads:
            rho = m / arm.masses[-1]
            g = retune_gain(gain, rho, method, arm, nominal_poles)
            A, B = state_matrices(arm, m)
            p = match_roots(nominal_poles, np.linalg.eigvals(A - B @ g[None, :]))
            poles[method].append(p)
            worst = max(worst, float(np.max(np.abs(p - nominal_poles) / np.abs(nominal_poles))))
        dev[method] = worst
    return PoleMap(
        payloads=np.asarray(payloads), nominal=nominal_poles, poles={k: np.array(v) for k, v in poles.items()}, max_deviation=dev
    )
