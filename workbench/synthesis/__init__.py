"""Design routines: LQR (13), feedforward (11)/(12), inner loop (Sec. 3), P.D. (27)."""

from workbench.synthesis.feedforward import Feedforward, optimal_feedforward
from workbench.synthesis.lqr import LQRResult, outer_lqr
from workbench.synthesis.pipeline import DesignResult, design

__all__ = ["Feedforward", "optimal_feedforward", "LQRResult", "outer_lqr", "DesignResult", "design"]
