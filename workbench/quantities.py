"""The named quantities of a design and of a verify run, built from the typed records.

Each design kind's records become one nested mapping whose dotted keys are the JSON
contract's (``outer.gain``, ``plant.transfer_functions.1.gain``,
``scenarios.<name>.stable``, docs/reference/json.md, "JSON contract"): the one registry that checks
(:mod:`workbench.checks`) and the paper comparison (:mod:`workbench.paper`) look
quantities up in, and that the report serialises. Nothing here mutates a record, and
no stage adds to a mapping another stage made: each builds its own.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # types only (and a fast start: this module is imported by every command)
    from workbench.spec.schema import DesignSpec
    from workbench.synthesis.feedforward import Rational

__all__ = ["lookup", "clean", "cplx", "rational", "meta_dict", "gain_margins"]


def clean(x: Any) -> Any:
    """Make ``x`` JSON-ready: arrays → lists, complex → [re, im], non-finite → None."""
    if isinstance(x, dict):
        return {k: clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return clean(x.tolist())
    if isinstance(x, complex | np.complexfloating):
        return [clean(float(x.real)), clean(float(x.imag))]
    if isinstance(x, bool | np.bool_):
        return bool(x)
    if isinstance(x, int | np.integer):
        return int(x)
    if isinstance(x, float | np.floating):
        v = float(x)
        return v if math.isfinite(v) else None
    return x


def cplx(z: np.ndarray) -> list:
    """A list of complex numbers as [re, im] pairs (even when they are real)."""
    return [[float(np.real(v)), float(np.imag(v))] for v in np.atleast_1d(z)]


def rational(r: Rational) -> dict:
    return {"num": r.num, "den": r.den}


def meta_dict(spec: DesignSpec) -> dict:
    m = spec.meta
    d = {"name": m.name, "title": m.title, "kind": m.kind, "source": m.source, "units": m.units, "file": spec.path}
    if m.overrides:  # --set KEY=VALUE over the file: recorded with the result
        d["overrides"] = {k: v for k, v in m.overrides}
    return d


def lookup(d: Any, key: str) -> Any:
    """Follow a dotted path (``plant.transfer_functions.1.gain``) into a JSON object."""
    cur = d
    for part in key.split("."):
        if isinstance(cur, list):
            try:
                i = int(part)
                if i < 0 or not part.isdigit():  # "-1" is not the last element: indices count from 0
                    raise ValueError(part)
                cur = cur[i]
            except (ValueError, IndexError):
                raise KeyError(key) from None
        elif isinstance(cur, dict) and part in cur:
            cur = cur[part]
        else:
            raise KeyError(key)
    return cur


def gain_margins(m: dict, num) -> str:
    """A break point's gain margins said in words: how far the loop gain may rise, and fall (×0: it may
    fall to nothing, the loop stays stable: no lower limit)."""
    low = m["gain_margin_low"]
    down = "no lower limit" if not low else f"down ×{num(low, 3)}"
    return f"gain up ×{num(m['gain_margin'], 4)}, {down}"
