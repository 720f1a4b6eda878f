"""Each parameter of a design file declared once: its type, its bounds, its default.

A spec dataclass declares its parameters with :func:`rule` and is decorated with
:func:`validated`: the rules are then checked whenever the spec is built — by the
loader, by ``dataclasses.replace``, by a user in Python — so a spec cannot exist
invalid. The loader reads a table by the same rules (:meth:`Table.read
<workbench.spec.reader.Table.read>`), so the file's messages and the constructor's
are the same, and the defaults are the dataclass's own.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import MISSING, dataclass

from workbench.errors import DesignFileError
from workbench.spec.reader import HUGE, TINY  # the reader's bounds, one definition

__all__ = ["Rule", "rule", "validated", "RuleError", "violation", "rules_of"]


@dataclass(frozen=True)
class Rule:
    """What one parameter may be.

    Attributes
    ----------
    kind
        ``number``, ``integer``, ``string`` or ``boolean``.
    key
        Its key in the design file (default: the field's name).
    positive, nonnegative
        Bounds of a number.
    minimum
        The least value of an integer.
    maximum
        The largest value of a number or an integer (counts and durations have one: docs/reference/design-files.md, "Bounds").
    choices
        The strings allowed (a sequence, or a function returning one: a registry's names).
    expected
        What the message says was expected, where the default wording is not enough.
    doc
        One line: what it is, with its unit.
    unbounded
        +inf is allowed, meaning "no bound" (the default of an optional bound).
    """

    kind: str
    key: str | None = None
    positive: bool = False
    nonnegative: bool = False
    minimum: int | None = None
    maximum: float | None = None
    choices: Sequence[str] | Callable[[], Sequence[str]] | None = None
    expected: str | None = None
    doc: str = ""
    unbounded: bool = False  # +inf allowed: "no bound" (a default; a file cannot write inf)

    def allowed(self) -> Sequence[str] | None:
        return self.choices() if callable(self.choices) else self.choices


def rule(kind: str, default=MISSING, **kw):
    """A dataclass field with its :class:`Rule` (and its default, declared here once)."""
    return dataclasses.field(default=default, metadata={"rule": Rule(kind, **kw)})


def rules_of(cls) -> dict[str, Rule]:
    """The rules of a spec class's fields, by field name."""
    return {f.name: f.metadata["rule"] for f in dataclasses.fields(cls) if "rule" in f.metadata}


class RuleError(DesignFileError):
    """A spec built against its rules; ``field`` names the parameter (the loader adds the table)."""

    def __init__(self, field: str, message: str, expected: str | None = None, section: str = "") -> None:
        super().__init__(message, key=f"{section}.{field}" if section else field, expected=expected)
        self.field = field


def violation(r: Rule, v) -> tuple[str, str | None] | None:
    """What is wrong with ``v`` under ``r`` — (message, expected) — or None."""
    if r.kind in ("number", "integer"):
        if isinstance(v, bool) or not isinstance(v, int | float):
            return f"is {type(v).__name__}", "a number"
        if r.kind == "integer" and not float(v).is_integer():
            return f"{v!r} is not a whole number", r.expected or "a whole number"
        if r.unbounded and v == math.inf:
            return None
        if not math.isfinite(v):
            return f"is {v}", "a finite number"
        if abs(v) > HUGE:
            return f"{v:g} is absurdly large", f"a magnitude below {HUGE:g}"
        if r.positive and not v > 0:
            return f"{v:g} is not positive", "a value > 0"
        if r.positive and v < TINY:
            return f"{v:g} is absurdly small", f"a value of at least {TINY:g}"
        if r.nonnegative and v < 0:
            return f"{v:g} is negative", "a value >= 0"
        if r.minimum is not None and v < r.minimum:
            return f"{v} is below {r.minimum}", r.expected or "a whole number"
        if r.maximum is not None and v > r.maximum:
            return f"{v:g} is above {r.maximum:g}", f"at most {r.maximum:g}"
        return None
    if r.kind == "string":
        if not isinstance(v, str):
            return f"is {type(v).__name__}", "a string"
        allowed = r.allowed()
        if allowed is not None and v not in allowed:
            near = difflib.get_close_matches(v, list(allowed), n=1)
            return f"'{v}' is not a valid choice", f"did you mean '{near[0]}'?" if near else "one of " + ", ".join(
                map(repr, allowed)
            )
        return None
    if r.kind == "boolean":
        return None if isinstance(v, bool) else (f"is {type(v).__name__}", "true or false")
    raise ValueError(r.kind)


def validated(section: str | Callable[[object], str]):
    """Class decorator: check every :func:`rule` of the (frozen) dataclass when it is built, then
    its own ``_check()`` (rules between parameters), raising :class:`RuleError`. ``section``: the
    table the spec comes from (a function of the spec for arrays of tables, e.g. a scenario's name)."""

    def wrap(cls):
        rules = rules_of(cls)
        own = cls.__dict__.get("_check")

        init = cls.__init__

        @functools.wraps(init)
        def __init__(self, *args, **kwargs):
            init(self, *args, **kwargs)
            for name, r in rules.items():
                bad = violation(r, getattr(self, name))
                if bad is not None:
                    raise RuleError(r.key or name, *bad, section=section(self) if callable(section) else section)
            if own is not None:
                own(self)

        cls.__init__ = __init__  # dataclasses.replace builds through __init__ too
        cls.__section__ = section  # the table it is read from (the reference pages list it)
        return cls

    return wrap
