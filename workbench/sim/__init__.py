"""The batched closed-loop simulation engines shared by verify and sweep.

Owns: the plant steps (exact flows and friction events), the compiled closed loop,
the scenarios' figures. Runs the controllers of ``workbench.control`` against the
plant, reading their numbers from the controller objects. May import:
``workbench.spec``, ``workbench.plants``, ``workbench.control``,
``workbench.synthesis`` (design records, the retuning, the QP); never the report.
"""

__all__: list[str] = []
