"""The kinds of design: each one object, registered here by its name.

A design file's ``[design] kind`` names one of them. Every command reaches what
is particular to a kind — how its file is read, how it is designed, verified,
swept, written as JSON, drawn on a page and shown as tables — through that
object (:class:`~workbench.kinds.base.DesignKind`), and never tests the kind's
name. Adding a kind is adding one folder ``workbench/kinds/<kind>/`` whose ``__init__`` defines a
:class:`~workbench.kinds.base.DesignKind` and calls :func:`register`, and listing it in ``_BUILT_IN``:
everything particular to the kind lives there (docs/explanation/architecture.md, "What a kind provides").

Owns: the registry. May import: ``workbench.errors``; the kinds' own modules import, lazily
(so ``--help`` stays fast), what their hooks call: ``workbench.plants``, ``workbench.control``,
``workbench.spec``, ``workbench.paths``, ``workbench.figures``, ``workbench.metrics``,
``workbench.analysis``, ``workbench.sim``, ``workbench.synthesis``, ``workbench.export``,
``workbench.checks``, ``workbench.quantities``, ``workbench.report``, ``workbench.cache`` (a sweep's
base design kept on disk) and the shared stage helpers in ``workbench.stages`` (one layer with the stages).
"""

from __future__ import annotations

import importlib

from workbench.kinds.base import DesignKind, SweepPlan

__all__ = ["DesignKind", "SweepPlan", "register", "get", "names", "of"]

_REGISTRY: dict[str, DesignKind] = {}
_BUILT_IN = ("workbench.kinds.flexible_arm", "workbench.kinds.manipulator")


def register(kind: DesignKind) -> DesignKind:
    """Make ``kind`` known by ``kind.name`` (a kind registers itself once, at import)."""
    if kind.name in _REGISTRY and _REGISTRY[kind.name] is not kind:
        raise ValueError(f"a design kind named {kind.name!r} is registered already")
    _REGISTRY[kind.name] = kind
    return kind


def _load() -> None:
    for module in _BUILT_IN:
        importlib.import_module(module)


def names() -> tuple[str, ...]:
    """The registered kinds' names, in registration order."""
    _load()
    return tuple(_REGISTRY)


def get(name: str) -> DesignKind:
    """The kind registered as ``name`` (a ``KeyError`` names the known ones)."""
    _load()
    try:
        return _REGISTRY[name]
    except KeyError:
        raise KeyError(f"no design kind {name!r}; known: {', '.join(_REGISTRY)}") from None


def of(obj) -> DesignKind:
    """The kind of a spec, a design result, a verify result or a result dict (``design.kind``)."""
    if isinstance(obj, dict):
        return get(obj["design"]["kind"])
    spec = getattr(obj, "spec", None) or getattr(getattr(obj, "design", None), "spec", None) or obj
    return get(spec.meta.kind)
