"""Issue 32: the packages' layering, checked — each package imports only its own layer and those below
(its ``May import`` line), so that orchestration cannot drift back among the algorithms.

Every import of a ``workbench`` module counts, at module level or inside a function (a lazy import is
still a dependency); only imports under ``if TYPE_CHECKING:`` (annotations) do not. Each package's
docstring names what it may import; the test also checks that the docstring's list is the layer's.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent / "workbench"

#: Bottom to top. A package may import the packages of its own layer and of every layer below.
LAYERS: list[set[str]] = [
    {"errors", "arrays", "polynomials", "metrics", "figures", "paths", "native", "cache"},
    {"plants"},
    {"control"},
    {"spec"},
    {"analysis"},
    {"sim"},
    {"synthesis"},
    {"export", "identification"},
    {"paper", "checks", "quantities"},
    {"report", "templates"},
    # the orchestration: the stages dispatch through the kinds' registry, and a kind's hooks call its
    # stage functions (verify_<kind>, its sweep runner) — one layer until each kind has its own folder
    {"kinds", "stages", "sil"},
    {"cli", "__main__", "__init__", "docs"},
]
LEVEL = {p: i for i, layer in enumerate(LAYERS) for p in layer}


def _package(path: Path) -> str:
    rel = path.relative_to(ROOT)
    return rel.parts[0].removesuffix(".py")


def _type_checking_lines(tree: ast.AST) -> set[int]:
    lines: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for sub in node.body:
                lines.update(range(sub.lineno, (sub.end_lineno or sub.lineno) + 1))
    return lines


def imports_of(path: Path) -> list[tuple[int, str]]:
    """(line, imported workbench package) for every runtime import in ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skip = _type_checking_lines(tree)
    out = []
    for node in ast.walk(tree):
        if getattr(node, "lineno", None) in skip:
            continue
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if node.module == "workbench":
                out += [(node.lineno, a.name) for a in node.names]
            elif node.module.startswith("workbench."):
                out.append((node.lineno, node.module.split(".")[1]))
        elif isinstance(node, ast.Import):
            out += [(node.lineno, a.name.split(".")[1]) for a in node.names if a.name.startswith("workbench.")]
    return out


MODULES = sorted(p for p in ROOT.rglob("*.py") if "__pycache__" not in p.parts)


def test_every_package_has_a_layer():
    missing = {_package(p) for p in MODULES} - set(LEVEL)
    assert not missing, f"packages without a layer in tests/test_layers.py: {sorted(missing)}"


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_module_imports_a_layer_above_its_own(path):
    own = _package(path)
    bad = [
        f"{path.relative_to(ROOT.parent)}:{line} imports workbench.{dst} (layer {LEVEL.get(dst)} > {LEVEL[own]})"
        for line, dst in imports_of(path)
        if dst != own and dst != "__version__" and LEVEL.get(dst, -1) > LEVEL[own]
    ]
    assert not bad, "\n".join(bad)


def _may_import(pkg: str) -> set[str] | None:
    """The ``workbench.X`` names in the package docstring's "May import" sentence (None: no such line)."""
    init = ROOT / pkg / "__init__.py"
    if not init.is_file():
        return None
    doc = ast.get_docstring(ast.parse(init.read_text(encoding="utf-8"))) or ""
    m = re.search(r"May import:?(.*?)(?:\.\s|\.$|$)", doc.replace("\n", " "), flags=re.S)
    if not m:
        return None
    return set(re.findall(r"``workbench\.(\w+)``", m.group(1)))


@pytest.mark.parametrize("pkg", sorted(p.name for p in ROOT.iterdir() if (p / "__init__.py").is_file()))
def test_the_docstring_says_what_the_layer_allows(pkg):
    # What a package's docstring says it may import is below or beside it (the line cannot promise more
    # than the layering allows), and every package it does import is named there.
    said = _may_import(pkg)
    if said is None or pkg == "cli":  # the CLI "may import anything of the library"
        pytest.skip(f"workbench.{pkg} states no 'May import' line")
    above = sorted(p for p in said if LEVEL.get(p, -1) > LEVEL[pkg])
    assert not above, f"workbench.{pkg}'s docstring allows packages above it: {above}"
    used = {dst for p in MODULES if _package(p) == pkg for _, dst in imports_of(p)} - {pkg, "__version__"}
    unsaid = sorted(used - said)
    assert not unsaid, f"workbench.{pkg} imports {unsaid}, which its 'May import' line does not name"


def test_the_engine_produces_the_declared_figures_and_no_others(reports):
    # workbench.figures is the one list: every shipped design's scenarios carry each declared figure
    # (optional ones where the design has them), and no figure-like number that is not declared.
    import json

    from conftest import SHIPPED

    from workbench.figures import ARM_LOOP_FIGURES, ARM_RUN_FIGURES, MANIPULATOR_FIGURES

    described = {"name", "payload", "controller", "experiment", "estimator", "retune", "residual_window", "phases", "moves", "loop",
                 "law", "load", "load_in_gravity", "load_time", "length_unit", "baseline"}  # fmt: skip
    for path in SHIPPED:
        d = json.loads((reports / path.stem / "verify.json").read_text())
        manip = "mrac" in d
        declared = set(MANIPULATOR_FIGURES) if manip else {f.name for f in ARM_RUN_FIGURES}
        needed = declared - ({f.name for f in ARM_RUN_FIGURES if f.optional} if not manip else set())
        for sc in d["scenarios"]:
            assert needed <= set(sc), (path.stem, sc["name"], sorted(needed - set(sc)))
            assert set(sc) - described <= declared, (path.stem, sc["name"], sorted(set(sc) - described - declared))
            if "loop" in sc:
                assert {f"loop.{k}" for k in sc["loop"]} >= {f.name for f in ARM_LOOP_FIGURES}
