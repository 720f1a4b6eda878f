"""The batched closed-loop simulation engines shared by verify and sweep.

Owns: the plant steps (exact flows and friction events), the compiled closed loop,
the scenarios' figures. Runs the controllers of ``workbench.control`` against the
plant, reading their numbers from the controller objects. May import:
``workbench.errors``, ``workbench.arrays``, ``workbench.metrics``, ``workbench.polynomials``, ``workbench.spec``,
``workbench.native`` (C compiled and cached), ``workbench.plants``, ``workbench.control`` (the controllers, also those rebuilt at run time: the
retuning, the QP, the moves); nothing above it — not the design routines, the report
(``tests/test_layers.py``).
"""

__all__: list[str] = []
