"""Issue 30, item 7: `workbench sil` runs the exported C controller in its own process on an absolute
monotonic clock against the engine's plant in another, over pipes. Its timings are this machine's: a
test asserts what holds on any machine, idle or loaded — the tip equals verify's exactly when no
deadline was missed, and a missed deadline (one is forced with --stall) changes the run as the
amplifier's rule says."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from conftest import DESIGNS

import workbench

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc (on every machine here and in CI)")


@pytest.fixture(scope="module")
def two_mass_verified():
    return workbench.verify(workbench.load_design(DESIGNS / "feliu-two-mass.toml"))


def _consistent(d: dict) -> None:
    for key in ("wake", "sensors", "done", "step", "plant_us"):
        assert 0 <= d[key]["median"] <= d[key]["p99"] <= d[key]["max"], key
    assert d["ticks"] == 1333 and d["period_s"] == 0.003 and d["cpus"] >= 1 and len(d["load_before"]) == 3
    assert d["scheduling"].startswith(("SCHED_FIFO", "SCHED_OTHER"))
    assert d["missed"] == 0 or d["missed_ticks"], d
    assert (d["stall_tick"] is None) == (d["stall_missed"] is None)
    # the amplifier's rule: no miss, the engine's run to the last bits that the plant's arithmetic carries
    assert d["equal_to_verify"] == (d["tip_deviation"] <= 1e-9)
    if d["missed"] == 0 and not d["quantised"]:
        assert d["equal_to_verify"], d["tip_deviation"]


def test_the_sil_run_reports_its_jitter_and_misses(cli):
    r = cli("sil", str(DESIGNS / "feliu-two-mass.toml"), "--scenario", "nominal-133g", "--json")
    assert r.code == 0, r.err
    d = json.loads(r.out)
    assert d["design"] == "feliu-two-mass" and d["scenario"] == "nominal-133g" and d["faults"] == 0
    _consistent(d)


def test_a_missed_deadline_holds_the_current_and_shows(two_mass_verified):
    # The controller busy-waits two periods at tick 100 (0.3 s, mid-move): that tick's current comes after the
    # next deadline, the plant holds the one before over that period, and the tip leaves verify's trace.
    # A loaded machine may miss other deadlines too, before or after: only tick 100's miss is certain.
    from workbench.sil import run_sil

    r = run_sil(two_mass_verified, "nominal-133g", stall=100).as_dict()
    _consistent(r)
    assert r["stall_tick"] == 100 and r["stall_missed"] and r["missed"] >= 1
    assert not r["equal_to_verify"] and np.isfinite(r["tip_deviation"]) and r["tip_deviation"] > 1e-9


@pytest.mark.parametrize(
    "args, line",
    [
        (["designs/feliu-two-mass.toml", "--scenario", "adaptive-55g"], "no scenario 'adaptive-55g'"),
        (["designs/feliu-two-mass.toml", "--scenario", "identification"], "'identification' is an identification experiment"),
        (["designs/hwang-3dof.toml", "--scenario", "circle"], "design 'hwang-3dof'"),
    ],
)
def test_bad_sil_requests_are_one_line(cli, args, line, monkeypatch):
    monkeypatch.chdir(DESIGNS.parent)
    r = cli("sil", *args)
    assert r.code == 2 and len(r.err.strip().splitlines()) == 1 and line in r.err, r.err
