"""Design routines: LQR (13), feedforward (11)/(12), inner loop (Sec. 3), P.D. (27), tuning
(35)/(36), the QP feedforward, Hwang's reference model and trajectory, and the curves a page draws.

Owns: the design records (``DesignResult``, ``ManipulatorDesign``). May import:
``workbench.spec``, ``workbench.plants``, ``workbench.control``, ``workbench.kinds``,
``workbench.paper``, ``workbench.quantities``, and ``workbench.sim`` for the inner
loop's and the curves' simulations; never the report or the CLI.
"""

from workbench.synthesis.feedforward import Feedforward, optimal_feedforward
from workbench.synthesis.lqr import LQRResult, outer_lqr
from workbench.synthesis.pipeline import DesignResult, design

__all__ = ["Feedforward", "optimal_feedforward", "LQRResult", "outer_lqr", "DesignResult", "design"]
