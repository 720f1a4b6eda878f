"""``workbench compare``: two designs' key figures side by side (each kind names its own)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Comparison", "compare"]


@dataclass(frozen=True)
class Comparison:
    """Rows (label, key, value of A, value of B, largest relative change) of two designs of one kind;
    with ``--verify``, ``behaviour``: (scenario, label, figure, A, B, change) for each scenario both have."""

    a: str
    b: str
    rows: tuple
    behaviour: tuple | None = None  # None: not verified

    def to_dict(self) -> dict:
        row = lambda r: {"label": r[0], "key": r[1], "a": r[2], "b": r[3], "relative_change": r[4]}  # noqa: E731
        out = {"a": self.a, "b": self.b, "rows": [row(r) for r in self.rows]}
        if self.behaviour is not None:
            out["behaviour"] = [{"scenario": r[0], **row(r[1:])} for r in self.behaviour]
        return out


def _flat(v) -> np.ndarray | None:
    try:
        x = np.asarray(v, dtype=float).ravel()
    except (TypeError, ValueError):
        return None
    return x


def _change(a, b) -> float | None:
    """max |b − a| / max(|a|, tiny) over the entries (None when the shapes differ or a value is missing)."""
    x, y = _flat(a), _flat(b)
    if x is None or y is None or x.shape != y.shape or x.size == 0:
        return None
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        return None
    return float(np.max(np.abs(y - x)) / max(float(np.max(np.abs(x))), 1e-300))


def compare(spec_a, spec_b, *, optimise: bool | None = False, progress=None, verify: bool = False) -> Comparison:
    """Design both (without the inner-loop optimisation unless asked) and put their key figures side by side.

    Parameters
    ----------
    spec_a, spec_b
        Two validated designs of the same kind.
    progress
        Optional ``progress(stage, fraction)``.
    verify
        Also simulate both (``workbench verify``'s scenarios, without the checks' verdicts) and put each
        scenario both files have side by side (the kind's ``behaviour_figures``).
    """
    from workbench import kinds
    from workbench.errors import OptionError
    from workbench.quantities import lookup
    from workbench.stages.design import design

    ka, kb = kinds.of(spec_a), kinds.of(spec_b)
    if ka.name != kb.name:
        raise OptionError(
            f"{spec_a.path} is a {ka.name}, {spec_b.path} a {kb.name}", key="compare", expected="two designs of one kind"
        )
    if progress:
        progress("design A", 0.0)
    da = design(spec_a, optimise=optimise).quantities
    if progress:
        progress("design B", 0.5)
    db = design(spec_b, optimise=optimise).quantities
    rows = []
    for label, key in ka.key_figures:
        try:
            va = lookup(da, key)
        except KeyError:
            va = None
        try:
            vb = lookup(db, key)
        except KeyError:
            vb = None
        if va is None and vb is None:
            continue
        rows.append((label, key, va, vb, _change(va, vb)))
    behaviour = None
    if verify:
        from workbench.stages.verify import verify as run_verify

        qa = run_verify(spec_a, optimise=optimise).quantities
        if progress:
            progress("verify A", 1.0)
        qb = run_verify(spec_b, optimise=optimise).quantities
        if progress:
            progress("verify B", 1.0)
        names_b = {sc.name for sc in spec_b.scenarios}
        behaviour = []
        for sc in spec_a.scenarios:
            if sc.name not in names_b:
                continue
            for label, fig in ka.behaviour_figures:
                va, vb = _figure(qa, sc.name, fig, lookup), _figure(qb, sc.name, fig, lookup)
                behaviour.append((sc.name, label, fig, va, vb, _change(va, vb)))
        behaviour = tuple(behaviour)
    return Comparison(spec_a.path, spec_b.path, tuple(rows), behaviour)


def _figure(q, scenario: str, figure: str, lookup):
    """A scenario's figure from a verify's quantities (a list of the scenarios' figures, by name)."""
    s = next((x for x in q.get("scenarios", ()) if x.get("name") == scenario), None)
    try:
        return None if s is None else lookup(s, figure)
    except KeyError:
        return None
