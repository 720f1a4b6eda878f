"""The paper comparison: every ``[[paper]]`` value of a design file beside the computed one.

A stage of its own (after the design, before any report): it reads the design's named
quantities (:mod:`workbench.quantities`) and returns :class:`PaperRow` records, which
``design``/``verify`` carry and the JSON, the tables and the page only show.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from workbench.quantities import clean, lookup

__all__ = ["PaperRow", "compare_with_paper"]


@dataclass(frozen=True)
class PaperRow:
    """One printed number beside the computed one (``rel_diff``: max relative difference)."""

    key: str
    where: str
    paper: Any
    note: str
    computed: Any = None
    rel_diff: float | None = None
    error: str | None = None

    def to_dict(self) -> dict:
        d = {"key": self.key, "where": self.where, "paper": self.paper, "note": self.note,
             "computed": self.computed, "rel_diff": self.rel_diff}  # fmt: skip
        if self.error is not None:
            d["error"] = self.error
        return d


def _sorted_rows(a: np.ndarray) -> np.ndarray:
    if a.ndim == 2 and a.shape[1] == 2:
        return a[np.lexsort((np.round(a[:, 1], 6), np.round(a[:, 0], 6)))]
    return a


def compare_with_paper(d, paper) -> tuple[PaperRow, ...]:
    """Each ``[[paper]]`` value beside the computed one, with the relative difference.

    Lists of [re, im] pairs (poles, zeros) are compared after sorting both sides;
    the relative difference is max |computed − paper| / |paper| over the entries
    (absolute where the paper's entry is 0).
    """
    rows = []
    for pv in paper:
        row: dict[str, Any] = {"key": pv.key, "where": pv.where, "paper": clean(pv.value), "note": pv.note}
        try:
            computed = lookup(d, pv.key)
        except KeyError:
            rows.append(PaperRow(**row, error="no such result"))
            continue
        c = np.atleast_1d(np.array(computed, dtype=float))
        ref = np.array(pv.value, dtype=float)
        if ref.ndim == 1 and ref.size == 1 and c.ndim == 1 and c.size == 1:
            ref = ref.reshape(c.shape)
        if c.shape != ref.shape:
            rows.append(PaperRow(**row, computed=clean(computed), error=f"shape {list(c.shape)} vs paper {list(ref.shape)}"))
            continue
        c, ref = _sorted_rows(c), _sorted_rows(ref)
        if c.ndim == 2 and c.shape[1] == 2:
            diff = np.hypot(*(c - ref).T)
            mag = np.hypot(*ref.T)
        else:
            diff = np.abs(c - ref).ravel()
            mag = np.abs(ref).ravel()
        rel = np.where(mag > 0, diff / np.where(mag > 0, mag, 1), diff)
        rows.append(PaperRow(**row, computed=clean(c if c.size > 1 else c.ravel()[0]), rel_diff=float(np.max(rel))))
    return tuple(rows)
