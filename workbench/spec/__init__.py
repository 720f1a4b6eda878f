"""Design files → typed, immutable specifications.

Owns: the schema (every parameter declared once, with its rule and default), the
rules, the TOML reader and the tables' parsers. May import: numpy, ``workbench.errors``,
``workbench.arrays``, ``workbench.figures`` (what a check may name), ``workbench.paths`` (a trajectory's path), ``workbench.control`` (the names of
its registries), ``workbench.plants`` (geometry → matrices); nothing above it. Which kind reads a
file, and the checks that need a design routine (a manipulator's path out of reach), are the load
stage's (``workbench.stages.load``, the kind's ``parse``).
"""

from workbench.spec.schema import (
    ArmSpec,
    DesignSpec,
    InnerSpec,
    Meta,
    MotorSpec,
    OuterSpec,
    PaperValue,
    PDSpec,
)

__all__ = [
    "ArmSpec",
    "DesignSpec",
    "InnerSpec",
    "Meta",
    "MotorSpec",
    "OuterSpec",
    "PaperValue",
    "PDSpec",
]
