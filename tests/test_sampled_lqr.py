"""Issue 29, item 1: Λ designed on the whole sampled loop (``[outer] method = "sampled"``).

The closed-form case first: with the whole state fed back (S = I) and the cost at the samples,
the optimal static gain of the sampled cost is the discrete LQR's (python-control's ``dlqr``),
whatever the initial covariance. Then the design model against the loop analysis, the exact
gradient against finite differences, optimality, and what the sampled design does on the
shipped arms (the numbers README quotes)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import DESIGNS

import workbench
from workbench.analysis.period_map import OuterDesignModel, outer_design_model, sampled_loop
from workbench.control.arm_controller import inner_loop, outer_controller
from workbench.synthesis.lqr import LQRResult
from workbench.synthesis.sampled_lqr import sampled_cost, sampled_lqr


def _full_state_model(F, G, T):
    n = F.shape[0]
    eye = np.eye(n)
    return OuterDesignModel(
        period=T, inner_period=T, states=tuple(f"x{i}" for i in range(n)), F=F, G=G, S=eye,
        M=eye[None], N=np.zeros((1, n)), Px=eye, E=eye,
    )  # fmt: skip


def test_full_state_feedback_is_the_discrete_lqr():
    import control as ct

    T = 0.01
    A = np.array([[0.0, 1.0], [-4.0, -0.2]])  # a lightly damped mode, sampled with a ZOH
    B = np.array([[0.0], [1.0]])
    d = ct.c2d(ct.ss(A, B, np.eye(2), 0), T)
    F, G = np.asarray(d.A), np.asarray(d.B)[:, 0]
    R1, R2 = np.diag([3.0, 0.5]), 0.2
    K, _, _ = ct.dlqr(F, G[:, None], T * R1, T * R2)
    start = LQRResult(
        gain=np.asarray(K)[0] * 0.7, closed_loop_poles=np.zeros(2), riccati=np.eye(2), riccati_residual=0.0, R1=R1, R2=R2
    )
    plant = type("P", (), {"A": A, "B": B})()
    r = sampled_lqr(_full_state_model(F, G, T), start, plant)
    np.testing.assert_allclose(r.gain, np.asarray(K)[0], rtol=1e-7)  # dlqr's Riccati solve vs BFGS + Newton
    assert r.cost <= r.cost_continuous and r.gradient_norm < 1e-7


@pytest.fixture(scope="module", params=["feliu-two-mass", "three-mass-arm"])
def arm(request):
    # the designs with the continuous (13) (the three-mass file is designed sampled): the start of the sampled design
    spec = workbench.load_design(DESIGNS / f"{request.param}.toml", overrides={"outer.method": "continuous"})
    res = workbench.design(spec, optimise=False)
    ol = outer_controller(res)
    return spec, res, inner_loop(spec), ol, outer_design_model(spec, inner_loop(spec), ol.period, ol.delay)


def test_the_design_model_is_the_analysed_loop(arm):
    spec, res, il, ol, model = arm
    Phi = sampled_loop(spec, il, ol).matrix
    assert model.states == sampled_loop(spec, il, ol).states
    np.testing.assert_allclose(model.closed(ol.gain), Phi, rtol=0, atol=1e-12 * np.max(np.abs(Phi)))


def test_the_gradient_is_exact(arm):
    spec, res, il, ol, model = arm
    L = np.asarray(ol.gain)
    J, g = sampled_cost(model, spec.outer.R1, spec.outer.R2, L, gradient=True)
    h = 1e-4 * np.maximum(np.abs(L), 1e-3)  # J is round-off-limited near ρ = 1 (~1e-11): smaller steps measure that
    fd = [
        (
            sampled_cost(model, spec.outer.R1, spec.outer.R2, L + hi * e)
            - sampled_cost(model, spec.outer.R1, spec.outer.R2, L - hi * e)
        )
        / (2 * hi)
        for hi, e in zip(h, np.eye(L.size), strict=True)
    ]
    # central differences: error ~ h²·J''' (measured 6e-6 relative at this h) and J's round-off / h
    np.testing.assert_allclose(g, fd, rtol=1e-4, atol=1e-5 * np.max(np.abs(g)))


def test_the_sampled_gain_is_a_minimum_and_beats_the_continuous_one(arm):
    spec, res, il, ol, model = arm
    r = sampled_lqr(model, res.outer, res.plant)
    assert r.cost < r.cost_continuous and r.spectral_radius < 1
    R1, R2 = spec.outer.R1, spec.outer.R2
    for e in np.eye(r.gain.size):
        for s in (-1, 1):
            assert sampled_cost(model, R1, R2, r.gain * (1 + s * 1e-3 * e)) >= r.cost * (1 - 1e-12)


def test_a_sampled_design_is_analysed_with_its_own_gain(cli):
    import json

    rr = cli("design", DESIGNS / "feliu-two-mass.toml", "--set", "outer.method=sampled", "--json")
    assert rr.code == 0, rr.err
    d = json.loads(rr.out)
    s = d["outer"]["sampled"]
    assert d["outer"]["method"] == "sampled" and s["start"] == "continuous"
    assert d["loop"]["spectral_radius"] == pytest.approx(s["spectral_radius"], rel=1e-12)
    # the two-mass arm (docs/explanation/decisions.md, "The tip loop on the loop that runs"): the continuous (13) leaves 12.4° at θ_mr;
    # the same weights on the sampled loop: gain ×3.3 / 52° at θ_mr, ×2.27 / 31.6° at the current
    m = d["loop"]["margins"]
    assert m["reference"]["gain_margin"] > 3.0 and m["reference"]["phase_margin"] > 45
    assert m["current"]["gain_margin"] > 2.0 and m["current"]["phase_margin"] > 30
    assert s["spectral_radius"] < s["spectral_radius_continuous"]


def test_the_paper_weighting_on_three_masses_is_stabilised(cli):
    # Sec. 6.2.2's pattern on the three-mass arm with the paper's motor loop (the shipped file's is tuned):
    # the continuous Λ makes the sampled loop unstable (ρ = 1.028); the sampled design starts from the
    # nearest stabilising Λ and stays stable.
    import json

    paper = ("--set", "inner.A=[17.442,-2.442]", "--set", "inner.coupling_gain=1", "--set", "outer.R2=1")
    rr = cli("design", DESIGNS / "three-mass-arm.toml", *paper, "--set", "outer.R1=[1,1,2,0,0,0]", "--json")
    assert rr.code == 0, rr.err
    s = json.loads(rr.out)["outer"]["sampled"]
    assert s["start"] == "stabilised" and s["cost_continuous"] is None
    assert s["spectral_radius_continuous"] > 1.02 and s["spectral_radius"] < 0.98


@pytest.mark.parametrize(
    "design, method, line",
    [
        (
            "feliu-single-mass.toml",
            "sampled",
            "'sampled' designs Λ on the whole sampled loop: it needs [motor] and [inner], and no [outer.pd]",
        ),
        ("feliu-two-mass.toml", "discrete", "outer.method: 'discrete'"),
    ],
)
def test_a_sampled_design_needs_the_loop(cli, design, method, line):
    r = cli("design", DESIGNS / design, "--set", f"outer.method={method}", "--no-optimise")
    assert r.code == 2 and r.err.count("\n") == 1 and line in r.err, r.err


def test_a_pole_placement_retune_on_a_sampled_design_is_warned():
    # the two-mass file's adaptive-133g re-places the poles of (14) at the estimate: with Λ designed on the
    # sampled loop those are not the loop's poles, and verify says so
    from workbench.kinds.flexible_arm.verify import retune_warnings

    spec = workbench.load_design(DESIGNS / "feliu-two-mass.toml", overrides={"outer.method": "sampled"})
    w = retune_warnings(spec, workbench.design(spec, optimise=False))
    assert len(w) == 1 and w[0].startswith("scenario adaptive-133g: retune 'poles'")
    paper = workbench.load_design(DESIGNS / "feliu-two-mass.toml")
    assert retune_warnings(paper, workbench.design(paper, optimise=False)) == []
