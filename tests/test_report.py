"""HTML reports (issue 5): structure, escaping, offline, a real browser."""

from __future__ import annotations

import os
import re
import shutil
import subprocess

import pytest
from conftest import DESIGNS, SHIPPED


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


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.mark.skipif(CHROMIUM is None, reason="no Chromium here: .ci/run installs Debian's chromium; install it to run this test")
@pytest.mark.parametrize("name", [p.stem for p in SHIPPED])
def test_page_renders_in_headless_chromium(reports, tmp_path, name):
    # Every shipped page in Chromium at 1280 px: no console error, a screenshot that is not blank, and
    # (issue 20, item 9) in the page itself: no tick label or axis title outside its figure (plotly's
    # automargin) and every axis title with its unit (CLIP_CHECK, run after the figures are drawn).
    import json

    from PIL import Image

    shutil.copytree(reports / "assets", tmp_path / "assets")
    folder = tmp_path / name
    folder.mkdir()
    (folder / "index.html").write_text((reports / name / "index.html").read_text().replace("</body>", CLIP_CHECK + "</body>"))
    shot = tmp_path / "shot.png"
    p = subprocess.run(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         f"--user-data-dir={tmp_path / 'profile'}", "--enable-logging=stderr", "--v=0", "--window-size=1280,1600",
         "--virtual-time-budget=20000", f"--screenshot={shot}", "--dump-dom", (folder / "index.html").as_uri()],
        capture_output=True, text=True, timeout=180, env=dict(os.environ, HOME=str(tmp_path)),
    )  # fmt: skip
    console_errors = [ln for ln in p.stderr.splitlines() if "CONSOLE" in ln and ("Uncaught" in ln or "Error" in ln)]
    assert console_errors == [], console_errors
    img = Image.open(shot).convert("L")
    lo, hi = img.getextrema()
    assert hi - lo > 50  # not blank: text and plots
    small = img.resize((120, 160))
    colours = len(set(small.get_flattened_data() if hasattr(small, "get_flattened_data") else small.getdata()))
    assert colours > 10
    m = re.search(r"<title>CHECK:(.*?)</title>", p.stdout, re.S)
    assert m, p.stderr[-2000:]
    assert json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&")) == []


CLIP_CHECK = r"""<script>
window.addEventListener('load', function () { setTimeout(function () {
  var bad = [];
  document.querySelectorAll('.js-plotly-plot').forEach(function (gd) {
    var box = gd.getBoundingClientRect(), fl = gd._fullLayout;
    var flat = gd.data.every(function (t) { return !/3d$/.test(t.type); });
    Object.keys(fl).forEach(function (k) {
      var ax = fl[k];
      if (flat && /^[xy]axis\d*$/.test(k) && ax && ax.visible !== false) {
        var t = (ax.title && ax.title.text) || '';
        if (!/\(.+\)/.test(t)) bad.push(gd.id + ' ' + k + ' has no unit: "' + t + '"');
      }
    });
    if (!flat) ['xaxis', 'yaxis', 'zaxis'].forEach(function (k) {
      var t = fl.scene[k].title.text || '';
      if (!/\(.+\)/.test(t)) bad.push(gd.id + ' scene.' + k + ' has no unit');
    });
    gd.querySelectorAll('.xtick text, .ytick text, .y2tick text, .g-xtitle text, .g-ytitle text, .g-y2title text, .gtitle')
      .forEach(function (el) {
        var r = el.getBoundingClientRect();
        if (!r.width) return;
        if (r.left < box.left - 1 || r.right > box.right + 1 || r.top < box.top - 1 || r.bottom > box.bottom + 1)
          bad.push(gd.id + ' clips "' + el.textContent + '"');
      });
  });
  document.title = 'CHECK:' + JSON.stringify(bad);
}, 1000); });
</script>"""
