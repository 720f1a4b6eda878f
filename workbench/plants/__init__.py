"""Plant models: the lumped-mass beam (1), the D.C. motor (2)."""

from workbench.plants.beam import BeamModel, TransferFunction, beam_model

__all__ = ["BeamModel", "TransferFunction", "beam_model"]
