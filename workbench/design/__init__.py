"""Design routines: LQR (13), feedforward (11)/(12), inner loop (Sec. 3), P.D. (27)."""

from workbench.design.feedforward import Feedforward, optimal_feedforward
from workbench.design.lqr import LQRResult, outer_lqr
from workbench.design.pipeline import DesignResult, design

__all__ = ["Feedforward", "optimal_feedforward", "LQRResult", "outer_lqr", "DesignResult", "design"]
