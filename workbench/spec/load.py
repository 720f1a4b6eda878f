"""What every kind's file shares: the ``[design]`` table and names, ``--set`` overrides, the ``[[check]]`` and
``[[paper]]`` tables. Each kind parses its own tables (``workbench/kinds/<kind>/parse.py``); the load
stage (:mod:`workbench.stages.load`) finds the kind."""

from __future__ import annotations

import difflib
import re
import tomllib

import numpy as np

from workbench.errors import DesignFileError
from workbench.figures import EXCITATION_FIGURES, SCENARIO_FIGURES, SCENARIO_FLAGS  # noqa: F401  (declared once)
from workbench.spec.reader import Table, readonly
from workbench.spec.schema import (
    CheckSpec,
    Meta,
    PaperValue,
)

__all__ = [
    "read_name", "read_meta", "require_scenario", "parse_value", "apply_overrides", "NAMED_LISTS", "criterion_fits_figure",
    "no_duplicate_names", "read_check", "read_paper", "MAX_MASSES",
]  # fmt: skip

NAME_RE = re.compile(r"^[a-z0-9]+(-[a-z0-9]+)*$")
#: A design's or a scenario's name becomes a file name: at most this long.
MAX_NAME = 64
#: Lumped masses at most (Part I's arms have up to 3; the model's polynomials are of degree 2n).
MAX_MASSES = 10


def read_name(t: Table) -> str:
    """The ``name`` of a design or a scenario: lower-case words joined by single '-', ≤ MAX_NAME long."""
    name = t.string("name")
    if not NAME_RE.match(name):
        raise t.error("name", f"'{name}' is not a valid name", "lower-case letters, digits and single '-', e.g. 'feliu-two-mass'")
    if len(name) > MAX_NAME:
        raise t.error("name", f"is {len(name)} characters long", f"at most {MAX_NAME} (it names files)")
    return name


def require_scenario(spec, name: str, key: str) -> None:
    """``name`` must be one of ``spec``'s scenarios: else one line naming the nearest (exit 2)."""
    from workbench.errors import OptionError

    names = [sc.name for sc in spec.scenarios]
    if name in [x.name for x in getattr(spec, "excitations", ())]:
        raise OptionError(
            f"'{name}' is an identification experiment (no closed-loop controller to run)", key=key,
            expected="one of " + (", ".join(names) or "none declared") + "; its record is verify's scenario CSV",
        )  # fmt: skip
    if name not in names:
        near = difflib.get_close_matches(name, names, n=1)
        raise OptionError(
            f"no scenario '{name}' in {spec.path}",
            key=key,
            expected=f"did you mean '{near[0]}'?" if near else "one of " + (", ".join(names) or "none declared"),
        )


def parse_value(raw: str):
    """A ``--set`` value as TOML reads it (``1``, ``0.2``, ``[1, 2, 0, 0]``, ``true``, ``"x"``); a bare
    word that is not TOML (``adaptive``) is that string."""
    from workbench.errors import OptionError

    try:
        data = tomllib.loads(f"v = {raw}")
    except tomllib.TOMLDecodeError:
        if "\n" in raw or "\r" in raw or "=" in raw:
            raise OptionError(
                f"{raw!r} is not one TOML value", key="--set", expected="one value: a number, a list, true/false or a string"
            ) from None
        return raw
    except RecursionError:
        raise OptionError("the value is nested too deeply", key="--set", expected="a value a few levels deep") from None
    if list(data) != ["v"]:  # a newline let a second key in
        raise OptionError(
            f"{raw!r} is not one TOML value", key="--set", expected="one value: a number, a list, true/false or a string"
        )
    return data["v"]


def apply_overrides(data: dict, overrides, file: str) -> tuple:
    """Set each dotted ``key`` of ``overrides`` (a mapping or (key, value) pairs) in the file's data.

    ``scenario.NAME.key`` (and ``check.NAME.key``) address the ``[[scenario]]`` of that name; a
    table the file does not have is created (its keys are then validated like the file's). Returns
    the pairs applied, values as read."""
    from workbench.errors import OptionError

    pairs = tuple(overrides.items()) if hasattr(overrides, "items") else tuple(overrides)
    out = []
    for key, raw in pairs:
        value = parse_value(raw) if isinstance(raw, str) else raw
        parts = key.split(".")
        if len(parts) < 2 or not all(parts):
            raise OptionError(f"'{key}' is not a dotted key", key="--set", expected="TABLE.KEY=VALUE, e.g. outer.R2=1")
        node = data
        i = 0
        while i < len(parts) - 1:
            part = parts[i]
            here = node.get(part)
            if isinstance(here, list):  # an array of tables: the next part is an element's name
                if i + 1 >= len(parts) - 1:
                    raise OptionError(f"'{key}' names no [[{part}]]", key="--set", expected=f"{part}.NAME.KEY=VALUE")
                name = parts[i + 1]
                found = [t for t in here if isinstance(t, dict) and t.get("name") == name]
                if not found:
                    names = ", ".join(str(t.get("name")) for t in here if isinstance(t, dict))
                    raise OptionError(f"'{key}': {file} has no [[{part}]] named '{name}'", key="--set", expected=names or None)
                node = found[0]
                i += 2
                continue
            if here is None:
                here = node[part] = {}
            elif not isinstance(here, dict):
                raise OptionError(f"'{key}': {'.'.join(parts[: i + 1])} is not a table", key="--set")
            node = here
            i += 1
        node[parts[-1]] = value
        out.append((key, value))
    return tuple(out)


NAMED_LISTS = ("scenarios.", "identification.")


def read_check(
    t: Table, scenario_names: set[str], figures: tuple[str, ...] = SCENARIO_FIGURES, excitations: frozenset | set = frozenset()
) -> CheckSpec:
    name = t.string("name")
    quantity = t.string("quantity")
    parts = quantity.split(".")
    if parts[0] == "scenarios" and len(parts) > 2 and parts[1] in excitations:
        raise t.error(
            "quantity", f"'{parts[1]}' is an identification experiment", f"identification.{parts[1]}.{'.'.join(parts[2:])}"
        )
    if parts[0] == "identification":  # an identification experiment's figures, as a scenario's
        scenario_names, figures = set(excitations), EXCITATION_FIGURES
        parts = ["scenarios", *parts[1:]]
    if parts[0] == "scenarios":
        figure = ".".join(parts[2:])
        if len(parts) < 3:
            raise t.error(
                "quantity", f"'{quantity}' is not scenarios.<name>.<figure>", "e.g. scenarios.adaptive-54g.max_tip_error"
            )
        if parts[1] not in scenario_names:
            import difflib

            near = difflib.get_close_matches(parts[1], sorted(scenario_names), n=1)
            hint = (
                f"did you mean '{near[0]}'?"
                if near
                else f"one of: {', '.join(sorted(scenario_names)) or 'no scenarios declared'}"
            )
            raise t.error("quantity", f"names an unknown scenario '{parts[1]}'", hint)
        if figure not in figures:
            import difflib

            near = difflib.get_close_matches(figure, figures, n=1)
            raise t.error(
                "quantity",
                f"'{figure}' is not a scenario figure",
                f"did you mean '{near[0]}'?" if near else ", ".join(figures),
            )
    raw_values = t.raw("values")
    values = t.matrix("values", required=False) if raw_values is not None else None
    if values is not None and (values.ndim != 2 or values.shape[1] != 2):
        raise t.error("values", "is not a list of [re, im] pairs", "[[re, im], …]")
    ck = t.build(
        CheckSpec,
        name=name,
        quantity=quantity,
        max=t.number("max", required=False),
        min=t.number("min", required=False),
        expect=t.raw("expect"),
        min_decay=t.number("min_decay", required=False),
        min_damping=t.number("min_damping", required=False, nonnegative=True),
        max_frequency=t.number("max_frequency", required=False, positive=True),
        values=values,
        tolerance=t.number("tolerance", required=False, positive=True),
        where=t.string("where", default=""),
    )
    if parts[0] == "scenarios":  # the figures' types are known: the flags, and numbers
        criterion_fits_figure(ck, figure in SCENARIO_FLAGS, t)
    t.finish()
    return ck


def criterion_fits_figure(ck: CheckSpec, flag: bool, t: Table, poles: bool = False) -> None:
    """A check's criterion must suit its quantity: a pole region or listed poles for a list of
    poles, ``expect = true/false`` for a flag, bounds or a number for a number."""
    region = any(getattr(ck, k) is not None for k in ("min_decay", "min_damping", "max_frequency"))
    if (region or ck.values is not None) and not poles:
        what = "a flag" if flag else "a number"
        raise t.error("quantity", f"'{ck.quantity}' is {what}, not a list of poles", "max, min or expect for it")
    if poles and (ck.max is not None or ck.min is not None or ck.expect is not None):
        raise t.error(
            "quantity", f"'{ck.quantity}' is a list of poles", "a pole region (min_decay, min_damping, max_frequency) or values"
        )
    if flag and (ck.max is not None or ck.min is not None):
        raise t.error("max" if ck.max is not None else "min", f"is a bound on a flag ('{ck.quantity}')", "expect = true or false")
    if not flag and not poles and isinstance(ck.expect, bool):
        raise t.error("expect", f"is {str(ck.expect).lower()} for a number ('{ck.quantity}')", "max, min, or expect = a number")


def no_duplicate_names(checks: tuple[CheckSpec, ...], file: str) -> None:
    names = [c.name for c in checks]
    for i, nm in enumerate(names):
        if nm in names[:i]:
            raise DesignFileError(f"'{nm}' is used twice", file=file, key=f"check[{i}].name", expected="unique check names")


def read_meta(t: Table, kinds: tuple[str, ...]) -> Meta:
    """``[design]``: name, title, the ``kind`` (one of ``kinds``), source and units."""
    name = read_name(t)
    meta = Meta(
        name=name,
        title=t.string("title"),
        kind=t.string("kind", choices=kinds),
        source=t.string("source", default=""),
        units=t.string("units", default=""),
    )
    t.finish()
    return meta


def read_paper(t: Table) -> PaperValue:
    key = t.string("key")
    raw = t.raw("value", required=True)
    if isinstance(raw, list) and raw and isinstance(raw[0], list):
        value = t.matrix("value")
    elif isinstance(raw, list):
        value = t.vector("value")
    else:
        value = readonly(np.array([t.number("value")]))
    pv = PaperValue(key=key, value=value, where=t.string("where"), note=t.string("note", default=""))
    t.finish()
    return pv
