"""Plant models: the lumped-mass beam (1), the D.C. motor (2), the manipulator of Table 1.

Owns: pure functions and frozen parameters of the plants. May import: numpy,
scipy, casadi, ``workbench.errors``, ``workbench.arrays``, ``workbench.polynomials``, ``workbench.native``
(casadi's C compiled and cached); the spec's
types for annotations only; never a controller, the simulator or the report (``tests/test_layers.py``).
"""

from workbench.plants.beam import BeamModel, TransferFunction, beam_model

__all__ = ["BeamModel", "TransferFunction", "beam_model"]
