"""The minimum-phase scheme of Sec. 4.1 (Fig. 4): linearising loop (7), P.D. (27).

(7) θ_mr = (C_n·EI·ℬ)⁻¹·[η − C_n·EI·𝒜·Θ] turns the tip transfer function into
(8) θ_n/η = 1/(m_n·s²) (with EI inside 𝒜 and ℬ, as the design files hold them;
the paper writes EI/m_n with EI outside). The gain block m_n of Fig. 4 (m_n/EI
in the paper's notation) scales the P.D. output so that θ̈_n = Ṗ̇_p + G_c·e:
the loop is G_c(s)/s², independent of the payload once m_n is tuned (Sec. 5.2.1).

The P.D. is designed in continuous time with a derivative filter,
G_c(s) = (kp + kd·s)/(1 + s/p), and discretised by Tustin,
s = (2/T)(z − 1)/(z + 1):

    G_c(z) = K·(1 − z0·z⁻¹)/(1 − zp·z⁻¹),
    K = (kp + kd·w)/(1 + w/p), z0 = (kd·w − kp)/(kd·w + kp), zp = (w/p − 1)/(w/p + 1), w = 2/T.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.errors import DesignError
from workbench.plants.beam import BeamModel
from workbench.spec.schema import DesignSpec

__all__ = ["MinimumPhaseDesign", "tustin_pd", "minimum_phase_design", "pd_loop_poles"]


def tustin_pd(kp: float, kd: float, p: float, T: float) -> tuple[float, float, float]:
    """(K, z0, zp) of the Tustin image of (kp + kd·s)/(1 + s/p) (module doc)."""
    w = 2.0 / T
    return (kp + kd * w) / (1 + w / p), (kd * w - kp) / (kd * w + kp), (w / p - 1) / (w / p + 1)


def pd_loop_poles(K: float, z0: float, zp: float, T: float, delay: int, gain: float = 1.0) -> np.ndarray:
    """Poles of the sampled loop gain·G_c(z)·z^-delay·ZOH[1/s²] (inner loop taken as 1).

    ``gain`` = m_n(assumed)/m_n(true): a payload lighter than the block assumes
    raises the loop gain (Sec. 6.1.3, Fig. 14).
    """
    num = gain * K * T * T / 2 * np.polymul([1.0, -z0], [1.0, 1.0])  # ZOH[1/s²] = T²(z+1)/(2(z−1)²)
    den = np.polymul(np.polymul([1.0, -zp], [1.0, -2.0, 1.0]), np.r_[1.0, np.zeros(delay)])
    char = np.polyadd(den, np.r_[np.zeros(len(den) - len(num)), num])
    return np.roots(char)


def _gain_margin(K, z0, zp, T, delay) -> float:
    """Smallest loop-gain factor that puts a pole on the unit circle (bisection)."""

    def unstable(g):
        return np.max(np.abs(pd_loop_poles(K, z0, zp, T, delay, g))) >= 1.0

    if unstable(1.0):
        return float("nan")
    lo, hi = 1.0, 2.0
    while not unstable(hi):
        lo, hi = hi, hi * 2
        if hi > 1e6:
            return float("inf")
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if unstable(mid) else (mid, hi)
    return hi


@dataclass(frozen=True, eq=False)
class MinimumPhaseDesign:
    """Linearising loop (7), P.D. (27) and the loop they make."""

    eta_gain: float
    theta_gains: np.ndarray
    gain_block: float
    kp: float
    kd: float
    filter_pole: float
    period: float
    delay: int
    K: float
    z0: float
    zp: float
    loop_poles: np.ndarray
    gain_margin: float
    continuous_poles: np.ndarray

    def to_dict(self) -> dict:
        return {
            "gain": self.K,
            "zero": self.z0,
            "pole": self.zp,
            "coefficients": {"num": [self.K, -self.K * self.z0], "den": [1.0, -self.zp]},
            "kp": self.kp,
            "kd": self.kd,
            "filter_pole": self.filter_pole,
            "period": self.period,
            "delay": self.delay,
            "description": f"Tustin at T = {self.period * 1e3:g} ms of ({self.kp:g} + {self.kd:g}·s)/(1 + s/{self.filter_pole:g})",
            "linearising": {"eta_gain": self.eta_gain, "theta_gains": self.theta_gains},
            "gain_block": self.gain_block,
            "loop_poles": [[float(z.real), float(z.imag)] for z in self.loop_poles],
            "gain_margin": self.gain_margin,
            "continuous_poles": [[float(z.real), float(z.imag)] for z in self.continuous_poles],
        }


def minimum_phase_design(spec: DesignSpec, plant: BeamModel) -> MinimumPhaseDesign:
    """The scheme of Fig. 4 for a minimum-phase arm (see module doc).

    Raises
    ------
    DesignError
        When the arm is not minimum phase: (7) would cancel its RHP zeros and
        leave intermediate masses unstable (Sec. 4.1).
    """
    if not plant.minimum_phase:
        raise DesignError(
            "the minimum-phase scheme (7) needs a minimum-phase arm; this tip has RHP zeros",
            file=spec.path,
            key="outer.pd",
            expected="no [outer.pd] for a non-minimum-phase arm (use the general scheme, Sec. 4.2)",
        )
    arm, pd = spec.arm, spec.outer.pd
    cb = float(arm.input[-1])
    ca = np.asarray(arm.stiffness[-1], dtype=float)
    T = spec.outer.period
    K, z0, zp = tustin_pd(pd.kp, pd.kd, pd.filter_pole, T)
    d = spec.outer.delay
    poles = pd_loop_poles(K, z0, zp, T, d)
    cont = np.roots(np.polyadd(np.polymul([1.0 / pd.filter_pole, 1.0], [1.0, 0.0, 0.0]), [pd.kd, pd.kp]))
    return MinimumPhaseDesign(
        eta_gain=1.0 / cb,
        theta_gains=-ca / cb,
        gain_block=float(arm.masses[-1]),
        kp=pd.kp,
        kd=pd.kd,
        filter_pole=pd.filter_pole,
        period=T,
        delay=d,
        K=K,
        z0=z0,
        zp=zp,
        loop_poles=poles[np.lexsort((poles.imag, poles.real))],
        gain_margin=_gain_margin(K, z0, zp, T, d),
        continuous_poles=cont[np.lexsort((cont.imag, cont.real))],
    )
