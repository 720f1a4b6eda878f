"""Array helpers every layer may use (issue 32: the lowest layer, beside ``workbench.errors``)."""

from __future__ import annotations

import numpy as np

__all__ = ["readonly"]


def readonly(a) -> np.ndarray:
    """Return ``a`` as a float array that cannot be written to (specs and records are immutable)."""
    out = np.array(a, dtype=float)
    out.setflags(write=False)
    return out
