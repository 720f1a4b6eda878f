"""Issue 19: output places checked before work, a run all-or-nothing, options bounded as the
files are, CSVs that stay CSV, a closed pipe that is not a failed check."""

from __future__ import annotations

import csv
import io
import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import DESIGNS

TWO = DESIGNS / "feliu-two-mass.toml"
SINGLE = DESIGNS / "feliu-single-mass.toml"
HWANG = DESIGNS / "hwang-3dof.toml"
SWEEP = ["sweep", TWO, "--scenario", "adaptive-54g", "--samples", "2", "--grid", "--jobs", "1"]


def _nothing_written(tmp_path, *keep):
    return sorted(p.name for p in tmp_path.iterdir() if p.name not in keep) == []


@pytest.mark.parametrize(
    "args, line",
    [
        (["--out", "afile"], "error: --out: afile is a file"),
        (["--out", "afile/reports"], "error: --out: afile/reports cannot be made: afile is a file"),
        (["--out", "/proc/self/reports"], "is under /proc, which is not a place for results"),
        (["--out", "/sys/x"], "is under /sys"),
        (["--junit", "."], "error: --junit: . is a folder"),
        (["--junit", "afile/checks.xml"], "error: --junit: afile/checks.xml is in a folder that is a file"),
    ],
)
def test_output_places_are_checked_before_any_work(cli, tmp_path, args, line):
    (tmp_path / "afile").write_text("not a folder")
    r = cli("verify", TWO, *args)
    assert r.code == 2 and r.err.count("\n") == 1 and line in r.err, r.err
    assert _nothing_written(tmp_path, "afile")  # and no report folder, no design computed
    assert "designing" not in r.err


def test_the_same_checks_hold_for_design_and_sweep(cli, tmp_path):
    (tmp_path / "afile").write_text("")
    for args in (["design", TWO, "--out", "afile"], [*SWEEP, "--vary", "payload=0.1:0.2", "--out", "afile"]):
        r = cli(*args)
        assert r.code == 2 and "--out: afile is a file" in r.err, (args, r.err)
    assert _nothing_written(tmp_path, "afile")


def test_a_design_that_fails_leaves_the_others_unwritten(cli, tmp_path):
    # Two files: the second loads but cannot be designed (its current limit cannot overcome the
    # Coulomb friction, found by the optimiser): exit 2, and the first design's files are not written.
    bad = tmp_path / "weak.toml"
    text = SINGLE.read_text().replace('name = "feliu-single-mass"', 'name = "weak"')
    bad.write_text(text.replace("current_limit = 2.0", "current_limit = 0.1", 1))
    assert "current_limit = 0.1" in bad.read_text()
    r = cli("verify", TWO, bad, "--out", "out")
    assert r.code == 2 and "current_limit" in r.err, r.err
    assert not (tmp_path / "out").exists()


def test_a_new_run_replaces_the_scenario_csvs_whole(cli, tmp_path):
    # A scenario renamed between two runs leaves no stale CSV of the old name beside the new ones.
    f = tmp_path / "two.toml"
    f.write_text(TWO.read_text())
    assert cli("verify", f, "--no-report", "--out", "out").code == 0
    folder = tmp_path / "out" / "feliu-two-mass"
    assert (folder / "scenario-nominal-133g.csv").is_file()
    f.write_text(
        TWO.read_text()
        .replace('"nominal-133g"', '"nominal-133g-again"')
        .replace("scenarios.nominal-133g.", "scenarios.nominal-133g-again.")
    )
    assert cli("verify", f, "--no-report", "--out", "out").code == 0
    assert not (folder / "scenario-nominal-133g.csv").exists()
    assert (folder / "scenario-nominal-133g-again.csv").is_file()
    assert sorted(p.name for p in folder.iterdir() if p.name.startswith(".")) == []


@pytest.mark.parametrize(
    "args, line",
    [
        (["--seed", "-1", "--random", "--vary", "payload=0.1:0.2"], "--seed: -1 is negative"),
        (["--vary", "payload=1e300:1e301"], "--vary: payload: 1e+300 is absurdly large"),
        (["--vary", "payload=1e-300:0.2"], "--vary: payload: 1e-300 is absurdly small"),
        (["--vary", "noise=-1:0.1"], "--vary: noise: -1 is negative"),
    ],
)
def test_sweep_options_have_the_files_bounds(cli, tmp_path, args, line):
    r = cli(*SWEEP, *args)
    assert r.code == 2 and r.err.count("\n") == 1 and line in r.err, r.err
    assert not (tmp_path / "reports").exists()


def test_a_load_that_never_arrives_is_refused(cli, tmp_path):
    r = cli("sweep", HWANG, "--scenario", "loaded-3kg-unknown", "--vary", "load_time=0:1e9", "--samples", "2")
    assert r.code == 2 and "--vary: load_time: 1e+09 s is after the run ends" in r.err, r.err
    assert not (tmp_path / "reports").exists()


def test_sweep_csv_quotes_what_needs_quoting(cli, tmp_path):
    # A check's name with a comma, a quote and a newline stays one column of a valid CSV.
    f = tmp_path / "two.toml"
    toml_name = r'"tip, \"near\"\nthe goal"'  # TOML's escapes: the name holds a quote pair and a newline
    f.write_text(
        TWO.read_text() + f'\n[[check]]\nname = {toml_name}\nquantity = "scenarios.adaptive-54g.max_tip_error"\nmax = 1.0\n'
    )
    r = cli("sweep", f, "--scenario", "adaptive-54g", "--vary", "payload=0.1:0.2", "--samples", "2", "--grid", "--jobs", "1")
    assert r.code == 0, r.err
    rows = list(csv.reader(io.StringIO((tmp_path / "reports" / "feliu-two-mass" / "sweep-adaptive-54g.csv").read_text())))
    assert len(rows) == 3 and all(len(row) == len(rows[0]) for row in rows)
    assert 'check:tip, "near"\nthe goal' in rows[0]


def test_a_utf8_byte_order_mark_is_accepted(cli, tmp_path):
    f = tmp_path / "bom.toml"
    f.write_bytes(b"\xef\xbb\xbf" + TWO.read_bytes())
    r = cli("design", f, "--json", "--no-optimise")
    assert r.code == 0, r.err
    assert json.loads(r.out)["design"]["name"] == "feliu-two-mass"


def test_a_closed_pipe_is_not_a_failed_check(tmp_path):
    # `workbench verify … | head -1`: the run passes, so it exits 0 (and says nothing more).
    p = subprocess.Popen(
        [sys.executable, "-m", "workbench", "verify", str(TWO), "--no-report", "--out", "out"],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip
    first = p.stdout.readline()
    p.stdout.close()  # the reader goes away after one line
    err = p.stderr.read()
    assert p.wait(timeout=600) == 0, err
    assert first.startswith(b"PASS") and b"Traceback" not in err and b"Exception ignored" not in err
    assert (tmp_path / "out" / "feliu-two-mass" / "verify.json").is_file()


def test_a_diverged_value_is_an_empty_csv_field():
    # Each kind of column (nine digits, exact, an integer tick): a value that is not finite is an empty field,
    # the rest formatted as each value alone would be.
    from workbench.report.traces import _table

    data = np.array([[1.0, np.inf, np.nan, 0.1 + 0.2], [-np.inf, 2.0, 3.0, -0.0], [np.pi, 1e-300, np.nan, 7.0]])
    text = _table(["a", "b", "c", "k"], data, ["9g", "exact", "int", "int"])
    assert text == "a,b,c,k\n1,,,0\n,2.0,3,0\n3.14159265,1e-300,,7\n"
    exact = _table(["x"], np.array([[0.1 + 0.2], [np.nan], [-0.0]]), ["exact"])
    assert exact == "x\n0.30000000000000004\n\n-0.0\n" and float(exact.split()[1]) == 0.1 + 0.2


def test_numerical_warnings_go_to_the_json_not_stderr(cli, tmp_path):
    # A stiff arm whose Riccati solve warns: the warning is in the result's warnings, stderr is clean.
    import warnings

    from workbench.errors import collected_warnings

    with collected_warnings() as caught:
        warnings.warn("overflow encountered", RuntimeWarning, stacklevel=1)
        np.float64(1e308) * 10  # numpy's own overflow warning
    assert any("overflow" in w and w.startswith("RuntimeWarning") for w in caught) and len(caught) == 2
    r = cli("design", TWO, "--json", "--no-optimise")
    assert r.code == 0 and r.err == ""


def test_a_sweep_fits_its_chunks_to_the_memory_budget(monkeypatch):
    # The chunk shrinks so that a chunk's samples fit the budget (results do not depend on it), and a
    # scenario whose one sample would not fit is refused before anything runs.
    import workbench
    import workbench.stages.sweep as sw
    from workbench import kinds
    from workbench.errors import OptionError

    spec = workbench.load_design(TWO)
    sc = next(s for s in spec.scenarios if s.name == "adaptive-54g")
    per = kinds.of(spec).sweep_bytes_per_sample(spec, sc)
    v = [sw.parse_vary("payload=0.1:0.2")]
    whole = sw.sweep(spec, "adaptive-54g", v, 6, grid=True, jobs=1)
    monkeypatch.setattr(sw, "MEMORY_BUDGET", 2 * per)  # two samples a chunk: three chunks
    reports = []
    chunked = sw.sweep(spec, "adaptive-54g", v, 6, grid=True, jobs=1, progress=reports.append)
    assert len(reports) == 3  # one progress report per chunk
    for k in whole.figures:
        np.testing.assert_array_equal(whole.figures[k], chunked.figures[k])
    monkeypatch.setattr(sw, "MEMORY_BUDGET", per - 1)
    with pytest.raises(OptionError, match="needs .* GiB"):
        sw.sweep(spec, "adaptive-54g", v, 6, grid=True, jobs=1)


def test_a_run_writing_two_folders_holds_both_locks(tmp_path):
    # workbench export writes its library and the design's report page: its commit waits for a run
    # committing into either folder (the lock files of both are taken, in one order), and the files of
    # both land together
    import fcntl
    import threading

    from workbench.report.files import Transaction

    a, b = tmp_path / "export", tmp_path / "reports"
    b.mkdir()
    held = open(b / ".workbench.lock", "w")  # another run committing into reports
    fcntl.flock(held, fcntl.LOCK_EX)
    done = threading.Event()

    def run():
        with Transaction(lock=a) as tx:
            tx.also_lock(b)
            tx.write_text(a / "x" / "lib.c", "int x;\n")
            tx.write_text(b / "x" / "index.html", "<p>page</p>\n")
        done.set()

    t = threading.Thread(target=run)
    t.start()
    assert not done.wait(0.5)  # it waits for the other run's commit into reports (an event that must not come)
    assert not (a / "x" / "lib.c").exists() and not (b / "x" / "index.html").exists()
    held.close()  # the other run's commit ends
    assert done.wait(30)
    t.join()
    assert (a / "x" / "lib.c").read_text() == "int x;\n" and (b / "x" / "index.html").read_text() == "<p>page</p>\n"
