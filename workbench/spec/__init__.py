"""Design files → typed, immutable specifications."""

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
