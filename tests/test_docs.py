"""Issue 32, item 8: the reference pages are generated from the code (``python3 -m workbench.docs``) and
committed; regenerated here, they must equal the committed ones, so they cannot drift. And the docs a
newcomer walks link only to files that exist."""

from __future__ import annotations

import re

import pytest
from conftest import ROOT

from workbench import docs


@pytest.mark.parametrize("rel", sorted(docs.PAGES))
def test_the_generated_reference_is_current(rel, monkeypatch):
    monkeypatch.setenv("COLUMNS", "100")
    now = docs.PAGES[rel]()
    assert (ROOT / rel).read_text(encoding="utf-8") == now, f"{rel} is stale: run python3 -m workbench.docs"


def test_the_reference_has_every_rule():
    # every key a rule declares appears in keys.md (one way to see that the page is not empty or partial)
    from workbench.spec import schema
    from workbench.spec.rules import rules_of

    text = (ROOT / "docs/reference/keys.md").read_text(encoding="utf-8")
    for name in dir(schema):
        cls = getattr(schema, name)
        if isinstance(cls, type) and hasattr(cls, "__section__"):
            for field, r in rules_of(cls).items():
                assert f"| `{r.key or field}` |" in text, (name, field)


def test_readme_is_a_front_page_and_every_doc_link_resolves():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(readme.splitlines()) <= 200
    assert max(len(line) for line in readme.splitlines()) <= 200  # no 1,800-character table rows
    for doc in [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]:
        for target in re.findall(r"\]\(([^)#:]+)(?:#[^)]*)?\)", doc.read_text(encoding="utf-8")):
            assert (doc.parent / target).exists(), (str(doc.relative_to(ROOT)), target)
