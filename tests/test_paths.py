"""Issue 26: the paths of workbench.paths — arc length, the moving frame where Frenet fails, its
derivatives, the speed profiles — and the shipped designs on non-circular paths.

Tolerances come from each computation's order: central differences of step h carry O(h²)
truncation and ε/h round-off; the double reflection is globally O(Δs⁴) (Wang et al. 2008); the
spline's arc length is an 8-point Gauss–Legendre quadrature (ARC_TOL).
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from conftest import DESIGNS

import workbench
import workbench.kinds
from workbench.paths import RMF_STEP, parse_path
from workbench.paths.spline import ARC_TOL, spline_through
from workbench.paths.timing import PROFILES, duration_for_speed, speed_profile
from workbench.spec.reader import Table
from workbench.synthesis.trajectory import moving_frame, reference

CORNER = {"kind": "polyline", "points": [[0.0, 0.0, 0.0], [0.2, 0.0, 0.0], [0.2, 0.2, 0.1], [0.0, 0.2, 0.3]], "blend": 0.03}
# an S in the xy plane (an inflection at x = 0.15) rising in z
S_CURVE = {
    "kind": "spline",
    "points": [[0.0, 0.0, 0.0], [0.05, 0.04, 0.01], [0.1, 0.03, 0.02], [0.2, -0.03, 0.03], [0.25, -0.04, 0.04], [0.3, 0.0, 0.05]],
}


def path(d: dict):
    t = Table(dict(d), "trajectory", "<test>")
    p = parse_path(t)
    t.finish()
    return p


def _steps_within_curvature(p, s):
    """|ΔJ_s| between consecutive samples against the rotation the curvature allows: every row turns at
    most at κ per metre (T' = κN; the RMF's U' = −(U·T')T, |U'| ≤ κ; V likewise), so
    |ΔJ| ≤ max κ over the step × Δs (+ round-off)."""
    J, _, _ = p.frame(s)
    kappa = p.curvature(s)
    step = np.max(np.abs(np.diff(J, axis=0)), axis=(1, 2))
    allowed = np.maximum(kappa[1:], kappa[:-1]) * np.diff(s) * 1.01 + 1e-12
    return step, allowed


def test_frame_is_continuous_on_straight_legs_and_through_the_blends():
    # Along the first straight leg the frame does not move at all; into and out of each blend it turns
    # no faster than the arc's curvature allows — no jump at any of the eight piece boundaries.
    p = path(CORNER)
    s = np.linspace(0.0, p.length, 40001)
    step, allowed = _steps_within_curvature(p, s)
    assert np.all(step <= allowed), float(np.max(step - allowed))
    first = p.pieces[0]
    straight = s < first[0] + first[1]
    J = p.frame(s[straight])[0]
    assert np.max(np.abs(J - J[0])) < 1e-12  # constant on the straight leg
    # the boundaries are in the samples: the largest step is the arc's κ·Δs, not a jump
    assert step.max() < 1.01 * (1 / 0.03) * (s[1] - s[0])


def test_rmf_on_an_arc_is_the_exact_rotation_minimising_frame():
    # On a circular arc the RMF is the rigid rotation about the arc's axis; started from the arc's inward
    # normal (the path's first bend), U stays the inward normal. Double reflection with Δs ≤ RMF_STEP:
    # O(Δs⁴) globally, measured below 1e-10.
    p = path(CORNER)
    start, length = p.pieces[1][0], p.pieces[1][1]
    assert p.pieces[1][2]  # the first arc
    s = np.linspace(0.0, start + length, 2001)
    on_arc = (s > start) & (s < start + length)
    J = p.frame(s)[0][on_arc]
    _, _, r2, _ = p.point(s[on_arc])
    inward = r2 / np.linalg.norm(r2, axis=1, keepdims=True)
    assert np.max(np.abs(J[:, 1] - inward)) < 1e-10
    assert RMF_STEP <= 1e-3


def test_frame_is_continuous_through_the_spline_inflection_where_frenet_flips():
    p = path(S_CURVE)
    s = np.linspace(0.0, p.length, 20001)
    step, allowed = _steps_within_curvature(p, s)
    assert np.all(step <= allowed)
    # Frenet's principal normal T'/|T'| turns over at the inflection: a jump of nearly 2 in one step.
    _, _, r2, _ = p.point(s)
    N = r2 / np.linalg.norm(r2, axis=1, keepdims=True)
    assert np.max(np.linalg.norm(np.diff(N, axis=0), axis=1)) > 1.5
    J = p.frame(s)[0]
    assert np.max(np.abs(np.einsum("nij,nkj->nik", J, J) - np.eye(3))) < 1e-12  # orthonormal
    assert np.allclose(np.linalg.det(J), 1.0, atol=1e-12)  # right-handed


@pytest.mark.parametrize(
    "d",
    [
        {"radius": 0.1, "center": [0.3, 0.3, 0.4], "alpha_deg": 30.0, "beta_deg": 60.0},
        {"kind": "helix", "radius": 0.08, "center": [0.3, 0.3, 0.4], "pitch": 0.05, "turns": 1.5, "alpha_deg": 20.0},
        {"kind": "line", "start": [0.2, 0.3, 0.4], "end": [0.3, 0.2, 0.5]},
        CORNER,
        S_CURVE,
        {**S_CURVE, "closed": True},
    ],
    ids=["circle", "helix", "line", "polyline", "spline", "closed-spline"],
)
def test_the_derivatives_agree_with_finite_differences(d):
    # dr/ds, d²r/ds² and dJ_s/ds, d²J_s/ds² against central differences of r(s) and J_s(s) (step h = 1e-5 m),
    # away from the points where the polyline's curvature and the spline's third derivative step (there the
    # difference straddles the step). A central difference of the n-th derivative errs by h²/6 times the
    # (n+3)-th; on a unit-speed curve those scale as K^(n+2) with K ≈ twice the largest curvature, so the
    # tolerance is h²·K^(n+2) (the closed S-curve turns through a 7 mm radius: K ≈ 280 /m).
    p = path(d)
    h = 1e-5
    rng = np.random.default_rng(26)
    s = np.sort(rng.uniform(0.05 * p.length, 0.95 * p.length, 40))
    if d.get("kind") == "polyline":
        ends = np.array([pc[0] for pc in p.pieces[1:]])
        s = s[np.min(np.abs(s[:, None] - ends[None]), axis=1) > 10 * h]
    if d.get("kind") == "spline":
        u = p.parameter(s)
        knots = p.spline.x
        s = s[np.min(np.abs(u[:, None] - knots[None]), axis=1) > 10 * h]
    grid = np.sort(np.concatenate([s - h, s, s + h]))  # the RMF integrates along increasing s
    r, r1, r2, _ = p.point(grid)
    J, J1, J2 = p.frame(grid)
    i = np.searchsorted(grid, s)
    lo, hi = i - 1, i + 1
    K = 2 * float(np.max(p.curvature(np.linspace(0, p.length, 20001)))) + 1.0
    tol = lambda n: h**2 * K ** (n + 2) + 1e-9 * K**n  # noqa: E731  (+ round-off ε/h, generously)
    np.testing.assert_allclose((r[hi] - r[lo]) / (2 * h), r1[i], atol=tol(1))
    np.testing.assert_allclose((r1[hi] - r1[lo]) / (2 * h), r2[i], atol=tol(2))
    np.testing.assert_allclose((J[hi] - J[lo]) / (2 * h), J1[i], atol=tol(2))
    np.testing.assert_allclose((J1[hi] - J1[lo]) / (2 * h), J2[i], atol=tol(3))
    np.testing.assert_allclose(np.linalg.norm(r1, axis=1), 1.0, atol=1e-9)  # parametrised by arc length


def test_time_derivatives_of_the_frame_agree_with_finite_differences_of_J_s():
    # J̇_s = J_s'·ṡ and J̈_s = J_s''·ṡ² + J_s'·s̈ of the reference against central differences in time
    # (h = 1e-4 s) of the reference's own J_s, on the shipped taught seam (a spline with an inflection).
    spec = workbench.load_design(DESIGNS / "hwang-taught-seam.toml")
    tr = spec.trajectory
    t = np.linspace(0.4, 4.6, 15)
    h = 1e-4
    R0, Rp, Rm = (reference(tr, t + d) for d in (0.0, h, -h))
    np.testing.assert_allclose((Rp.Js - Rm.Js) / (2 * h), R0.dJs, atol=1e-7)
    np.testing.assert_allclose((Rp.dJs - Rm.dJs) / (2 * h), R0.ddJs, atol=1e-5)
    np.testing.assert_allclose((Rp.r - Rm.r) / (2 * h), R0.dr, atol=1e-9)
    np.testing.assert_allclose((Rp.dr - Rm.dr) / (2 * h), R0.ddr, atol=1e-7)


def test_the_circle_is_the_helix_of_pitch_zero_and_its_frame_is_49():
    c = path({"radius": 0.1, "center": [0.3, 0.3, 0.4], "alpha_deg": 30.0, "beta_deg": 60.0})
    s = np.array([0.0, 0.07, 0.3])
    J = c.frame(s)[0]
    for k, sk in enumerate(s):
        np.testing.assert_allclose(J[k], moving_frame(sk / 0.1, np.radians(30), np.radians(60)), atol=1e-15)
    assert c.length == pytest.approx(2 * np.pi * 0.1, rel=1e-15)


def test_spline_arc_length_to_its_stated_tolerance():
    # The arc length by the workbench's quadrature against one four times finer (32 sub-intervals a knot
    # interval): within ARC_TOL of the length; u(s) inverts s(u) to 1e-12 of the length.
    from scipy.integrate import quad

    P = np.array(S_CURVE["points"])
    sp = spline_through(P, closed=False)
    fine = sum(
        quad(lambda u: np.linalg.norm(sp.spline(u, 1)), a, b, epsabs=1e-14, epsrel=1e-13, limit=200)[0]
        for a, b in zip(sp.spline.x[:-1], sp.spline.x[1:], strict=True)
    )
    assert abs(sp.length - fine) <= ARC_TOL * fine
    s = np.linspace(0, sp.length, 101)
    assert np.max(np.abs(sp._arc(sp.parameter(s)) - s)) <= 1e-12 * sp.length


@pytest.mark.parametrize("profile", PROFILES)
def test_speed_profiles_cover_the_length_at_rest_at_both_ends(profile):
    L, T, ramp = 0.7, 5.0, 1.2
    t = np.linspace(0, T + 1, 60001)
    s, v, a = speed_profile(t, L, T, ramp, profile)
    assert s[0] == 0 and v[0] == 0 and s[-1] == pytest.approx(L, rel=1e-14) and v[-1] == 0
    dt = t[1] - t[0]
    np.testing.assert_allclose(np.gradient(s, dt), v, atol=1e-4)
    assert np.max(np.abs(np.diff(v))) < 1e-3  # the speed is continuous (a jump would be ≫ 1e-3 m/s)
    top = v.max()
    assert duration_for_speed(profile, L, top, ramp) == pytest.approx(T, rel=1e-6)


def test_a_cruise_speed_sets_the_duration(tmp_path):
    text = (DESIGNS / "elbow-pick-place.toml").read_text().replace("duration = 6.0 ", "speed = 0.2 ")
    f = tmp_path / "speed.toml"
    f.write_text(text)
    spec = workbench.load_design(f)
    tr = spec.trajectory
    assert tr.cruise_speed == pytest.approx(0.2, rel=1e-12) and tr.duration == pytest.approx(tr.length / 0.2 + 1.5, rel=1e-12)


def test_a_closed_path_repeats_and_its_frame_stays_continuous():
    d = {**CORNER, "closed": True}
    p = path(d)
    s = np.linspace(0.0, 2.5 * p.length, 30001)
    r = p.point(s)[0]
    np.testing.assert_allclose(r[0], 0.5 * (np.array(d["points"][0]) + np.array(d["points"][1])), atol=1e-15)
    step, allowed = _steps_within_curvature(p, s)
    assert np.all(step <= allowed)


def test_points_file_in_mm_equals_the_points_inline_in_m(tmp_path):
    P = np.array(S_CURVE["points"])
    (tmp_path / "taught.csv").write_text("x [mm], y [mm], z [mm]\n" + "\n".join(",".join(f"{1e3 * x:.6f}" for x in p) for p in P))
    t = Table({"kind": "spline", "points_file": "taught.csv"}, "trajectory", str(tmp_path / "d.toml"))
    a = parse_path(t)
    b = path(S_CURVE)
    assert a.length == pytest.approx(b.length, rel=1e-12)
    assert a.source == "taught.csv"


def test_shipped_non_circular_designs_beat_fixed_gains(reports):
    # Done-when of issue 26: a polyline with blends and a spline through waypoints, tracked by (47): checks
    # pass, the maximum deviation reported like the circle's, below the fixed-gain baseline's on the path.
    for name in ("elbow-pick-place", "hwang-taught-seam"):
        d = json.loads((reports / name / "verify.json").read_text())
        assert d["passed"]
        sc = {s["name"]: s for s in d["scenarios"]}
        assert sc["free-simplified"]["max_error_mm"] < sc["free-fixed"]["max_error_mm"]
        assert d["trajectory"]["kind"] in ("polyline", "spline")
        rows = d["study"]["runs"]
        for dur in d["study"]["durations"]:
            by = {r["law"]: r["max_error_mm"] for r in rows if r["duration"] == dur}
            assert by["simplified"] < by["fixed"] and by["full"] < by["fixed"]


ELBOW = workbench.load_design(DESIGNS / "elbow-pick-place.toml")
SHORT_ELBOW = replace(ELBOW, trajectory=replace(ELBOW.trajectory.retimed(3.0), hold=0.2), study=None)


def test_sweep_over_the_speed_and_the_blend_redesigns_each_sample():
    # Item 7: speed and blend are path scalars; each sample is the design file with that value (its own
    # joint path), compared with its baseline on the same path. A sample equals verify of that file.
    from workbench.sim.manipulator import simulate_manipulator

    res = workbench.sweep(SHORT_ELBOW, "free-simplified", [("speed", 0.2, 0.4), ("blend", 0.03, 0.08)], 4, grid=True, jobs=1)
    assert res.params.shape == (4, 2) and bool(np.all(res.figures["stable"]))
    k = int(np.flatnonzero((res.params[:, 0] == 0.4) & (res.params[:, 1] == 0.03))[0])
    one = workbench.kinds.of(SHORT_ELBOW).variant(SHORT_ELBOW, "blend", 0.03)
    one = replace(one, trajectory=one.trajectory.at_speed(0.4))
    d = workbench.design(one)
    b = simulate_manipulator(d, loads=[0.0, 0.0], units=["cm", "cm"], laws=["simplified", "fixed"], trace=False)
    mx = np.nanmax(b.deviation, axis=1) * 1e3
    assert res.figures["max_error_mm"][k] == pytest.approx(mx[0], rel=1e-9)
    assert res.figures["max_error_ratio"][k] == pytest.approx(mx[0] / mx[1], rel=1e-9)
    assert d.spec.trajectory.cruise_speed == pytest.approx(0.4, rel=1e-12)


@pytest.mark.parametrize(
    ("vary", "says"),
    [
        (("blend", 0.05, 0.2), "blend = 0.2: trajectory.blend: 0.2 m needs 0.2 m of each leg"),
        (("blend", 0.02, 0.1), "blend = 0.02: trajectory.max_acceleration: asks the hand for 11.6 m/s²"),
        (("speed", 0.1, 5.0), "speed = 5: trajectory.max_acceleration: asks the hand for"),
    ],
)
def test_a_path_range_the_path_cannot_hold_is_refused_before_anything_runs(vary, says):
    from workbench.errors import OptionError

    with pytest.raises(OptionError) as exc:
        workbench.sweep(SHORT_ELBOW, "free-simplified", [vary], 2, jobs=1)
    assert says in str(exc.value) and exc.value.key == "--vary"


def test_sweep_varies_the_load_on_a_polyline():
    res = workbench.sweep(SHORT_ELBOW, "loaded-5kg-unknown", [("load", 1.0, 5.0)], 4, grid=True, jobs=1)
    assert res.params.shape == (4, 1) and bool(np.all(res.figures["stable"]))
    assert np.all(np.diff(res.figures["max_error_mm"]) > 0)  # more unknown load, more deviation


def test_where_the_paper_draws_a_shape_is_the_registry_s():
    # The tables and pages ask the registry, never the shape's name: the circle is Hwang's Fig. 3, its
    # symbol C and its frame (49); a shape the paper does not draw has none of them.
    from workbench.paths import InThePaper, in_the_paper
    from workbench.paths.timing import SPEED_PROFILES

    assert in_the_paper("circle") == InThePaper("Fig. 3", "C", "(49)")
    assert in_the_paper("helix") == InThePaper() == in_the_paper("no-such-shape")
    assert {k: p.ramps for k, p in SPEED_PROFILES.items()} == {"cosine": True, "trapezoid": True, "minimum-jerk": False}
