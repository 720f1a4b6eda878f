"""Controller tuning for a new payload estimate, Sec. 5.2.

* single-mass (minimum phase, 5.2.1): only the gain block m_n of Fig. 4 changes.
* general scheme (5.2.2): the feedforward is re-synthesised by (21)/(22)
  (θ̂_mr = θ̂'_mr + m̂_n·θ̂''_mr, see :mod:`workbench.synthesis.feedforward`) and Λ is
  retuned, either by the paper's simple law (35)/(36),

      λ'_i = ρ·(1 + λ_i) − 1  (position gains),   λ'_j = ρ·λ_j  (velocity gains),
      ρ = m̂_n/m_n,

  on every gain as printed (``rule``) or on the tip's gains only (``tip-rule``, the default:
  the whole sampled loop shows the literal reading unstable from about 80 g on the two-mass
  arm, :mod:`workbench.analysis.loop`), or by re-placing the closed-loop poles of (14) with
  the new tip mass at the nominal ones (the last bullet of 5.2.2: "resolving a system of
  linear equations"; all 2n poles, which also fixes the dominant pair).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.control.retune import RETUNE_METHODS, state_matrices
from workbench.polynomials import match_roots
from workbench.spec.schema import ArmSpec

__all__ = ["RETUNE", "retune_gain", "state_matrices", "PoleMap", "pole_map"]

#: The retune methods' names (the registry is :data:`workbench.control.retune.RETUNE_METHODS`).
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
