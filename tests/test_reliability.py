"""Issue 8: nothing half-written (signals, concurrent runs), determinism, numerical honesty."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import pytest
from conftest import DESIGNS, run_main, start_until

TWO = DESIGNS / "feliu-two-mass.toml"
HWANG = DESIGNS / "hwang-3dof.toml"
THREE = DESIGNS / "three-mass-arm.toml"


def _start(args, cwd):
    env = dict(os.environ, NO_COLOR="1")
    return subprocess.Popen(
        [sys.executable, "-m", "workbench", *map(str, args)],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _files(folder):
    return sorted(str(f.relative_to(folder)) for f in folder.rglob("*")) if folder.exists() else []


def test_killed_run_leaves_previous_results_intact(tmp_path):
    # (the three-mass arm: a design with a report page and scenarios, the quickest to verify)
    code, _, err = run_main(["verify", THREE, "--out", "out"], tmp_path)
    assert code == 0, err
    folder = tmp_path / "out" / "three-mass-arm"
    before = {f: (folder / f).read_bytes() for f in _files(folder)}
    for sig in (signal.SIGKILL, signal.SIGINT):
        run = start_until(["verify", THREE, "--out", "out"], tmp_path, "progress: scenario adaptive-150g ")  # mid-run
        run.proc.send_signal(sig)
        code, _, err = run.finish()
        assert code == (-signal.SIGKILL if sig == signal.SIGKILL else 130), err
        left = {f: (folder / f).read_bytes() for f in _files(folder) if not f.startswith(".")}
        assert left == before  # every previous file untouched, no new one beside them
        temporaries = [f for f in _files(folder) if f.startswith(".")]
        assert temporaries == [] or sig == signal.SIGKILL  # SIGINT removes its temporary files
    code, _, err = run_main(["verify", THREE, "--out", "out"], tmp_path)
    assert code == 0, err
    assert [f for f in _files(folder) if f.startswith(".")] == []  # a killed run's temporaries are removed
    assert (folder / "verify.json").read_bytes() == before["verify.json"]  # and a new run writes the same bytes


@pytest.mark.parametrize(
    "event",
    [
        "progress: feedforward QP (OSQP) 0%",  # in or just after the OSQP solve (OSQP catches Ctrl-C itself)
        "progress: scenario adaptive-54g 0%",  # the engine starting (numba loads or compiles it)
        "progress: scenario adaptive-54g-qp 0%",  # the last scenario (the QP re-solved), then the report
    ],
)
def test_interrupt_says_so_and_exits_130(tmp_path, event):
    run = start_until(["verify", TWO, "--out", "out"], tmp_path, event)
    run.proc.send_signal(signal.SIGINT)
    code, out, err = run.finish()
    assert code == 130, err
    assert err.strip().splitlines()[-1] == "interrupted: nothing was written", err
    assert "Traceback" not in err and out == ""
    assert _files(tmp_path / "out") == []


def test_interrupt_with_empty_caches_is_130_and_the_next_run_works(tmp_path):
    # A fresh clone: the compiled closed loop and the compiled manipulator step are not there yet. Ctrl-C
    # lands in the engine's compilation (cc builds the loop in lanes; the first scenario starts it, and the
    # progress says so: it takes a second or more, and the scenarios after it longer still) and in
    # the manipulator's first scenarios (its step compiled by cc); each is 130 with nothing written, and
    # the caches stay usable.
    # (The three-mass arm: the flexible-arm engine without the QP's kernels, whose compilation would
    # only lengthen the run before the event.)
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "numba"), "XDG_CACHE_HOME": str(tmp_path / "cache")}
    for design, event in ((THREE, "progress: compiling the engine ("), (HWANG, "progress: scenarios 0%")):
        run = start_until(["verify", design, "--out", "out", "--no-report"], tmp_path, event, env=env)
        run.proc.send_signal(signal.SIGINT)
        code, _, err = run.finish()
        assert code == 130 and err.strip().splitlines()[-1] == "interrupted: nothing was written", err
        assert _files(tmp_path / "out") == []
    code, _, err = run_main(["verify", THREE, "--out", "out", "--no-report"], tmp_path, env=env)
    assert code == 0, err
    # the cache written, the next run only loads the engine: no compile stage
    code, _, err = run_main(
        ["verify", THREE, "--out", "out", "--no-report"], tmp_path, env={**env, "WORKBENCH_PROGRESS": "lines"}
    )
    assert code == 0 and "progress: scenario move 0%" in err and "compiling the engine" not in err, err


def test_osqp_interrupted_is_an_interrupt_not_a_failed_solve(two_mass, monkeypatch):
    # OSQP installs its own Ctrl-C handler while it solves and then reports "interrupted": that is
    # KeyboardInterrupt (exit 130), never a SolverError (exit 4). The signal is sent once the solve has
    # begun; whether it lands inside OSQP's loop or just after it, the result is the same.
    import threading

    import osqp

    from workbench.control.profiles import make_profile
    from workbench.control.qp_feedforward import qp_feedforward

    solve = osqp.OSQP.solve
    statuses = []

    def interrupted_solve(self, *a, **kw):
        kw["raise_error"] = False
        self.update_settings(max_iter=10**9, eps_abs=1e-300, eps_rel=1e-300, check_termination=1, time_limit=20.0)
        t = threading.Timer(0.05, os.kill, (os.getpid(), signal.SIGINT))
        t.start()
        try:
            sol = solve(self, *a, **kw)  # cannot converge: only the interrupt ends it
            statuses.append(sol.info.status)
            return sol
        finally:
            t.join()

    monkeypatch.setattr(osqp.OSQP, "solve", interrupted_solve)
    f = two_mass.spec.feedforward
    prof = make_profile(f.profile, f.distance, f.move_time, two_mass.spec.outer.period)
    with pytest.raises(KeyboardInterrupt):
        qp_feedforward(two_mass, prof, motor_max=f.motor_max, rate_max=f.rate_max, effort_weight=f.effort_weight)
    assert statuses == ["interrupted"]  # it was OSQP that caught it


def test_two_concurrent_runs_do_not_corrupt(tmp_path):
    a = _start(["verify", TWO, "--out", "out", "--json"], tmp_path)
    b = _start(["verify", TWO, "--out", "out", "--json"], tmp_path)
    oa, _ = a.communicate(timeout=300)
    ob, _ = b.communicate(timeout=300)
    assert a.returncode == 0 and b.returncode == 0
    assert oa == ob  # deterministic
    written = (tmp_path / "out" / "feliu-two-mass" / "verify.json").read_text()
    assert json.loads(written) == json.loads(oa)


def test_verify_is_deterministic(cli):
    a = cli("verify", TWO, "--json")
    b = cli("verify", TWO, "--json")
    assert a.code == 0 and a.out == b.out


@pytest.mark.skipif(not os.path.isdir("/proc/self/task") or (os.cpu_count() or 1) < 2, reason="counts Linux threads, 2+ cores")
def test_a_command_runs_blas_on_one_thread_unless_told(tmp_path):
    # The workbench's BLAS (numpy's and scipy's OpenBLAS) on one thread: an idle second thread only spins,
    # and one thread keeps a reduction's last bits independent of the core count. The user's own setting wins.
    from workbench.cli import BLAS_THREADS

    probe = (  # a product in each library, for a BLAS that starts its threads only when first used
        "import workbench.cli, numpy, scipy.linalg.blas, os; a = numpy.ones((300, 300)); a @ a; "
        "scipy.linalg.blas.dgemm(1.0, a, a); print(len(os.listdir('/proc/self/task')))"
    )
    base = {k: v for k, v in os.environ.items() if k not in BLAS_THREADS}

    def threads(**env):
        out = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, env={**base, **env}, capture_output=True, text=True)
        assert out.returncode == 0, out.stderr
        return int(out.stdout)

    assert threads() == 1
    assert threads(OPENBLAS_NUM_THREADS="2", MKL_NUM_THREADS="2") > 1


def test_ill_conditioned_arm_is_warned_about(cli, tmp_path):
    f = tmp_path / "ill.toml"
    f.write_text(
        '[design]\nname = "ill"\ntitle = "ill"\nkind = "flexible-arm"\n'
        "[arm]\nmasses = [1e-9, 1.0]\nlengths = [0.2, 0.2]\nEI = 1.0\n"
        "[outer]\nperiod = 0.006\nR1 = [1.0, 1.0, 0.0, 0.0]\nR2 = 1.0\n"
    )
    r = cli("design", f, "--json")
    assert r.code == 0, r.err
    w = json.loads(r.out)["warnings"]
    assert any("span" in x for x in w)
    r = cli("design", f)
    assert "warning:" in r.out
