"""The sampled controllers, as objects of their own, apart from the plant.

Owns: the controllers' difference equations (:mod:`~workbench.control.laws`, one
definition used by numpy, the compiled engine and the C export) and the
controllers as data.

May import: numpy, scipy, casadi, numba, ``workbench.errors``, ``workbench.polynomials``,
``workbench.native`` (casadi's C compiled and cached), ``workbench.plants`` (the nominal model the
retuning re-places poles on, the arm's kinematics).
Nothing above it (``tests/test_layers.py``): not the simulator, which runs these controllers against
the plant, nor the design routines, nor the report.
"""
