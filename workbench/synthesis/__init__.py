"""Design routines: LQR (13) and Λ on the whole sampled loop, feedforward (11)/(12), inner loop
(Sec. 3), P.D. (27), retuning (35)/(36), tuning goals on the sampled loop, the QP feedforward,
Hwang's reference model and trajectory, and the curves a page draws.

Owns: the design records (``DesignResult``, ``ManipulatorDesign``). May import:
``workbench.spec``, ``workbench.plants``, ``workbench.control``, ``workbench.kinds``,
``workbench.paper``, ``workbench.quantities``, ``workbench.analysis`` (the whole sampled loop
the sampled design and the tuning work on), and ``workbench.sim`` for the inner loop's and the
curves' simulations; never the report or the CLI.
"""

from workbench.synthesis.feedforward import Feedforward, optimal_feedforward
from workbench.synthesis.lqr import LQRResult, outer_lqr
from workbench.synthesis.pipeline import DesignResult, design

__all__ = ["Feedforward", "optimal_feedforward", "LQRResult", "outer_lqr", "DesignResult", "design"]
