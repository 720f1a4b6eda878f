"""The whole sampled loop of a flexible arm, linear: its period map (:mod:`~workbench.analysis.period_map`),
margins (:mod:`~workbench.analysis.margins`), and a design's loop with the retune readings
(:mod:`~workbench.analysis.loop`).

May import: numpy, scipy, python-control (objects of the loop on request), ``workbench.plants``,
``workbench.control`` (the controllers whose loop it is); nothing above it (``tests/test_layers.py``).
"""
