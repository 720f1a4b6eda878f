"""workbench: a control-design workbench for robot arms.

Use it from Python::

    import workbench
    spec = workbench.load_design("designs/feliu-two-mass.toml")
    res = workbench.design(spec)
    res.outer.gain          # Λ of (34)
    res.tip_tf              # g_n(s) as a python-control TransferFunction

Heavy modules (numpy, python-control) are imported on first use, so that
``workbench --help`` starts fast.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

__version__ = "0.1.0"

__all__ = [
    "__version__",
    "load_design",
    "parse_design",
    "design",
    "design_to_dict",
    "verify",
    "sweep",
    "simulate",
    "identify",
    "WorkbenchError",
]

if TYPE_CHECKING:  # pragma: no cover
    from workbench.errors import WorkbenchError
    from workbench.identification import identify_file as identify
    from workbench.report.jsonout import design_to_dict
    from workbench.simulation import simulate
    from workbench.spec.load import load_design, parse_design
    from workbench.sweeps import sweep
    from workbench.synthesis.pipeline import design
    from workbench.verification import verify

_LAZY = {
    "load_design": ("workbench.spec.load", "load_design"),
    "parse_design": ("workbench.spec.load", "parse_design"),
    "design": ("workbench.synthesis.pipeline", "design"),
    "design_to_dict": ("workbench.report.jsonout", "design_to_dict"),
    "verify": ("workbench.verification", "verify"),
    "sweep": ("workbench.sweeps", "sweep"),
    "simulate": ("workbench.simulation", "simulate"),
    "identify": ("workbench.identification", "identify_file"),
    "WorkbenchError": ("workbench.errors", "WorkbenchError"),
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        mod, attr = _LAZY[name]
        return getattr(importlib.import_module(mod), attr)
    raise AttributeError(f"module 'workbench' has no attribute {name!r}")
