"""Issue 29, item 6: the sampled loop that decides stability as python-control objects, and an
unstable loop's mode named."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from conftest import DESIGNS

import workbench

#: The three-mass arm with the paper's motor loop and the continuous LQR (13) (the shipped file is tuned).
PAPER_LOOPS = (
    "--set",
    "outer.method=continuous",
    "--set",
    "inner.A=[17.442,-2.442]",
    "--set",
    "inner.coupling_gain=1",
    "--set",
    "outer.R2=1",
)


@pytest.fixture(scope="module", params=["feliu-two-mass", "three-mass-arm", "feliu-single-mass"])
def analysed(request):
    return workbench.design(workbench.load_design(DESIGNS / f"{request.param}.toml"), optimise=False).loop


def test_the_loop_is_a_statespace(analysed):
    import control as ct

    L = analysed.loop
    sys = L.system()
    assert isinstance(sys, ct.StateSpace) and sys.dt == L.period and sys.nstates == len(L.states)
    assert sys.input_labels == ["theta_mr", "current"] and sys.output_labels[:3] == ["tip", "theta_m", "current"]
    np.testing.assert_allclose(np.sort_complex(sys.poles()), np.sort_complex(L.poles), atol=1e-12)
    # the closed loop holds a constant motor-reference offset: the tip settles (a stable loop, DC gain finite)
    dc = ct.dcgain(sys)
    assert np.all(np.isfinite(dc))
    r = ct.step_response(sys, T=np.arange(0, 400) * L.period, input=0)
    assert np.isfinite(r.outputs).all()


def test_ct_margin_is_the_workbench_margin(analysed):
    import control as ct

    m = analysed.margins["reference"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # python-control says when it falls back to its frequency-response method
        gms, pms, *_ = ct.stability_margins(analysed.loop.loop_transfer(), returnall=True)
    gms = [g for g in np.atleast_1d(gms) if np.isfinite(g)]
    # the nearest gain > 1 that destabilises (python-control interpolates its crossover: within 1e-5).
    # Not the one below 1: on the two-mass loop python-control's frequency-response fallback reports
    # 0.0587 and misses the crossover at 40.39 rad/s where L = −12.44: the period map's ρ(Φ(k)) crosses 1
    # at k = 0.0804, and the loop is already unstable at 0.0587 (ρ = 1.0003).
    assert min(abs(g / m.gain_margin - 1) for g in gms) < 1e-5, (m.gain_margin, gms)
    # the phase margin: python-control's smallest |PM| over the crossovers (its frequency-response
    # interpolation: measured within 5e-6 relative of the bisection on the period map)
    assert min(abs(p) for p in np.atleast_1d(pms)) == pytest.approx(m.phase_margin, rel=1e-4)


def test_the_current_break_has_no_siso_margin(analysed):
    with pytest.raises(ValueError, match="periodic"):
        analysed.loop.loop_transfer("current")


def test_an_unstable_loop_names_its_mode(cli):
    import json

    r = cli("design", DESIGNS / "three-mass-arm.toml", *PAPER_LOOPS, "--set", "outer.R1=[1,1,2,0,0,0]", "--json")
    assert r.code == 0, r.err
    d = json.loads(r.out)
    mode = d["loop"]["unstable_mode"]
    # Sec. 6.2.2's weighting on the three-mass arm with the paper's loops: the first flexible mode (16.3 Hz) goes unstable
    assert mode["frequency_hz"] == pytest.approx(16.34, abs=0.01) and mode["damping"] < 0
    assert {name for name, _ in mode["states"]} >= {"Θ_1", "Θ̇_1"}
    assert any("the mode at 16.34 Hz" in w and "lives in" in w for w in d["warnings"])
    assert json.loads(cli("design", DESIGNS / "three-mass-arm.toml", "--json").out)["loop"]["unstable_mode"] is None


def test_the_records_print_short(analysed):
    # issue 31, item 8: a record holding curves prints as a line of its figures, not thousands of numbers
    assert len(repr(analysed)) < 200 and len(repr(analysed.margins)) < 400 and len(repr(analysed.loop)) < 100
    assert "phase" in repr(analysed.margins["reference"])
