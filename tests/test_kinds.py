"""Issue 32, item 1: a kind is one folder, and a kind that leaves a hook out refuses cleanly."""

from __future__ import annotations

from pathlib import Path

import pytest

import workbench.kinds as kinds
from workbench.errors import OptionError
from workbench.kinds.base import DesignKind


class Bare(DesignKind):
    name = "bare"


@pytest.mark.parametrize(
    ("call", "key"),
    [
        (lambda k: k.sweep_plan(None, None), "--scenario"),
        (lambda k: k.export_sources(None, "p", "double", ""), "export"),
        (lambda k: k.simulate(None, "s"), "simulate"),
        (lambda k: k.template(), "KIND"),
    ],
)
def test_a_kind_without_a_hook_refuses_in_one_line(call, key):
    with pytest.raises(OptionError) as exc:
        call(Bare())
    assert str(exc.value).count("\n") == 0 and "a bare design has no" in str(exc.value) and exc.value.key == key


def test_a_kind_without_an_export_says_so_before_verifying():
    assert Bare().export_refusal(None) == "this kind of design has no export"
    assert "a bare design has none" in Bare().sil_refusal(None)
    assert kinds.get("flexible-arm").sil_refusal(type("S", (), {"scenarios": ()})()) is not None  # no scenario: no SIL


def test_a_kind_without_tables_says_where_its_figures_are():
    import io

    from rich.console import Console

    buf = io.StringIO()
    Bare().design_tables(Console(file=buf, width=100), {})
    Bare().scenario_tables(Console(file=buf, width=100), {})
    assert buf.getvalue().splitlines() == [
        "a bare design has no terminal tables: its figures are in --json",
        "a bare design has no scenario tables: its figures are in --json",
    ]


def test_each_built_in_kind_is_one_folder_with_what_it_provides():
    root = Path(kinds.__file__).parent
    for name in kinds.names():
        folder = root / name.replace("-", "_")
        assert (folder / "__init__.py").is_file(), folder
        have = {p.stem for p in folder.iterdir() if p.suffix in (".py", ".toml")}
        assert {"parse", "quantities", "verify", "sweep", "simulate", "page", "tables", "template"} <= have, (name, sorted(have))
        assert isinstance(kinds.get(name), DesignKind)
