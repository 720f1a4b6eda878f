"""Loading a design file: read it, find its kind (the registry of :mod:`workbench.kinds`), and let the
kind parse and check it (``workbench.load_design``)."""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path

from workbench import kinds
from workbench.errors import DesignFileError
from workbench.spec.load import apply_overrides, read_meta
from workbench.spec.reader import Table
from workbench.spec.rules import RuleError
from workbench.spec.schema import DesignSpec, ManipulatorDesignSpec

__all__ = ["load_design", "parse_design"]


def load_design(path: str | Path, overrides=None) -> DesignSpec | ManipulatorDesignSpec:
    """Read and validate a design file, with optional ``--set`` overrides (:func:`apply_overrides`).

    Parameters
    ----------
    path
        A TOML design file (see docs/reference/design-files.md, "Design files").

    Returns
    -------
    DesignSpec
        The frozen, validated design.

    Raises
    ------
    DesignFileError
        The file cannot be read, is not TOML, or does not fit the schema.
    DesignError
        The arm it describes is physically impossible (e.g. no restoring force).
    """
    from workbench.spec.files import DESIGN_BYTES, read_text_checked

    text = read_text_checked(path, DESIGN_BYTES, DesignFileError)
    return parse_design(text, str(path), overrides)


def parse_design(text: str, file: str = "<string>", overrides=None) -> DesignSpec | ManipulatorDesignSpec:
    """Validate the text of a design file (see :func:`load_design`); ``overrides``: ``--set`` values
    (:func:`apply_overrides`), validated exactly as the file's and recorded in ``meta.overrides``."""
    text = text.removeprefix("\ufeff")  # a UTF-8 byte-order mark, as some editors write
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        # tomllib's message ends with "(at line L, column C)".
        raise DesignFileError(f"not valid TOML: {exc}", file=file) from None
    except RecursionError:
        raise DesignFileError(
            "is nested too deeply to be a design file", file=file, expected="tables and arrays a few levels deep"
        ) from None
    applied = apply_overrides(data, overrides, file) if overrides else ()
    root = Table(data, "", file)
    names = kinds.names()
    kind = Table(data.get("design", {}), "design", file).string("kind", choices=names) if "design" in data else names[0]
    k = kinds.get(kind)
    root.finish(also_allowed=k.top_level)  # unknown tables first: a typo'd [armm] is not "arm is missing"
    root._read.clear()
    try:
        meta = read_meta(root.table("design"), names)
        if applied:
            meta = dataclasses.replace(meta, overrides=applied)
        return k.parse(root, meta, file)
    except RuleError as exc:  # a rule checked where a spec is built, reported against the file
        raise exc.with_file(file) from None
