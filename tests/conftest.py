"""Shared fixtures: the shipped designs, a CLI runner with a fixed width."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from workbench.cli import one_blas_thread

# One BLAS thread, as every command runs (workbench/cli/__init__.py), for the test processes too: set here,
# in the controller, before pytest-xdist starts its workers, so that they inherit it. On two cores two
# workers with two spinning OpenBLAS threads each took 310 s against 247 s.
one_blas_thread()

ROOT = Path(__file__).resolve().parent.parent
DESIGNS = ROOT / "designs"
SHIPPED = sorted(DESIGNS.glob("*.toml"))


def without_optimiser(name: str, tmp_path) -> Path:
    """The shipped file ``name``, without the inner-loop optimisation (which only reports: the loops simulated
    use the file's A(z), B(z), so the controllers and the CSVs are the same) — to keep a test fast."""
    text = (DESIGNS / f"{name}.toml").read_text()
    if "optimise = true" not in text:
        return DESIGNS / f"{name}.toml"
    text = text.replace("optimise = true", "optimise = false").replace(
        'quantity = "inner.optimised.settling_time"', 'quantity = "inner.settling_time"'
    )
    f = Path(tmp_path) / f"{name}.toml"
    f.write_text(text)
    return f


def bare_arm(tmp_path) -> Path:
    """The shipped three-mass arm with only its beam and its tip loop: no [motor], no [inner], no
    scenarios (a design with nothing sampled to export and no motor to identify)."""
    text = (DESIGNS / "three-mass-arm.toml").read_text()
    outer = text[text.index("[outer]") : text.index("# ---- Tuning goals")]
    outer = "\n".join(ln for ln in outer.splitlines() if not ln.startswith("method"))  # the sampled design needs [inner]
    text = text[: text.index("[motor]")] + outer + "\n"
    f = tmp_path / "bare-arm.toml"
    f.write_text(text)
    return f


@pytest.fixture(scope="session")
def two_mass():
    import workbench

    return workbench.design(workbench.load_design(DESIGNS / "feliu-two-mass.toml"))


@pytest.fixture(scope="session")
def single_mass():
    import workbench

    return workbench.design(workbench.load_design(DESIGNS / "feliu-single-mass.toml"), optimise=False)


@pytest.fixture(scope="session")
def three_mass():
    import workbench

    return workbench.design(workbench.load_design(DESIGNS / "three-mass-arm.toml"))


def _shared_root(tmp_path_factory) -> Path:
    """The session's temporary folder that every xdist worker sees (the workers' own are inside it)."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


def shared_once(tmp_path_factory, name: str, make) -> Path:
    """A folder ``make(folder)`` fills once per test session, even when the session runs in several xdist
    workers: the first to ask makes it under a lock in the session's shared temporary folder, the others
    wait on the lock (an observable event, not a sleep) and read what was made. ``make`` leaves the
    folder whole or raises; a failure is re-raised in every worker that asks. (Making the reports in the
    background from the start, the files that read them last, was measured: slower, 394 s and 354 s with
    the background verify niced below the workers, against 340 s; docs/explanation/performance.md.)"""
    import fcntl

    root = _shared_root(tmp_path_factory)
    out, done, failed = root / name, root / f"{name}.done", root / f"{name}.failed"
    with open(root / f"{name}.lock", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            if failed.exists():
                raise AssertionError(failed.read_text())
            if not done.exists():
                _make_whole(out, done, failed, make)
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
    return out


def _make_whole(out: Path, done: Path, failed: Path, make) -> None:
    import shutil

    shutil.rmtree(out, ignore_errors=True)  # what a killed maker left
    out.mkdir()
    try:
        make(out)
    except BaseException as exc:
        failed.write_text(f"{out.name}: {exc!r}")
        raise
    done.write_text("")


def verify_shipped(out: Path) -> None:
    """``workbench verify`` of every shipped design into ``out``."""
    import subprocess
    import sys

    # Two processes on two cores, grouped so that each compiles a different part of numba's code from an
    # empty cache while the other needs none of it yet: the first compiles the closed loop (the three-mass
    # arm, ~16 s) and then runs the two designs that reuse it; the second runs the manipulators (casadi's
    # step and its lanes, no numba) and then the two-mass arm, whose QP kernels it compiles and whose closed
    # loop it finds in the cache. Measured from empty caches, alternately, one BLAS thread: 28.9 and 29.4 s,
    # against 32.7 s with the single-mass arm moved to the second group (which was the better grouping,
    # 33.0–35.6 s against 41.3–44.9 s, while the three-mass arm's moves commanded at run time compiled the
    # loop a second time). A design not named here joins the first group.
    first = ("three-mass-arm", "two-mass-observer", "feliu-single-mass")
    second = ("elbow-pick-place", "hwang-3dof", "hwang-taught-seam", "feliu-two-mass")
    by_name = {p.stem: p for p in SHIPPED}
    groups = [
        [by_name[n] for n in first if n in by_name] + [p for p in SHIPPED if p.stem not in first + second],
        [by_name[n] for n in second if n in by_name],
    ]
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "workbench", "verify", *g, "--out", out],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            cwd=DESIGNS.parent,
        )  # fmt: skip
        for g in groups
        if g
    ]
    for p in procs:
        _, err = p.communicate(timeout=600)
        assert p.returncode == 0, err


@pytest.fixture(scope="session")
def reports(tmp_path_factory):
    """``workbench verify`` once on every shipped design into a temporary reports folder, once per session
    (shared by the report tests and the golden comparison, in every xdist worker; read, never written)."""
    return shared_once(tmp_path_factory, "reports", verify_shipped)


class Run:
    def __init__(self, code: int, out: str, err: str) -> None:
        self.code, self.out, self.err = code, out, err

    def __repr__(self) -> str:
        return f"Run(code={self.code}, err={self.err!r})"


@pytest.fixture()
def cli(tmp_path, monkeypatch, capsys):
    """Run ``workbench ARGS`` through the real entry point (its one error path),
    in-process, inside tmp_path, 100 columns, no colour. Returns a :class:`Run`."""
    import sys

    from workbench.cli.app import main

    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("COLUMNS", "100")
    monkeypatch.setenv("NO_COLOR", "1")

    def run(*args: str) -> Run:
        capsys.readouterr()
        monkeypatch.setattr(sys, "argv", ["workbench", *map(str, args)])
        try:
            main()
            code = 0
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        captured = capsys.readouterr()
        return Run(code, captured.out, captured.err)

    return run


def run_main(args, cwd, env=None):
    """Run the real console entry point in a subprocess: exit code, stdout, stderr."""
    import subprocess
    import sys

    e = dict(os.environ, NO_COLOR="1", COLUMNS="100")
    e.update(env or {})
    p = subprocess.run(
        [sys.executable, "-m", "workbench", *map(str, args)], cwd=cwd, env=e, capture_output=True, text=True, timeout=300
    )
    return p.returncode, p.stdout, p.stderr


class Started:
    """A ``workbench`` subprocess started by :func:`start_until`, stopped at an observable event."""

    def __init__(self, proc, lines: list[str], stdout) -> None:
        self.proc, self.lines, self._stdout = proc, lines, stdout

    def finish(self, timeout: float = 120) -> tuple[int, str, str]:
        """Wait for the end: exit code, stdout, the whole of stderr."""
        _, err = self.proc.communicate(timeout=timeout)
        self._stdout.seek(0)
        return self.proc.returncode, self._stdout.read(), "".join(self.lines) + err


def start_until(args, cwd, event: str, env=None, timeout: float = 240) -> Started:
    """Start ``workbench ARGS`` with its stages as lines on stderr (``WORKBENCH_PROGRESS=lines``)
    and return once a line of stderr starts with ``event`` (the process runs on).

    It waits for that line, never for a fixed time: with empty caches (numba compiling) and
    with both cores busy it only waits longer. A process that ends before the line fails the
    test with its stderr."""
    import subprocess
    import sys
    import tempfile
    import threading

    e = dict(os.environ, NO_COLOR="1", COLUMNS="100", WORKBENCH_PROGRESS="lines")
    e.update(env or {})
    stdout = tempfile.TemporaryFile("w+")  # a file, not a pipe: nothing blocks while stderr is read
    p = subprocess.Popen(
        [sys.executable, "-m", "workbench", *map(str, args)], cwd=cwd, env=e, stdout=stdout, stderr=subprocess.PIPE, text=True
    )
    guard = threading.Timer(timeout, p.kill)  # a hung process fails the test instead of hanging the suite
    guard.start()
    lines: list[str] = []
    try:
        while True:
            line = p.stderr.readline()
            if not line:
                p.wait()
                raise AssertionError(f"ended (exit {p.returncode}) before a line {event!r}: {''.join(lines)}")
            lines.append(line)
            if line.startswith(event):
                return Started(p, lines, stdout)
    finally:
        guard.cancel()


@pytest.fixture(scope="session")
def hwang_verified():
    """Hwang's shipped design verified once in this process (the library's verify, as the CLI runs it),
    shared by the tests that read its runs."""
    import workbench

    return workbench.verify(workbench.load_design(DESIGNS / "hwang-3dof.toml"))


CHROMIUM = __import__("shutil").which("chromium") or __import__("shutil").which("chromium-browser")


def page_problems(page: Path, assets: Path, tmp_path: Path) -> list[str]:
    """Render ``page`` (its plotly beside it in ``assets``) in headless Chromium at 1280 px: the console's
    errors, a blank screenshot, and what CLIP_CHECK finds in the page (a clipped tick or title, an
    axis title without its unit, overlapping annotations, a page wider than the window), as a list of
    problems (empty: none)."""
    import json
    import re
    import shutil
    import subprocess

    from PIL import Image

    shutil.copytree(assets, tmp_path / "assets")
    folder = tmp_path / "page"
    folder.mkdir()
    (folder / "index.html").write_text(page.read_text().replace("</body>", CLIP_CHECK + "</body>"))
    shot = tmp_path / "shot.png"
    p = subprocess.run(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         f"--user-data-dir={tmp_path / 'profile'}", "--enable-logging=stderr", "--v=0", "--window-size=1280,1600",
         "--virtual-time-budget=20000", f"--screenshot={shot}", "--dump-dom", (folder / "index.html").as_uri()],
        capture_output=True, text=True, timeout=600, env=dict(os.environ, HOME=str(tmp_path)),
    )  # fmt: skip
    problems = [ln for ln in p.stderr.splitlines() if "CONSOLE" in ln and ("Uncaught" in ln or "Error" in ln)]
    img = Image.open(shot).convert("L")
    lo, hi = img.getextrema()
    small = img.resize((120, 160))
    colours = len(set(small.get_flattened_data() if hasattr(small, "get_flattened_data") else small.getdata()))
    if hi - lo <= 50 or colours <= 10:
        problems.append("the screenshot is blank")
    m = re.search(r"<title>CHECK:(.*?)</title>", p.stdout, re.S)
    if not m:
        return [*problems, "the page's check did not run: " + p.stderr[-500:]]
    return problems + json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&"))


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
    var notes = Array.prototype.map.call(gd.querySelectorAll('.annotation-text'), function (el) { return el.getBoundingClientRect(); });
    for (var i = 0; i < notes.length; i++) for (var j = i + 1; j < notes.length; j++) {
      var a = notes[i], b = notes[j];
      if (a.width && b.width && a.left < b.right && b.left < a.right && a.top < b.bottom && b.top < a.bottom)
        bad.push(gd.id + ' annotations overlap');
    }
  });
  // the page itself never scrolls sideways: a wide table scrolls inside its own box
  if (document.documentElement.scrollWidth > window.innerWidth + 1)
    bad.push('the page is ' + document.documentElement.scrollWidth + ' px wide in a ' + window.innerWidth + ' px window');
  document.title = 'CHECK:' + JSON.stringify(bad);
}, 1000); });
</script>"""


def replay_identification(spec, csv_path, ticks: int, encoder: float = 0.0) -> None:
    """Drive the numpy controller objects (``InnerLoop.step`` with the compensation (4), ``ArmBatch.step``)
    with the θ_mr of an identification record ``verify`` wrote, and assert they reproduce its θ_m (as an
    encoder of count ``encoder`` reads it; 0: exactly) and its current at each of the first ``ticks``."""
    import numpy as np

    from workbench.control.arm_controller import inner_loop
    from workbench.identification.data import read_table
    from workbench.sim.arm import arm_batch

    arm, motor = spec.arm, spec.motor
    tab = read_table(csv_path)
    ref = tab.columns["motor_ref"]
    meas = np.column_stack([tab.columns[f"theta_{j + 1}_measured"] for j in range(arm.n)])
    il = inner_loop(spec)
    plant = arm_batch(
        np.asarray(arm.masses, dtype=float)[None, :], arm.stiffness, arm.input, arm.coupling, motor.inertia, motor.viscous,
        motor.torque_constant, np.array([spec.excitations[0].coulomb]), np.array([1.0]), spec.inner.period,
    )  # fmt: skip
    st, ist = plant.initial(), il.initial_state()
    for k in range(ticks):
        th_m = encoder * np.floor(st.z[0, 0:1] / encoder + 0.5) if encoder > 0 else st.z[0, 0:1]
        assert th_m[0] == pytest.approx(tab.columns["motor"][k], rel=1e-12, abs=1e-15), k
        ist, _, cur = il.step(ist, ref[k : k + 1], th_m, meas[k][None, :])
        assert cur[0] == pytest.approx(tab.columns["current"][k], rel=1e-12, abs=1e-15), k
        st = plant.step(st, cur)
