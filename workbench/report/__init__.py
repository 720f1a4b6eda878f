"""Outputs: the JSON contract, the run's output transaction, JUnit, CSV, HTML reports.

Serialises and draws the records of design and verify; computes nothing. May
import: numpy, plotly, ``workbench.errors``, ``workbench.quantities``, ``workbench.spec`` (units),
``workbench.control`` (names of the inner loop's coefficients); never ``workbench.synthesis``,
``workbench.sim`` or the kinds' dispatch, which is the stages' (``workbench.stages.publish``).
"""

__all__: list[str] = []
