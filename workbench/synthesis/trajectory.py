"""Hwang 1985, Sec. 2 and 5: the desired motion along a path, its moving frame J_s (49) and
its derivatives, and the joint motion that follows it (inverse kinematics).

The path is a :class:`workbench.paths.Path` (the circle C of Fig. 3 by default): r(s) and
J_s(s) by arc length s. The speed along it is a profile of s(t) (:mod:`workbench.paths.timing`;
Fig. 4 is missing, so the file states it). Here they are combined by the chain rule into what the
controller (19) reads every period: r_d = r(s(t)), ṙ_d = r'ṡ, r̈_d = r''ṡ² + r's̈, J_s(s(t)),
J̇_s = J_s'ṡ, J̈_s = J_s''ṡ² + J_s's̈.

The circle. r(φ) = c + ρ·Rz(α)·Ry(β)·(sin φ, −cos φ, 0) with c = (l_x, l_y, l_z),
ρ = 10 cm, α = 30°, β = 60° (Fig. 3), φ = φ_0 + s/ρ. With this parametrisation the rows of the
printed J_s (49) are exactly the unit tangent, the principal normal (towards the centre) and the
binormal (tests/test_mrac.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.errors import DesignError
from workbench.paths.helix import Helix
from workbench.paths.timing import speed_profile as _profile
from workbench.plants.manipulator import _rJ, inverse_kinematics, rJ_one

__all__ = [
    "circle",
    "moving_frame",
    "frame_derivatives",
    "speed_profile",
    "Reference",
    "reference",
    "JointPath",
    "joint_path",
    "inverse_kinematics",
    "check_acceleration",
    "check_path",
]


def _circle(center, radius: float, alpha: float, beta: float) -> Helix:
    return Helix(
        length=2 * np.pi * radius, closed=True, center=np.asarray(center, dtype=float), radius=radius, alpha=alpha, beta=beta
    )


def circle(phi, center, radius: float, alpha: float, beta: float) -> np.ndarray:
    """The target C of Fig. 3: r(φ) = c + ρ·Rz(α)·Ry(β)·(sin φ, −cos φ, 0), one row per φ."""
    phi = np.atleast_1d(np.asarray(phi, dtype=float))
    return _circle(center, radius, alpha, beta)._point(radius * phi)[0]


def moving_frame(phi: float, alpha: float, beta: float) -> np.ndarray:
    """J_s of (49): rows tangent, principal normal (towards the centre), binormal."""
    return frame_derivatives(np.array([phi]), alpha, beta)[0][0]


def frame_derivatives(phi: np.ndarray, alpha: float, beta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """J_s(φ), dJ_s/dφ, d²J_s/dφ² of the circle (49) for each φ (arrays of shape (N, 3, 3))."""
    phi = np.atleast_1d(np.asarray(phi, dtype=float))
    J, J1, J2 = _circle(np.zeros(3), 1.0, alpha, beta)._frame(phi)  # ρ = 1: s = φ
    return J, J1, J2


def speed_profile(t, length: float, duration: float, ramp: float, profile: str = "cosine"):
    """Arc length s(t), speed ṡ and acceleration s̈ (workbench.paths.timing; ``cosine``: the
    assumed Fig. 4 profile, ṡ = V·(1 − cos(πt/ramp))/2 up, V, the mirror image down)."""
    return _profile(t, length, duration, ramp, profile)


@dataclass(frozen=True, eq=False)
class Reference:
    """The desired motion sampled at ``t``: s and its derivatives, r_d, ṙ_d, r̈_d, J_s, J̇_s, J̈_s."""

    t: np.ndarray
    s: np.ndarray  # arc length along the run (m)
    ds: np.ndarray
    dds: np.ndarray
    r: np.ndarray  # (N, 3)
    dr: np.ndarray
    ddr: np.ndarray
    Js: np.ndarray  # (N, 3, 3)
    dJs: np.ndarray
    ddJs: np.ndarray
    speed: float  # the cruise (top) speed along the path, m/s


def reference(traj, t: np.ndarray) -> Reference:
    """Sample the desired motion of a ``TrajectorySpec`` at the times ``t``."""
    t = np.asarray(t, dtype=float)
    s, v, a = _profile(t, traj.length, traj.duration, traj.ramp, traj.profile)
    r, r1, r2, _ = traj.path.point(s)
    J, J1, J2 = traj.path.frame(s)
    return Reference(
        t=t,
        s=s,
        ds=v,
        dds=a,
        r=r,
        dr=r1 * v[:, None],
        ddr=r2 * (v**2)[:, None] + r1 * a[:, None],
        Js=J,
        dJs=J1 * v[:, None, None],
        ddJs=J2 * (v**2)[:, None, None] + J1 * a[:, None, None],
        speed=float(traj.cruise_speed),
    )


def _where(ref: Reference, k: int) -> str:
    """Where sample ``k`` is: along the path (s, m), when (t, s) and where in space (m)."""
    return f"s = {ref.s[k]:.4g} m (t = {ref.t[k]:.3f} s), r = {_m(ref.r[k])}"


def check_acceleration(ref: Reference, traj, file: str, what: str = "") -> None:
    """|r̈_d| (the curvature's κṡ² with the profile's s̈) within ``max_acceleration`` everywhere."""
    acc = np.linalg.norm(ref.ddr, axis=1)
    k = int(np.argmax(acc))
    if acc[k] > traj.max_acceleration:
        kappa = float(np.linalg.norm(traj.path.point(ref.s[k : k + 1])[2]))
        raise DesignError(
            f"{what}asks the hand for {acc[k]:.3g} m/s² at {_where(ref, k)}: curvature {kappa:.3g} /m × "
            f"speed² {ref.ds[k] ** 2:.3g} m²/s² with s̈ = {ref.dds[k]:.3g} m/s²",
            file=file,
            key="trajectory.max_acceleration",
            expected=f"at most {traj.max_acceleration:g} m/s²: a slower move (duration, speed), larger blends, or a stated max_acceleration",
        )


@dataclass(frozen=True, eq=False)
class JointPath:
    """The joint motion q_d(t), q̇_d, q̈_d that puts the hand on C, and J's conditioning."""

    q: np.ndarray  # (N, 3)
    dq: np.ndarray
    ddq: np.ndarray
    condition: np.ndarray  # κ(J) along the path
    branch: str


def _branches(F, r0: np.ndarray):
    """Every distinct inverse-kinematics solution at r0 (from a fixed grid of starts)."""
    starts = np.array(np.meshgrid(*[np.linspace(-np.pi, np.pi, 5, endpoint=False)] * 3)).reshape(3, -1).T + 0.1
    qs, res = inverse_kinematics(F, np.broadcast_to(r0, starts.shape).copy(), starts)
    sols: list[np.ndarray] = []
    # q is new unless np.allclose(q, s, atol=1e-6) for a solution s already found, by its own test
    # |q − s| ≤ atol + rtol·|s| (rtol 1e-5) against all of them at once: np.isclose's checks for
    # infinities and NaN cost 3× the whole loop, and these q are finite (their residual is)
    for q in (qs[res < 1e-10] + np.pi) % (2 * np.pi) - np.pi:
        found = np.asarray(sols).reshape(-1, 3)
        if not np.any(np.all(np.abs(q - found) <= 1e-6 + 1e-5 * np.abs(found), axis=1)):
            sols.append(q)
    return sols, float(np.min(res))


def joint_path(F, ref: Reference, elbow: str, max_condition: float, file: str = "<design>") -> JointPath:
    """Follow the path in joint space (Newton from the previous sample) and check J along it.

    ``elbow`` picks the branch at the start: ``"up"`` or ``"down"`` (the elbow
    above or below the line from the shoulder to the hand), with the arm facing
    the hand. Raises :class:`DesignError` where the path leaves the reachable
    workspace (with where on C) or passes a singular pose (κ(J) > ``max_condition``).
    """
    n = ref.t.size
    sols, best = _branches(F, ref.r[0])
    if not sols:
        raise DesignError(
            f"starts outside the reachable workspace: r(s = 0) = {_m(ref.r[0])} is {100 * best:.3g} cm "
            "from the nearest point the hand reaches",
            file=file,
            key="trajectory",
            expected="a path the hand can reach",
        )
    q = _pick_branch(F, sols, ref.r[0], elbow)
    # predictor: Newton steps from the previous knot keep the branch (knots 5 mm of path
    # apart at most), linear in between; the corrector then polishes every sample at once.
    gap = np.linalg.norm(np.diff(ref.r, axis=0), axis=1)
    every = int(np.clip(5e-3 / max(float(np.max(gap, initial=0.0)), 1e-12), 1, 50))
    knots = np.unique(np.r_[np.arange(0, n, every), n - 1])
    qk = np.empty((knots.size, 3))
    for i, k in enumerate(knots):
        for _ in range(2):
            r, J = rJ_one(F, q)
            q = q + np.linalg.lstsq(J, ref.r[k] - r, rcond=None)[0]
        qk[i] = q
    qs = np.stack([np.interp(np.arange(n), knots, qk[:, j]) for j in range(3)], axis=1)
    # corrector: Newton on every sample at once
    qs, res = inverse_kinematics(F, ref.r, qs, iters=8)
    _, J = _rJ(F, qs)
    bad = np.flatnonzero(~(res <= 1e-9))
    if bad.size:
        k = int(bad[0])
        dist = float(inverse_kinematics(F, ref.r[k : k + 1], qs[max(k - 1, 0)][None], iters=200)[1][0])
        raise DesignError(
            f"leaves the reachable workspace at {_where(ref, k)}, {100 * dist:.3g} cm from the nearest point the hand reaches",
            file=file,
            key="trajectory",
            expected="a path inside the arm's reach",
        )
    sv = np.linalg.svd(J, compute_uv=False)
    with np.errstate(divide="ignore"):
        cond = sv[:, 0] / sv[:, -1]
    # a singular pose between two samples shows as a sign change of det J
    det = np.linalg.det(J)
    crossed = np.flatnonzero(np.sign(det[1:]) != np.sign(det[:-1]))
    over = np.flatnonzero(~(cond <= max_condition))
    if over.size or crossed.size:
        k = int(min(over[0] if over.size else n, crossed[0] if crossed.size else n))
        how = (
            f"condition number {cond[k]:.3g} > {max_condition:g}"
            if over.size and k == over[0]
            else f"det J changes sign between t = {ref.t[k]:.3f} and {ref.t[k + 1]:.3f} s"
        )
        raise DesignError(
            f"passes a singular arm pose at {_where(ref, k)}: the Jacobian loses rank ({how})",
            file=file,
            key="trajectory",
            expected="a path clear of the arm's singular poses (hand off the base axis, elbow not stretched)",
        )
    dqs = np.linalg.solve(J, ref.dr[..., None])[..., 0]
    jd = np.asarray(F["Jdot_dq_numeric"].map(n)(qs.T, dqs.T)).T
    ddqs = np.linalg.solve(J, (ref.ddr - jd)[..., None])[..., 0]
    return JointPath(q=qs, dq=dqs, ddq=ddqs, condition=cond, branch=elbow)


def _m(r) -> str:
    return "(" + ", ".join(f"{x:.3f}" for x in r) + ") m"


def _pick_branch(F, sols, r0, elbow: str) -> np.ndarray:
    """The solution facing the hand, with the elbow (frame 3's origin) on the asked side of
    the line from the shoulder (frame 1's origin) to the hand."""
    scored = []
    for q in sols:
        o = np.asarray(F["origins"](q))  # columns: origins of frames 1, 2, 3
        shoulder, elbow_pt = o[:, 0], o[:, 2]
        hand = np.asarray(F["r"](q)).ravel()
        d = hand - shoulder
        along = np.dot(elbow_pt - shoulder, d) / np.dot(d, d)
        line_z = shoulder[2] + along * d[2]
        facing = np.dot(elbow_pt[:2] - shoulder[:2], r0[:2] - shoulder[:2]) > 0
        up = elbow_pt[2] > line_z
        scored.append((facing, up == (elbow == "up"), q))
    for facing, side, q in scored:
        if facing and side:
            return q
    for _facing, side, q in scored:
        if side:
            return q
    return sols[0]


def check_path(spec) -> None:
    """The path inside the workspace and clear of singular poses at every controller period, and
    the hand's acceleration within ``max_acceleration`` — also at the study's shortest duration
    (the study changes the speed along the path, not the poses)."""
    from workbench.plants.manipulator import manipulator_functions
    from workbench.synthesis.manipulator import arm_params

    tr = spec.trajectory
    h = spec.controller.period
    F = manipulator_functions(arm_params(spec.arm))
    n = int(round((tr.duration + tr.hold) / h)) + 1
    ref = reference(tr, np.arange(n) * h)
    check_acceleration(ref, tr, spec.path)
    if spec.study is not None and min(spec.study.durations) < tr.duration:
        fast = tr.retimed(min(spec.study.durations))
        m = int(round((fast.duration + fast.hold) / h)) + 1
        check_acceleration(reference(fast, np.arange(m) * h), fast, spec.path, f"[study] duration {fast.duration:g} s ")
    joint_path(F, ref, tr.elbow, tr.max_condition, file=spec.path)
