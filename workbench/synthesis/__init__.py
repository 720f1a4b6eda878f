"""Design routines: LQR (13) and Λ on the whole sampled loop, feedforward (11)/(12), inner loop
(Sec. 3), P.D. (27), retuning (35)/(36), tuning goals on the sampled loop, the QP feedforward,
Hwang's reference model and trajectory, and the curves a page draws.

Owns: the design records (``DesignResult``, ``ManipulatorDesign``). May import:
``workbench.errors``, ``workbench.arrays``, ``workbench.polynomials``, ``workbench.metrics``, ``workbench.cache``
(the inner loop's optimum kept on disk),
``workbench.paths``, ``workbench.plants``, ``workbench.control``, ``workbench.spec``,
``workbench.analysis`` (the whole sampled loop the sampled design and the tuning work on), and
``workbench.sim`` for the inner loop's and the curves' simulations; nothing above it (the stages,
the kinds, the quantities, the report, the CLI: ``tests/test_layers.py``).
"""

from workbench.synthesis.feedforward import Feedforward, optimal_feedforward
from workbench.synthesis.lqr import LQRResult, outer_lqr
from workbench.synthesis.pipeline import DesignResult

__all__ = ["Feedforward", "optimal_feedforward", "LQRResult", "outer_lqr", "DesignResult"]
