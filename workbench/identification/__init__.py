"""``workbench identify``: from a recorded experiment to the ``[arm]`` and ``[motor]`` of a design file.

The record (:mod:`~workbench.identification.data`), the grey-box model of (1)–(3) on the design's
levers (:mod:`~workbench.identification.model`), the frequency-domain start and the prediction-error
refinement with standard errors (:mod:`~workbench.identification.fit`), the whole run of them with its
validation on the held-out blocks (:mod:`~workbench.identification.run`: :func:`identify`), and the
identified design file's text (:mod:`~workbench.identification.design_file`). Nothing here prints or
writes; the identify stage (:mod:`workbench.stages.identify`) reads the files and checks the result.

May import: numpy, scipy, ``workbench.errors``, ``workbench.plants``, ``workbench.spec``,
``workbench.synthesis`` (the design's plant); nothing above it.
"""

from workbench.identification.run import Identification, ModeExcitation, identify

__all__ = ["Identification", "identify", "ModeExcitation"]
