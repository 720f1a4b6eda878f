"""Outputs: the JSON contract, the run's output transaction, JUnit, CSV, HTML reports.

Serialises and draws the records of design and verify; computes nothing. May
import: numpy, plotly, ``workbench.quantities``, ``workbench.kinds``; never
``workbench.synthesis`` or ``workbench.sim`` (type hints aside).
"""

__all__: list[str] = []
