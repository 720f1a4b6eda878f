"""`workbench sweep` (issue 7): reproducible, divergence-tolerant, one-line errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import CHROMIUM, DESIGNS

import workbench

TWO = DESIGNS / "feliu-two-mass.toml"
ARGS = ["sweep", TWO, "--scenario", "adaptive-54g", "--vary", "payload=0.07:0.35", "--vary", "coulomb=0.1:0.4"]


def test_sweep_json_reproducible_and_csv(cli, tmp_path):
    a = cli(*ARGS, "--samples", "12", "--random", "--seed", "3", "--json")
    assert a.code == 0, a.err
    b = cli(*ARGS, "--samples", "12", "--random", "--seed", "3", "--json")
    da, db = json.loads(a.out), json.loads(b.out)
    for d in (da, db):
        d.pop("wall_s")
    assert db.pop("design_cached") is True and da.pop("design_cached") in (True, False)  # the second reads the first's
    assert da == db  # same seed, same results
    assert set(da) >= {"samples", "passed", "stable", "worst", "checks"}
    assert da["samples"] == 12
    csv = (tmp_path / "reports" / "feliu-two-mass" / "sweep-adaptive-54g.csv").read_text().splitlines()
    assert len(csv) == 13 and csv[0].startswith("payload,coulomb,")


def test_diverging_samples_are_unstable_and_the_sweep_goes_on(cli):
    # The (35)/(36) law diverges at heavy payloads (README); the sweep reports those as unstable.
    r = cli("sweep", TWO, "--scenario", "adaptive-133g-rule", "--vary", "payload=0.1:0.3", "--samples", "3", "--grid", "--json")
    assert r.code == 0, r.err
    d = json.loads(r.out)
    assert d["samples"] == 3 and 0 < d["stable"] < 3
    # issue 31: the unstable samples are named first, with their parameters; the worst is the worst stable one
    u = d["unstable"]
    # the grid 0.1, 0.2, 0.3 lb: the law loses the loop from about 80 g (docs/explanation/decisions.md, "Retuning"), so the two heavier diverge
    assert u["count"] == 2 and [(x["index"], x["parameters"]["payload"]) for x in u["samples"]] == [(1, 0.2), (2, 0.3)]
    assert d["worst"]["figures"]["stable"] is True and d["worst"]["index"] not in [x["index"] for x in u["samples"]]
    r = cli("sweep", TWO, "--scenario", "adaptive-133g-rule", "--vary", "payload=0.1:0.3", "--samples", "3", "--grid")
    assert f"unstable samples: {u['count']}" in r.out and "worst sample among the stable ones" in r.out


def test_batch_matches_verify_for_the_nominal_sample(cli):
    # A grid sample at the scenario's own payload and friction gives verify's figures.
    r = cli("sweep", TWO, "--scenario", "adaptive-54g", "--vary", "payload=0.119050:0.2", "--samples", "2", "--grid", "--json")
    v = cli("verify", TWO, "--json")
    s = next(s for s in json.loads(v.out)["scenarios"] if s["name"] == "adaptive-54g")
    import csv as _csv
    import io
    from pathlib import Path

    rows = list(_csv.DictReader(io.StringIO(Path("reports/feliu-two-mass/sweep-adaptive-54g.csv").read_text())))
    assert r.code == 0
    np.testing.assert_allclose(float(rows[0]["max_tip_error"]), s["max_tip_error"], rtol=1e-12)


def test_bad_options(cli, tmp_path):
    for args, expect in (
        (["--vary", "paylod=0.1:0.2"], "did you mean 'payload'?"),
        (["--vary", "payload=0.3:0.2"], "must be below HIGH"),
        (["--vary", "payload=0.1"], "is not KEY=LOW:HIGH"),
        (["--vary", "payload=0.1:0.2", "--samples", "0"], "at least 1"),
        (["--vary", "payload=0.1:0.2", "--samples", "2000000"], "at most 1,000,000"),
    ):
        r = cli("sweep", TWO, "--scenario", "adaptive-54g", *args)
        assert r.code == 2 and r.err.count("\n") == 1 and expect in r.err, (args, r.err)
    r = cli("sweep", TWO, "--scenario", "adaptive-55g", "--vary", "payload=0.1:0.2")
    assert r.code == 2 and "did you mean 'adaptive-54g'" in r.err
    assert not (tmp_path / "reports").exists()


def test_distributed_sweep_matches_local(tmp_path):
    # Issue 7: --scheduler sends the chunks to a Dask cluster; same seed, same results.
    pytest = __import__("pytest")
    distributed = pytest.importorskip("dask.distributed")
    import workbench
    from workbench.stages.sweep import parse_vary, sweep

    spec = workbench.load_design(TWO)
    varies = [parse_vary("payload=0.07:0.35"), parse_vary("noise=0.0:0.0005")]
    n = 6  # in chunks of 2: three chunks, so the cluster really splits the work
    local = sweep(spec, "adaptive-54g", varies, n, seed=5, chunk=2, jobs=1)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = sweep(spec, "adaptive-54g", varies, n, seed=5, chunk=2, scheduler=cluster.scheduler_address)
    np.testing.assert_array_equal(local.params, remote.params)
    for k in local.figures:
        np.testing.assert_array_equal(local.figures[k], remote.figures[k])


def test_sweep_figures_in_the_design_report(cli, tmp_path):
    r = cli(*ARGS, "--samples", "4", "--grid", "--json")
    assert r.code == 0, r.err
    page = (tmp_path / "reports" / "feliu-two-mass" / "sweep-adaptive-54g.html").read_text()
    for fid in ("sw-err-0", "sw-err-1", "sw-est-0", "sw-map-passed", "sw-map-stable"):
        assert f'id="{fid}"' in page
    # the heat maps as plotly gets them: z a 2-D array, a row per y, a column per x (issue 31: it was flat, and
    # plotly drew a diagonal of (x_i, y_i, z_i))
    import json
    import re

    for fid in ("sw-map-passed", "sw-map-stable"):
        payload = re.search(rf'<figure class="fig" id="{fid}">.*?var f=(\{{.*?\}});Plotly', page, re.S).group(1)
        heat = json.loads(payload.replace("<\\/", "</"))["data"][0]
        assert heat["type"] == "heatmap" and len(heat["z"]) == len(heat["y"]) and all(len(r) == len(heat["x"]) for r in heat["z"])
    assert "https://" not in page and 'src="../assets/plotly.min.js"' in page
    v = cli("verify", TWO)
    assert v.code == 0
    assert 'href="sweep-adaptive-54g.html"' in (tmp_path / "reports" / "feliu-two-mass" / "index.html").read_text()


HWANG = DESIGNS / "hwang-3dof.toml"


def test_manipulator_sweep_matches_verify_and_is_the_same_engine(cli, tmp_path):
    # A manipulator sweep runs verify's engine: the sample at the scenario's own load (3 kg) reproduces
    # verify's max deviation to 1e-9 mm; the baseline comparison is against the declared baseline scenario.
    r = cli("sweep", HWANG, "--scenario", "loaded-3kg-unknown", "--vary", "load=0:3", "--samples", "2", "--grid", "--json")
    assert r.code == 0, r.err
    d = json.loads(r.out)
    assert d["samples"] == 2 and d["worst_key"] == "max_error_mm"
    assert d["worst"]["parameters"]["load"] == 3.0
    v = cli("verify", HWANG, "--json", "--no-report")
    s = next(s for s in json.loads(v.out)["scenarios"] if s["name"] == "loaded-3kg-unknown")
    np.testing.assert_allclose(d["worst"]["figures"]["max_error_mm"], s["max_error_mm"], atol=1e-9)
    np.testing.assert_allclose(d["worst"]["figures"]["max_error_ratio"], s["max_error_ratio"], rtol=1e-9)
    assert (tmp_path / "reports" / "hwang-3dof" / "sweep-loaded-3kg-unknown.html").is_file()


def test_manipulator_sweep_bad_options(cli):
    for args, expect in (
        (["--vary", "payload=0.1:0.2"], "'payload' cannot be varied on a manipulator design"),
        (["--vary", "load=-1:2"], "load: -1 is negative"),
        (["--vary", "load=0:2", "--scheduler", "tcp://127.0.0.1:1"], "--scheduler: is not for manipulator designs"),
    ):
        r = cli("sweep", HWANG, "--scenario", "free-simplified", *args)
        assert r.code == 2 and r.err.count("\n") == 1 and expect in r.err, (args, r.err)


def test_worker_processes_give_the_same_results(cli):
    # --jobs 2 forks workers for the chunks (2,500 samples each): the same figures as in one process.
    args = [*ARGS, "--samples", "2600", "--random", "--seed", "5", "--json"]
    a = json.loads(cli(*args, "--jobs", "1").out)
    b = json.loads(cli(*args, "--jobs", "2").out)
    a.pop("wall_s"), b.pop("wall_s"), a.pop("design_cached"), b.pop("design_cached")
    assert a == b and a["samples"] == 2600


def test_ctrl_c_keeps_the_chunks_done_marked_incomplete(tmp_path):
    import re
    import signal

    from conftest import run_main, start_until

    import workbench
    from workbench.stages.sweep import parse_vary, sweep

    # Ctrl-C once the workers have finished a first chunk (of 16): 130, and the chunks done kept, whole rows
    # in sample order, as sweep-<scenario>.incomplete.csv: the rows a sweep of that many samples writes
    # (the same samples, each member's own noise stream). No complete CSV, no page.
    run = start_until(
        ["sweep", *ARGS[1:], "--samples", "40000", "--jobs", "2", "--out", "out"], tmp_path, "progress: sweep adaptive-54g"
    )
    run.proc.send_signal(signal.SIGINT)
    code, _, err = run.finish()
    assert code == 130, err
    last = err.strip().splitlines()[-1]
    m = re.fullmatch(
        r"interrupted: ([\d,]+) of 40,000 samples kept in (\S+) \(in sample order; the rest not run\); nothing else was written",
        last,
    )
    assert "Traceback" not in err and m, err
    kept, path = int(m.group(1).replace(",", "")), tmp_path / m.group(2)
    assert path == tmp_path / "out" / "feliu-two-mass" / "sweep-adaptive-54g.incomplete.csv"
    assert sorted(p.name for p in (tmp_path / "out").rglob("*") if p.is_file()) == [path.name]
    assert 0 < kept < 40000 and kept % 2500 == 0  # whole chunks
    spec = workbench.load_design(DESIGNS / "feliu-two-mass.toml")
    varies = [parse_vary("payload=0.07:0.35"), parse_vary("coulomb=0.1:0.4")]
    assert path.read_text() == sweep(spec, "adaptive-54g", varies, kept, jobs=1).csv()
    # a complete run of the scenario afterwards replaces the incomplete one
    r = run_main(["sweep", *ARGS[1:], "--samples", "16", "--out", "out"], tmp_path)
    assert r[0] == 0, r[2]
    assert sorted(p.name for p in (tmp_path / "out" / "feliu-two-mass").iterdir()) == [
        "sweep-adaptive-54g.csv",
        "sweep-adaptive-54g.html",
    ]


def test_vectorised_checks_agree_with_one_by_one():
    # A sweep decides each sample's checks on the whole array (checks.passes); it must decide as
    # checks._evaluate does for one value: NaN (a diverged sample) fails, a bound never holds for a flag.
    from workbench.checks import _evaluate, passes
    from workbench.spec.schema import CheckSpec
    from workbench.stages.sweep import _py

    def spec(**kw):
        return CheckSpec(name="c", quantity="scenarios.s.x", **kw)

    rng = np.random.default_rng(3)
    floats = np.where(rng.random(200) < 0.2, np.nan, rng.normal(size=200))
    flags = rng.random(200) < 0.5
    cases = [(spec(max=0.3), floats), (spec(min=-0.5), floats), (spec(min=-0.5, max=0.5), floats),
             (spec(expect=True), flags), (spec(expect=False), flags), (spec(max=0.5), flags), (spec(expect=1.0), np.r_[floats, 1.0])]  # fmt: skip
    for ck, vals in cases:
        want = np.array([_evaluate(ck, _py(v), {}).passed for v in vals])
        np.testing.assert_array_equal(passes(ck, vals), want)
        assert 0 < want.sum() < want.size or ck.max == 0.5  # both outcomes occur (the flag bound never holds)


def test_a_two_axis_sweep_maps_its_region_and_boundary():
    # Issue 20, item 10: with two axes the summary holds the pass and stability maps and their
    # boundaries. Nominal-133g over payload × Coulomb friction: Λ kept, the loop is unstable below
    # ~35 g (0.077 lb, the whole sampled loop's reading "none", docs/explanation/decisions.md, "Retuning"), so the stability
    # edge lies between the grid's first two payload columns, at every friction level.
    from workbench.stages.sweep import sweep

    spec = workbench.load_design(TWO)
    s = sweep(spec, "nominal-133g", [("payload", 0.07, 0.35), ("coulomb", 0.1, 0.5)], 25, grid=True, jobs=1).summary()
    r = s["region"]
    assert r["axes"] == ["payload", "coulomb"] and len(r["x"]) == 5 and len(r["y"]) == 5
    edge = np.array(r["stability_boundary"])
    assert len(edge) == 5 and np.allclose(edge[:, 0], (r["x"][0] + r["x"][1]) / 2)
    assert [row[0] for row in r["stable"]] == [0.0] * 5 and all(v == 1.0 for row in r["stable"] for v in row[1:])


@pytest.mark.skipif(CHROMIUM is None, reason="needs Chromium (.ci/run installs it)")
def test_the_heat_maps_are_drawn_whole_in_chromium(cli, tmp_path):
    # Issue 31, item 1, as the page is seen: a 4×4 grid drawn by plotly in headless Chromium fills 4×4 cells
    # (its calcdata: the z grid plotly paints), not the diagonal a flat z made.
    import shutil
    import subprocess

    r = cli(*ARGS, "--samples", "16", "--grid", "--json")
    assert r.code == 0, r.err
    folder = tmp_path / "reports"
    page = (folder / "feliu-two-mass" / "sweep-adaptive-54g.html").read_text()
    probe = """<script>window.addEventListener('load', function () { setTimeout(function () {
      var out = [];
      document.querySelectorAll('.js-plotly-plot').forEach(function (gd) {
        (gd.calcdata || []).forEach(function (cd) {
          if (!cd[0] || !cd[0].z || cd[0].trace.type !== 'heatmap') return;
          var z = cd[0].z, filled = 0;
          z.forEach(function (row) { row.forEach(function (v) { if (v !== null && v === v && v !== undefined) filled++; }); });
          out.push([gd.id, z.length, z[0].length, filled]);
        });
      });
      document.title = 'HEAT:' + JSON.stringify(out);
    }, 1000); });</script>"""
    (folder / "feliu-two-mass" / "probe.html").write_text(page.replace("</body>", probe + "</body>"))
    p = subprocess.run(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", f"--user-data-dir={tmp_path / 'profile'}",
         "--virtual-time-budget=20000", "--dump-dom", (folder / "feliu-two-mass" / "probe.html").as_uri()],
        capture_output=True, text=True, timeout=600, env={**__import__("os").environ, "HOME": str(tmp_path)},
    )  # fmt: skip
    m = __import__("re").search(r"<title>HEAT:(.*?)</title>", p.stdout, __import__("re").S)
    assert m, p.stderr[-500:]
    maps = json.loads(m.group(1).replace("&quot;", '"'))
    assert sorted(x[0] for x in maps) == ["sw-map-passed-plot", "sw-map-stable-plot"]
    assert all(rows == 4 and cols == 4 and filled == 16 for _, rows, cols, filled in maps), maps
    assert shutil.which(CHROMIUM)


def test_a_design_and_a_sweep_do_not_import_python_control():
    # Issue 28, item 3: the LQR (13) by scipy's Riccati solver (python-control's own path without slycot), the
    # references' realisations written out: a design and a sweep import neither python-control nor matplotlib
    # (a second of a fresh command) nor scipy.signal.
    import subprocess
    import sys

    code = (
        "import sys, workbench\n"
        f"spec = workbench.load_design({str(TWO)!r})\n"
        "workbench.design(spec)\n"
        "from workbench.stages.sweep import sweep\n"
        "sweep(spec, 'adaptive-54g', [('payload', 0.07, 0.35)], 8, jobs=1)\n"
        "print(sorted(m for m in ('control', 'matplotlib', 'scipy.signal') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True).stdout
    assert out.strip() == "[]", out


def test_a_second_sweep_reads_its_base_design_from_the_cache(monkeypatch, tmp_path):
    # Issue 28, item 3: a sweep stores its base design and the scenario's references, keyed by the design as
    # read and the code; a second sweep of the same file reads them (no design) and gives the same figures
    # to the bit; another design (an override), another scenario or WORKBENCH_NO_CACHE design anew, and a
    # torn cache file is recomputed, not trusted.
    import workbench.synthesis.pipeline as pipeline
    from workbench.stages.sweep import sweep

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.delenv("WORKBENCH_NO_CACHE", raising=False)
    calls = []
    real = pipeline.design_flexible_arm

    def counted(*a, **k):
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(pipeline, "design_flexible_arm", counted)
    v = [("payload", 0.07, 0.35), ("coulomb", 0.1, 0.4)]
    a = sweep(workbench.load_design(TWO), "adaptive-54g", v, 6, jobs=1)
    b = sweep(workbench.load_design(TWO), "adaptive-54g", v, 6, jobs=1)
    assert len(calls) == 1 and not a.design_cached and b.design_cached
    assert b.summary()["design_cached"] is True and a.summary()["design_cached"] is False
    assert a.figures.keys() == b.figures.keys()
    for k in a.figures:
        np.testing.assert_array_equal(a.figures[k], b.figures[k], err_msg=k)
    np.testing.assert_array_equal(a.passed, b.passed)
    stored = list((tmp_path / "workbench" / "designs").glob("sweep-*.pickle"))
    assert len(stored) == 1
    c = sweep(workbench.load_design(TWO, {"outer.R2": 2.0}), "adaptive-54g", v, 6, jobs=1)  # another design
    assert len(calls) == 2 and not c.design_cached
    assert not np.array_equal(c.figures["max_tip_error"], a.figures["max_tip_error"])
    d = sweep(workbench.load_design(TWO), "nominal-133g", v, 6, jobs=1)  # another scenario: its own references
    assert len(calls) == 3 and not d.design_cached
    stored[0].write_bytes(stored[0].read_bytes()[:100])  # torn
    e = sweep(workbench.load_design(TWO), "adaptive-54g", v, 6, jobs=1)
    assert len(calls) == 4 and not e.design_cached
    np.testing.assert_array_equal(e.figures["max_tip_error"], a.figures["max_tip_error"])
    monkeypatch.setenv("WORKBENCH_NO_CACHE", "1")
    f = sweep(workbench.load_design(TWO), "adaptive-54g", v, 6, jobs=1)
    assert len(calls) == 5 and not f.design_cached


def test_the_cache_keeps_its_newest_files_and_refuses_what_it_cannot_read(tmp_path):
    # workbench/cache.py: atomic pickles; a folder keeps only its `keep` newest files (every code change is a
    # new key); a torn or foreign file, or one of another type, reads as nothing (recomputed), and a folder
    # that cannot be written is no cache (no error).
    import os

    from workbench.cache import load, store

    where = tmp_path / "designs"
    for i in range(5):
        store(where / f"sweep-{i}.pickle", (i, "x"), keep=3)
        os.utime(where / f"sweep-{i}.pickle", ns=(i * 10**9, i * 10**9))
    assert sorted(p.name for p in where.glob("*.pickle")) == ["sweep-2.pickle", "sweep-3.pickle", "sweep-4.pickle"]
    assert load(where / "sweep-4.pickle", tuple) == (4, "x") and load(where / "sweep-0.pickle") is None
    assert load(where / "sweep-4.pickle", dict) is None  # another type: not trusted
    (where / "sweep-4.pickle").write_bytes(b"\x80\x05junk")
    assert load(where / "sweep-4.pickle") is None
    assert not list(where.glob(".*.tmp"))  # no temporary file left behind
    blocked = tmp_path / "file"
    blocked.write_text("")
    store(blocked / "sub" / "x.pickle", 1)  # its folder cannot be made: nothing stored, nothing raised
    assert load(blocked / "sub" / "x.pickle") is None


def test_a_cached_sweep_imports_no_scipy_in_the_command_or_its_workers(tmp_path):
    # Issue 28, item 3: the fixed cost of a fresh sweep. With its base design cached, neither the command nor its
    # worker processes import scipy (0.3 s each, on the samples' critical path) — its modules import it only
    # in the functions that compute with it — nor python-control, nor numba (the loop in lanes); and the
    # workers, forked after the design was read, inherit it rather than unpickle it (and import its modules)
    # with every chunk.
    import os
    import subprocess
    import sys

    probe = (
        "import sys, numpy as np, workbench\n"
        "import workbench.stages.sweep as S\n"
        "seen = []\n"
        "sent, inherited = S._work_sent, S._work_chunk\n"
        "def heavy(how, j, part):  # one figure more: a string per chunk, the worker's way and its heavy modules\n"
        "    mods = [m for m in ('scipy', 'control', 'numba') if m in sys.modules]\n"
        "    return j, dict(part, heavy=np.array([f'{how} {mods}']))\n"
        "def probe_sent(task):\n"
        "    return heavy('sent', *sent(task))\n"
        "def probe_inherited(j):\n"
        "    return heavy('inherited', *inherited(j))\n"
        "S._work_sent, S._work_chunk = probe_sent, probe_inherited\n"
        "def sink(c):\n"
        "    seen.append(str(c.figures.pop('heavy')[0]))\n"
        f"spec = workbench.load_design({str(TWO)!r})\n"
        "r = S.sweep(spec, 'adaptive-54g', [('payload', 0.07, 0.35)], 40, jobs=2, chunk=20, sink=sink)\n"
        "print(r.design_cached, seen, [m for m in ('scipy', 'control', 'numba') if m in sys.modules])\n"
    )
    env = dict(os.environ)
    env.pop("WORKBENCH_NO_CACHE", None)
    env.pop("WORKBENCH_ENGINE", None)
    run = lambda: subprocess.run(  # noqa: E731
        [sys.executable, "-c", probe], capture_output=True, text=True, timeout=300, check=True, env=env
    ).stdout.strip()
    first = run()  # the first stores the design (in the suite's cache folder: the compiled loop is there too)
    from workbench.sim.loop_lanes import lanes_state

    heavy = "['numba']" if lanes_state() == "off" else "[]"  # no compiler: the workers run numba's loop
    # read from the cache, the design is there before the workers: they are forked after it and inherit it
    # (a design computed here goes to workers started before it, with each chunk)
    assert run() == f"True ['inherited {heavy}', 'inherited {heavy}'] []"
    assert first.startswith("False ['sent") or first.startswith("True ['inherited")


def test_the_csv_is_the_row_by_row_one():
    # The sweep's CSV written column by column is the row-by-row writer's to the byte: floats by repr,
    # a non-finite figure an empty cell, flags true/false, a check's name quoted where it must be.
    import csv
    import io

    from workbench.stages.sweep import SweepResult

    rng = np.random.default_rng(1)
    figs = {"max_tip_error": rng.random(50), "stable": rng.random(50) > 0.5}
    figs["max_tip_error"][::7] = np.nan
    figs["max_tip_error"][3], figs["max_tip_error"][4] = np.inf, -np.inf
    checks = {'tip, "quoted"': rng.random(50) > 0.3}
    sw = SweepResult("d", "s", ["payload", "coulomb"], rng.random((50, 2)), figs, checks, rng.random(50) > 0.2, 1.0)
    buf = io.StringIO()
    out = csv.writer(buf, lineterminator="\n")
    out.writerow(["payload", "coulomb", "max_tip_error", "stable", 'check:tip, "quoted"', "passed"])
    for i in range(50):
        e = figs["max_tip_error"][i]
        out.writerow([repr(float(sw.params[i, 0])), repr(float(sw.params[i, 1])), repr(float(e)) if np.isfinite(e) else "",
                      str(bool(figs["stable"][i])).lower(), str(bool(checks['tip, "quoted"'][i])).lower(),
                      str(bool(sw.passed[i])).lower()])  # fmt: skip
    assert sw.csv() == buf.getvalue()
