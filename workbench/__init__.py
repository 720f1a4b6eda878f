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
    from workbench.report.jsonout import design_to_dict
    from workbench.stages.design import design
    from workbench.stages.identify import identify_file as identify
    from workbench.stages.load import load_design, parse_design
    from workbench.stages.simulate import simulate
    from workbench.stages.sweep import sweep
    from workbench.stages.verify import verify

_LAZY = {
    "load_design": ("workbench.stages.load", "load_design"),
    "parse_design": ("workbench.stages.load", "parse_design"),
    "design": ("workbench.stages.design", "design"),
    "design_to_dict": ("workbench.report.jsonout", "design_to_dict"),
    "verify": ("workbench.stages.verify", "verify"),
    "sweep": ("workbench.stages.sweep", "sweep"),
    "simulate": ("workbench.stages.simulate", "simulate"),
    "identify": ("workbench.stages.identify", "identify_file"),
    "WorkbenchError": ("workbench.errors", "WorkbenchError"),
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        mod, attr = _LAZY[name]
        return getattr(importlib.import_module(mod), attr)
    raise AttributeError(f"module 'workbench' has no attribute {name!r}")
