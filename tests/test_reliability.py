"""Issue 8: nothing half-written (signals, concurrent runs), determinism, numerical honesty."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

from conftest import DESIGNS, run_main

TWO = DESIGNS / "feliu-two-mass.toml"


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


def test_killed_run_leaves_previous_results_intact(tmp_path):
    code, _, err = run_main(["verify", TWO, "--out", "out"], tmp_path)
    assert code == 0, err
    target = tmp_path / "out" / "feliu-two-mass" / "verify.json"
    before = target.read_bytes()
    for sig in (signal.SIGKILL, signal.SIGINT):
        p = _start(["verify", TWO, "--out", "out"], tmp_path)
        time.sleep(1.0)  # mid-run: importing, designing or simulating
        p.send_signal(sig)
        p.wait(timeout=60)
        assert target.read_bytes() == before  # untouched or replaced whole, never partial
        json.loads(target.read_text())
        leftovers = [f for f in target.parent.iterdir() if f.name.startswith(".")]
        assert leftovers == [] or sig == signal.SIGKILL  # SIGINT cleans its temporary files
    code, _, err = run_main(["verify", TWO, "--out", "out"], tmp_path)
    assert target.read_bytes() == before  # and a new complete run writes the same bytes


def test_interrupt_says_so_and_exits_130(tmp_path):
    p = _start(["verify", TWO, "--out", "out"], tmp_path)
    time.sleep(2.0)  # past the imports: the handler of main() is in place
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    if p.returncode in (0, -signal.SIGINT):  # finished, or interrupted while shutting down after writing
        return
    assert p.returncode == 130, err
    assert err.strip().splitlines()[-1].startswith("interrupted")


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
