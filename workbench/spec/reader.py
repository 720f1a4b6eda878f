"""Typed, validated access to one TOML table.

A :class:`Table` wraps a parsed TOML table with its dotted path and hands out
values of a declared type and shape, raising :class:`DesignFileError` with the
file, the key, what is wrong and what was expected. ``finish()`` rejects keys
that were never read and suggests the nearest valid one for a typo.
"""

from __future__ import annotations

import difflib
import json
import math
import re
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from workbench.arrays import readonly  # noqa: F401  (the readers build read-only arrays; re-exported)
from workbench.errors import DesignFileError

__all__ = ["Table", "HUGE", "TINY", "MAX_DEPTH", "readonly"]

#: Magnitudes past this are rejected as input: no physical parameter of an arm in
#: any unit system comes near it, and squaring it inside a Riccati solve overflows.
HUGE = 1e12
#: A positive parameter below this is rejected too (1e-300 kg of tip mass makes the
#: mass matrix singular in floating point; no unit system needs it).
TINY = 1e-12
#: TOML nested deeper than this is not a design file (tomllib recurses per level).
MAX_DEPTH = 64


def _type_name(v: Any) -> str:
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, int | float):
        return "a number"
    if isinstance(v, str):
        return "a string"
    if isinstance(v, list):
        return "a list"
    if isinstance(v, dict):
        return "a table"
    return type(v).__name__


def element_path(array: str, name, index: int) -> str:
    """How errors name an element of an array of tables: by its ``name`` as the file writes it
    (``scenario.adaptive-54g``, ``check["LQR poles within 1 %"]``), by its index when it has none."""
    if isinstance(name, str) and name:
        return f"{array}.{name}" if re.fullmatch(r"[A-Za-z0-9_-]+", name) else f"{array}[{json.dumps(name, ensure_ascii=False)}]"
    return f"{array}[{index}]"


class Table:
    """One table of a design file, read key by key.

    Parameters
    ----------
    data
        The parsed TOML table.
    path
        Its dotted path in the file (``"arm"``, ``"scenario.adaptive-54g"``).
    file
        The file's path, for messages.
    """

    def __init__(self, data: dict[str, Any], path: str, file: str) -> None:
        if not isinstance(data, dict):
            raise DesignFileError(f"is {_type_name(data)}", file=file, key=path, expected="a table")
        self.data = data
        self.path = path
        self.file = file
        self._read: set[str] = set()

    # -- plumbing ---------------------------------------------------------------
    def key(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    def error(self, name: str, message: str, expected: str | None = None) -> DesignFileError:
        return DesignFileError(message, file=self.file, key=self.key(name), expected=expected)

    def has(self, name: str) -> bool:
        return name in self.data

    def _get(self, name: str, required: bool) -> Any:
        self._read.add(name)
        if name not in self.data:
            if required:
                others = [k for k in self.data if k not in self._read]
                case = [k for k in others if k.lower() == name.lower()]
                if case:
                    raise self.error(name, "is missing", f"found '{case[0]}': keys are case-sensitive, write '{name}'")
                near = difflib.get_close_matches(name, others, n=1, cutoff=0.7)
                raise self.error(name, "is missing", f"found '{near[0]}': a typo for '{name}'?" if near else None)
            return None
        return self.data[name]

    def finish(self, also_allowed: Iterable[str] = ()) -> None:
        """Reject every key that was not read, suggesting the nearest valid key."""
        valid = sorted(self._read | set(also_allowed))
        for k in self.data:
            if k not in self._read and k not in also_allowed:
                near = difflib.get_close_matches(k, valid, n=1, cutoff=0.6)
                hint = f"did you mean '{near[0]}'?" if near else f"one of: {', '.join(valid)}"
                raise self.error(k, "unknown key", hint)

    # -- scalars ----------------------------------------------------------------
    def _check_number(self, name: str, v: Any, where: str = "") -> float:
        label = name + where
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self.error(label, f"is {_type_name(v)}", "a number")
        x = float(v)
        if not math.isfinite(x):
            raise self.error(label, f"is {v}", "a finite number")
        if abs(x) > HUGE:
            raise self.error(label, f"{v:g} is absurdly large", f"a magnitude below {HUGE:g}")
        return x

    def _check_sign(self, name: str, x: float, positive: bool, nonnegative: bool) -> None:
        if positive and not x > 0:
            raise self.error(name, f"{x:g} is not positive", "a value > 0")
        if positive and x < TINY:
            raise self.error(name, f"{x:g} is absurdly small", f"a value of at least {TINY:g}")
        if nonnegative and x < 0:
            raise self.error(name, f"{x:g} is negative", "a value >= 0")

    def number(
        self,
        name: str,
        *,
        default: float | None = None,
        required: bool = True,
        positive: bool = False,
        nonnegative: bool = False,
        maximum: float | None = None,
    ) -> float | None:
        v = self._get(name, required and default is None)
        if v is None:
            return default
        x = self._check_number(name, v)
        self._check_sign(name, x, positive, nonnegative)
        if maximum is not None and x > maximum:
            raise self.error(name, f"{x:g} is above {maximum:g}", f"at most {maximum:g}")
        return x

    def integer(
        self,
        name: str,
        *,
        default: int | None = None,
        minimum: int | None = None,
        maximum: int | None = None,
        expected: str = "a whole number",
    ) -> int | None:
        v = self._get(name, default is None)
        if v is None:
            return default
        if isinstance(v, bool) or not isinstance(v, int):
            if isinstance(v, float) and v.is_integer():
                v = int(v)
            else:
                raise self.error(name, f"{v!r} is not a whole number", expected)
        if minimum is not None and v < minimum:
            raise self.error(name, f"{v} is below {minimum}", expected)
        if maximum is not None and v > maximum:
            raise self.error(name, f"{v} is above {maximum}", f"at most {maximum}")
        return int(v)

    def string(
        self,
        name: str,
        *,
        default: str | None = None,
        choices: Sequence[str] | None = None,
        required: bool = True,
    ) -> str | None:
        v = self._get(name, required and default is None)
        if v is None:
            return default
        if not isinstance(v, str):
            raise self.error(name, f"is {_type_name(v)}", "a string")
        if choices is not None and v not in choices:
            near = difflib.get_close_matches(v, list(choices), n=1)
            hint = f"did you mean '{near[0]}'?" if near else "one of " + ", ".join(map(repr, choices))
            raise self.error(name, f"'{v}' is not a valid choice", hint)
        return v

    def boolean(self, name: str, *, default: bool) -> bool:
        v = self._get(name, False)
        if v is None:
            return default
        if not isinstance(v, bool):
            raise self.error(name, f"is {_type_name(v)}", "true or false")
        return v

    # -- arrays -----------------------------------------------------------------
    def vector(
        self,
        name: str,
        *,
        length: int | None = None,
        positive: bool = False,
        nonnegative: bool = False,
        required: bool = True,
        min_length: int = 1,
    ) -> np.ndarray | None:
        v = self._get(name, required)
        if v is None:
            return None
        if not isinstance(v, list):
            raise self.error(name, f"is {_type_name(v)}", "a list of numbers")
        if length is not None and len(v) != length:
            raise self.error(name, f"has {len(v)} entries", f"{length}")
        if len(v) < min_length:
            raise self.error(name, f"has {len(v)} entries", f"at least {min_length}")
        out = []
        for i, item in enumerate(v):
            x = self._check_number(name, item, f"[{i}]")
            self._check_sign(f"{name}[{i}]", x, positive, nonnegative)
            out.append(x)
        return readonly(np.array(out))

    def matrix(self, name: str, *, shape: tuple[int, int] | None = None, required: bool = True) -> np.ndarray | None:
        v = self._get(name, required)
        if v is None:
            return None
        if not isinstance(v, list) or not v or not all(isinstance(r, list) for r in v):
            raise self.error(name, f"is {_type_name(v)}", "a matrix: a list of rows, each a list of numbers")
        cols = len(v[0])
        for i, row in enumerate(v):
            if len(row) != cols:
                raise self.error(f"{name}[{i}]", f"has {len(row)} entries while row 0 has {cols}", "rows of equal length")
        rows = [[self._check_number(name, x, f"[{i}][{j}]") for j, x in enumerate(r)] for i, r in enumerate(v)]
        a = np.array(rows, dtype=float)
        if shape is not None and a.shape != shape:
            raise self.error(name, f"is {a.shape[0]}x{a.shape[1]}", f"{shape[0]}x{shape[1]}")
        return readonly(a)

    # -- specs declared by rules (workbench.spec.rules) -------------------------------
    def read(self, cls, *, defaults: dict[str, Any] | None = None, skip: Iterable[str] = ()) -> dict[str, Any]:
        """The parameters of spec class ``cls`` that carry a rule, read by those rules: each by its
        file key, with the field's default (or ``defaults[name]``, a default that depends on
        other tables); a parameter without either is required."""
        import dataclasses

        from workbench.spec.rules import rules_of

        defaults = defaults or {}
        fields = {f.name: f for f in dataclasses.fields(cls)}
        out: dict[str, Any] = {}
        for name, r in rules_of(cls).items():
            if name in skip:
                continue
            key = r.key or name
            has_default = name in defaults or fields[name].default is not dataclasses.MISSING
            default = defaults[name] if name in defaults else (fields[name].default if has_default else None)
            if r.kind == "number":
                out[name] = self.number(
                    key,
                    default=default,
                    required=not has_default,
                    positive=r.positive,
                    nonnegative=r.nonnegative,
                    maximum=r.maximum,
                )
            elif r.kind == "integer":
                out[name] = self.integer(
                    key, default=default, minimum=r.minimum, maximum=r.maximum, expected=r.expected or "a whole number"
                )
            elif r.kind == "string":
                out[name] = self.string(key, default=default, choices=r.allowed(), required=not has_default)
            else:
                out[name] = self.boolean(key, default=default)
        return out

    def build(self, cls, **values: Any):
        """``cls(**values)``, its rule errors reported at this table's key and file."""
        from workbench.spec.rules import RuleError

        try:
            return cls(**values)
        except RuleError as exc:
            # a sub-table reports at its own key; the whole file's spec at the rule's full key
            raise self.error(exc.field if self.path else exc.key, exc.message, exc.expected) from None

    def whole(self, cls):
        """A spec whose parameters all carry rules: read by them, built, and the table finished
        (an unknown key in it is an error)."""
        spec = self.build(cls, **self.read(cls))
        self.finish()
        return spec

    def raw(self, name: str, *, required: bool = False) -> Any:
        return self._get(name, required)

    def table(self, name: str, *, required: bool = True) -> Table | None:
        v = self._get(name, required)
        if v is None:
            return None
        if not isinstance(v, dict):
            raise self.error(name, f"is {_type_name(v)}", "a table")
        return Table(v, self.key(name), self.file)

    def tables(self, name: str) -> list[Table]:
        """An array of tables (``[[scenario]]``); empty when absent."""
        v = self._get(name, False)
        if v is None:
            return []
        if not isinstance(v, list) or not all(isinstance(t, dict) for t in v):
            raise self.error(name, f"is {_type_name(v)}", f"an array of tables ([[{name}]])")
        return [Table(t, element_path(self.key(name), t.get("name"), i), self.file) for i, t in enumerate(v)]
