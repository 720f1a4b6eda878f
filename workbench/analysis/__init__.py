"""Analyses of a designed controller on its arm: the whole sampled loop (:mod:`.loop`)."""
