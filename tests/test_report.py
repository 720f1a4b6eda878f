"""HTML reports (issue 5): structure, escaping, offline, a real browser."""

from __future__ import annotations

import re

import pytest
from conftest import CHROMIUM, DESIGNS, SHIPPED, page_problems


def test_every_check_and_figure_is_on_the_page(reports):
    import json

    for path in SHIPPED:
        name = path.stem
        page = (reports / name / "index.html").read_text()
        d = json.loads((reports / name / "verify.json").read_text())
        assert d["report"].endswith(f"{name}/index.html")
        for c in d["checks"]:
            assert (
                c["name"]
                .replace("&", "&amp;")
                .replace("<", "&lt;")
                .replace(">", "&gt;")
                .replace('"', "&quot;")
                .replace("'", "&#x27;")
                in page
            )
        assert "Paper vs computed" in page and "workbench 0." in page
        if d["design"]["kind"] == "manipulator":
            # Figs. 5/9 (deviation), 6 (trajectories), 7 (v, k), 8 (torques), the speed/unit study
            for fid in ("dev-free", "dev-load", "traj3d", "traj-frame", "study"):
                assert f'id="{fid}"' in page
            for k, s in enumerate(d["scenarios"]):
                assert f'id="m{k}-T"' in page
                assert (f'id="m{k}-v"' in page) == (s["law"] != "fixed")
            continue
        for fid in ("pz", "bode-mag", "bode-phase"):
            assert f'id="{fid}"' in page
        if d.get("inner"):
            assert 'id="inner-step"' in page and 'id="inner-current"' in page
        for k, s in enumerate(d["scenarios"]):
            for part in ("tip", "motor", "cur"):
                assert f'id="s{k}-{part}"' in page
            # the estimate is drawn where one tunes the controller (a nominal row shows "—")
            assert (f'id="s{k}-est"' in page) == (s["controller"] == "adaptive")
        if d.get("loop"):
            for fid in ("loop-sens", "loop-z"):
                assert f'id="{fid}"' in page
    two = (reports / "feliu-two-mass" / "index.html").read_text()
    assert 'id="fig15"' in two and 'id="fig16"' in two
    index = (reports / "index.html").read_text()
    for path in SHIPPED:
        assert f'href="{path.stem}/index.html"' in index


def test_offline(reports):
    for page in [reports / "index.html", *reports.glob("*/index.html")]:
        text = page.read_text()
        assert not re.search(r'<(script|link|img)\b[^>]*\b(src|href)\s*=\s*["\']?(https?:)?//', text, re.I), page
    assert (reports / "assets" / "plotly.min.js").stat().st_size > 1_000_000


def test_design_text_is_escaped(cli, tmp_path):
    f = tmp_path / "x.toml"
    f.write_text(
        (DESIGNS / "three-mass-arm.toml")
        .read_text()
        .replace('title = "Three-mass flexible arm from geometry (SI)"', 'title = "<script>alert(1)</script>"')
    )
    r = cli("verify", f)
    assert r.code == 0, r.err
    page = (tmp_path / "reports" / "three-mass-arm" / "index.html").read_text()
    assert "<script>alert(1)</script>" not in page
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in page
    assert "<script>alert(1)" not in (tmp_path / "reports" / "index.html").read_text()


def test_no_report(cli, tmp_path):
    r = cli("verify", DESIGNS / "three-mass-arm.toml", "--no-report", "--json")
    assert r.code == 0
    assert not (tmp_path / "reports" / "three-mass-arm" / "index.html").exists()


@pytest.mark.skipif(CHROMIUM is None, reason="no Chromium here: .ci/run installs Debian's chromium; install it to run this test")
@pytest.mark.parametrize("name", [p.stem for p in SHIPPED])
def test_page_renders_in_headless_chromium(reports, tmp_path, name):
    # Every shipped page in Chromium at 1280 px: no console error, a screenshot that is not blank, and
    # (issue 20, item 9) in the page itself: no tick label or axis title outside its figure (plotly's
    # automargin) and every axis title with its unit (CLIP_CHECK, run after the figures are drawn).
    assert page_problems(reports / name / "index.html", reports / "assets", tmp_path) == []
