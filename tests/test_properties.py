"""Issue 8: property tests over random arms (hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import DESIGNS
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import linalg

from workbench.errors import DesignError, WorkbenchError
from workbench.plants.beam import beam_model
from workbench.plants.geometry import arm_matrices_from_geometry
from workbench.sim.estimators import ESTIMATORS, estimate, estimator_init, estimator_update
from workbench.spec.schema import ArmSpec
from workbench.stages.load import parse_design
from workbench.synthesis.feedforward import optimal_feedforward
from workbench.synthesis.lqr import outer_lqr

# derandomize: the same examples on every run, so that CI cannot fail on a draw no one has seen
SETTINGS = settings(max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def arms(draw):
    n = draw(st.integers(1, 5))
    lengths = np.array([10 ** draw(st.floats(-1.5, 0.0)) for _ in range(n)])
    masses = np.array([10 ** draw(st.floats(-3.0, 1.0)) for _ in range(n)])
    EI = 10 ** draw(st.floats(-1.0, 2.0))
    A, B, h = arm_matrices_from_geometry(lengths, EI)
    return ArmSpec(masses=masses, stiffness=A, input=B, coupling=h, lengths=lengths, EI=EI)


@SETTINGS
@given(arms())
def test_lqr_on_random_arms(arm):
    # (13): the closed loop is stable, the Riccati residual small, Λ equal to scipy's solution.
    model = beam_model(arm)
    n = arm.n
    R1 = np.diag(np.r_[np.ones(n), np.zeros(n)])
    res = outer_lqr(model, R1, 1.0)
    assert np.all(res.closed_loop_poles.real < 0)
    # Small residual, or the design says so (issue 8: numerical honesty): past 1e-8 it is warned about.
    from workbench.spec.schema import DesignSpec, Meta, OuterSpec
    from workbench.synthesis.pipeline import CONDITION_BOUND, _warnings

    spec = DesignSpec(
        path="p", meta=Meta("p", "p", "flexible-arm", "", ""), arm=arm, outer=OuterSpec(period=0.006, R1=R1, R2=1.0)
    )
    warnings = _warnings(spec, model, res)
    if res.riccati_residual > 1e-8:
        assert any("Riccati" in w for w in warnings)
    if np.linalg.cond(res.riccati) <= CONDITION_BOUND:  # an ill-conditioned X is warned about instead
        assert res.riccati_residual < 1e-3
    else:
        assert any("ill-conditioned" in w for w in warnings)
    X = linalg.solve_continuous_are(model.A, model.B, R1, np.array([[1.0]]))
    np.testing.assert_allclose(res.gain, (model.B.T @ X).ravel(), rtol=1e-3, atol=1e-6 * max(1.0, np.max(np.abs(res.gain))))


@SETTINGS
@given(arms())
def test_feedforward_on_random_arms(arm):
    # (12): value 1 at s = 0 and a triple zero of 1 − g_n·ĝ_n, whatever the NMP zeros.
    model = beam_model(arm)
    try:
        f = optimal_feedforward(model)
    except DesignError:  # a tip zero on the imaginary axis: no bounded inverse, reported as such
        assert model.imaginary_zeros.size
        return
    assert f.filter(0.0) == pytest.approx(1.0, abs=1e-9)
    assert np.max(f.low_order_residual) < 1e-8
    assert len(f.nmp_zeros) == int(np.sum(model.tip_zeros.real > 0))


@SETTINGS
@given(
    st.sampled_from(ESTIMATORS),
    st.floats(1e-3, 1e3),
    st.floats(-10, 10).filter(lambda c: abs(c) > 1e-3),
    st.integers(1, 7).map(lambda k: 2 * k + 1),
)
def test_estimators_exact_on_model_data(kind, m, c, fit):
    # Sec. 5.1: θ_n = c t² from rest with f = 2mc satisfies (1)'s tip row exactly; every estimator returns m.
    T = 0.003
    s = estimator_init(kind, 1, T, fit=fit)
    for k in range(60):
        s = estimator_update(s, np.array([c * (k * T) ** 2]), np.array([2 * m * c]))
    assert estimate(s)[0] == pytest.approx(m, rel=1e-7)


VALID = (DESIGNS / "feliu-two-mass.toml").read_text()
TOKENS = [
    '"x"',
    "0",
    "-1",
    "1e400",
    "nan",
    "inf",
    "[]",
    "[[1]]",
    "{}",
    "true",
    "[1, 2, 3]",
    '"flexible-arm"',
    "[",
    "= =",
    "[[check]]",
    "[arm]",
]


@SETTINGS
@given(st.data())
def test_parser_raises_only_its_own_errors(data):
    # Random edits of a valid design: the parser either accepts the file or raises a WorkbenchError.
    lines = VALID.splitlines()
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, len(lines) - 1))
        action = data.draw(st.sampled_from(["delete", "value", "duplicate", "garble"]))
        if action == "delete":
            del lines[i]
        elif action == "duplicate":
            lines.insert(i, lines[i])
        elif action == "value" and "=" in lines[i]:
            key = lines[i].split("=", 1)[0]
            lines[i] = f"{key}= {data.draw(st.sampled_from(TOKENS))}"
        else:
            lines[i] = data.draw(st.sampled_from(TOKENS))
        if not lines:
            break
    try:
        parse_design("\n".join(lines), "fuzz.toml")
    except WorkbenchError as exc:
        assert exc.line().startswith("fuzz.toml")
