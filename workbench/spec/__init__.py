"""Design files → typed, immutable specifications.

Owns: the schema (every parameter declared once, with its rule and default), the
rules, the TOML reader and the loaders. May import: numpy, ``workbench.errors``,
``workbench.kinds`` (which kind reads a file), ``workbench.control`` (the names of
its registries), ``workbench.plants`` (geometry → matrices) and, for a manipulator, the joint path of
``workbench.synthesis``: a circle out of reach or through a singular pose is bad input,
refused at load before anything is designed (a deliberate exception).
"""

from workbench.spec.load import load_design, parse_design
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
    "load_design",
    "parse_design",
    "ArmSpec",
    "DesignSpec",
    "InnerSpec",
    "Meta",
    "MotorSpec",
    "OuterSpec",
    "PaperValue",
    "PDSpec",
]
