"""The sampled controllers, as objects of their own, apart from the plant.

Owns: the controllers' difference equations (:mod:`~workbench.control.laws`, one
definition used by numpy, the compiled engine and the C export) and the
controllers as data.

May import: numpy, ``workbench.errors``, ``workbench.plants`` (the nominal model the
retuning re-places poles on). Not the simulator (``workbench.sim``),
which runs these controllers against the plant, nor the report.
"""
