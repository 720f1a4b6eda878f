"""Hwang 1985, Sec. 2 and 5: the target circle C of Fig. 3, its speed along C, its
moving frame J_s (49), and the joint motion that follows it (inverse kinematics).

The circle. r(φ) = c + ρ·Rz(α)·Ry(β)·(sin φ, −cos φ, 0) with c = (l_x, l_y, l_z),
ρ = 10 cm, α = 30°, β = 60° (Fig. 3). With this parametrisation the rows of the
printed J_s (49) are exactly the unit tangent, the principal normal (towards the
centre) and the binormal (tests/test_mrac.py).

The speed along C. Fig. 4 ("Reference velocity") is missing, so the design file
states the profile it assumes: the path speed rises from rest to a cruise speed V
over ``ramp`` seconds as V·(1 − cos(πt/ramp))/2, cruises, and falls back to rest
symmetrically, so that the arc length covered in ``duration`` is the whole circle
(``revolutions`` times). Speed and acceleration are continuous, the jerk bounded.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.errors import DesignError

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
]


def _R(alpha: float, beta: float) -> np.ndarray:
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    Rz = np.array([[ca, -sa, 0], [sa, ca, 0], [0, 0, 1]])
    Ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    return Rz @ Ry


def circle(phi, center, radius: float, alpha: float, beta: float) -> np.ndarray:
    """The target C of Fig. 3: r(φ) = c + ρ·Rz(α)·Ry(β)·(sin φ, −cos φ, 0), one row per φ."""
    phi = np.atleast_1d(np.asarray(phi, dtype=float))
    local = np.stack([np.sin(phi), -np.cos(phi), np.zeros_like(phi)], axis=1)
    return np.asarray(center, dtype=float) + radius * local @ _R(alpha, beta).T


def moving_frame(phi: float, alpha: float, beta: float) -> np.ndarray:
    """J_s of (49): rows tangent, principal normal (towards the centre), binormal."""
    R = _R(alpha, beta)
    t = R @ np.array([np.cos(phi), np.sin(phi), 0.0])
    n = R @ np.array([-np.sin(phi), np.cos(phi), 0.0])
    return np.stack([t, n, R[:, 2]])


def frame_derivatives(phi: np.ndarray, alpha: float, beta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """J_s(φ), dJ_s/dφ, d²J_s/dφ² for each φ (arrays of shape (N, 3, 3))."""
    R = _R(alpha, beta)
    phi = np.atleast_1d(phi)
    c, s, z = np.cos(phi), np.sin(phi), np.zeros_like(phi)
    b = np.broadcast_to(R[:, 2], (phi.size, 3))

    def rows(t_loc, n_loc, bin_):
        return np.stack([t_loc @ R.T, n_loc @ R.T, bin_], axis=1)

    Js = rows(np.stack([c, s, z], 1), np.stack([-s, c, z], 1), b)
    dJs = rows(np.stack([-s, c, z], 1), np.stack([-c, -s, z], 1), 0 * b)
    ddJs = rows(np.stack([-c, -s, z], 1), np.stack([s, -c, z], 1), 0 * b)
    return Js, dJs, ddJs


def speed_profile(t: np.ndarray, length: float, duration: float, ramp: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Arc length s(t), speed ṡ and acceleration s̈ of the assumed Fig. 4 profile.

    ṡ = V·(1 − cos(πt/ramp))/2 for t < ramp, V while cruising, the mirror image
    over the last ``ramp`` seconds, 0 after ``duration``; V = length/(duration − ramp).
    """
    t = np.asarray(t, dtype=float)
    V = length / (duration - ramp)
    w = np.pi / ramp
    s = np.empty_like(t)
    v = np.empty_like(t)
    a = np.empty_like(t)
    up = t < ramp
    down = (t > duration - ramp) & (t < duration)
    done = t >= duration
    mid = ~(up | down | done)
    s[up] = 0.5 * V * (t[up] - np.sin(w * t[up]) / w)
    v[up] = 0.5 * V * (1 - np.cos(w * t[up]))
    a[up] = 0.5 * V * w * np.sin(w * t[up])
    s[mid] = 0.5 * V * ramp + V * (t[mid] - ramp)
    v[mid] = V
    a[mid] = 0.0
    u = duration - t[down]  # time left: the mirror image of the ramp up
    s[down] = length - 0.5 * V * (u - np.sin(w * u) / w)
    v[down] = 0.5 * V * (1 - np.cos(w * u))
    a[down] = -0.5 * V * w * np.sin(w * u)
    s[done] = length
    v[done] = 0.0
    a[done] = 0.0
    return s, v, a


@dataclass(frozen=True, eq=False)
class Reference:
    """The desired motion sampled at ``t``: φ and its derivatives, r_d, ṙ_d, r̈_d, J_s."""

    t: np.ndarray
    phi: np.ndarray
    dphi: np.ndarray
    ddphi: np.ndarray
    r: np.ndarray  # (N, 3)
    dr: np.ndarray
    ddr: np.ndarray
    Js: np.ndarray  # (N, 3, 3)
    speed: float  # the cruise speed V along C, m/s


def reference(traj, t: np.ndarray) -> Reference:
    """Sample the desired motion of a ``TrajectorySpec`` at the times ``t``."""
    rho = traj.radius
    length = 2 * np.pi * rho * traj.revolutions
    s, v, a = speed_profile(t, length, traj.duration, traj.ramp)
    phi = traj.start + s / rho
    dphi = v / rho
    ddphi = a / rho
    al, be = traj.alpha, traj.beta
    Js, dJs, ddJs = frame_derivatives(phi, al, be)
    r = circle(phi, traj.center, rho, al, be)
    # dr/dφ = ρ·tangent, d²r/dφ² = ρ·normal
    dr = rho * Js[:, 0] * dphi[:, None]
    ddr = rho * (Js[:, 0] * ddphi[:, None] + Js[:, 1] * dphi[:, None] ** 2)
    return Reference(
        t=t, phi=phi, dphi=dphi, ddphi=ddphi, r=r, dr=dr, ddr=ddr, Js=Js, speed=float(length / (traj.duration - traj.ramp))
    )


@dataclass(frozen=True, eq=False)
class JointPath:
    """The joint motion q_d(t), q̇_d, q̈_d that puts the hand on C, and J's conditioning."""

    q: np.ndarray  # (N, 3)
    dq: np.ndarray
    ddq: np.ndarray
    condition: np.ndarray  # κ(J) along the path
    branch: str


def _rJ(F, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """r(q) (M, 3) and J(q) (M, 3, 3) for M joint vectors at once."""
    m = qs.shape[0]
    r, J = (np.asarray(x) for x in F["rJ"].map(m)(qs.T))
    return r.T, J.reshape(3, m, 3).transpose(1, 0, 2)  # casadi stacks the M Jacobians side by side


def inverse_kinematics(F, targets: np.ndarray, q0: np.ndarray, iters: int = 60) -> tuple[np.ndarray, np.ndarray]:
    """Damped Gauss-Newton for M targets at once: q and the remaining distance |r(q) − target|.

    Where a target is out of reach the iteration settles at a nearest reachable point
    (a local minimum of the distance), so the distance says how far out it is.
    """
    q = np.array(q0, dtype=float)
    mu = np.full(q.shape[0], 1e-9)
    r, J = _rJ(F, q)
    err = targets - r
    for _ in range(iters):
        JtJ = J.transpose(0, 2, 1) @ J + mu[:, None, None] * np.eye(3)
        step = np.linalg.solve(JtJ, (J.transpose(0, 2, 1) @ err[..., None]))[..., 0]
        step *= np.minimum(1.0, 0.5 / np.maximum(np.linalg.norm(step, axis=1), 1e-300))[:, None]
        rn, Jn = _rJ(F, q + step)
        en = targets - rn
        better = np.linalg.norm(en, axis=1) < np.linalg.norm(err, axis=1)
        q[better] += step[better]
        err[better], J[better] = en[better], Jn[better]
        mu = np.where(better, mu * 0.1, mu * 10)
        if np.all((np.linalg.norm(err, axis=1) < 1e-13) | (mu > 1e6)):
            break
    return q, np.linalg.norm(err, axis=1)


def _branches(F, r0: np.ndarray):
    """Every distinct inverse-kinematics solution at r0 (from a fixed grid of starts)."""
    starts = np.array(np.meshgrid(*[np.linspace(-np.pi, np.pi, 5, endpoint=False)] * 3)).reshape(3, -1).T + 0.1
    qs, res = inverse_kinematics(F, np.broadcast_to(r0, starts.shape).copy(), starts)
    sols: list[np.ndarray] = []
    for q in qs[res < 1e-10]:
        q = (q + np.pi) % (2 * np.pi) - np.pi
        if not any(np.allclose(q, s, atol=1e-6) for s in sols):
            sols.append(q)
    return sols, float(np.min(res))


def joint_path(F, ref: Reference, elbow: str, max_condition: float, file: str = "<design>") -> JointPath:
    """Follow C in joint space (Newton from the previous sample) and check J along it.

    ``elbow`` picks the branch at the start: ``"up"`` or ``"down"`` (the elbow
    above or below the line from the shoulder to the hand), with the arm facing
    the hand. Raises :class:`DesignError` where the path leaves the reachable
    workspace (with where on C) or passes a singular pose (κ(J) > ``max_condition``).
    """
    n = ref.t.size
    sols, best = _branches(F, ref.r[0])
    if not sols:
        raise DesignError(
            f"starts outside the reachable workspace: r(φ = {np.degrees(ref.phi[0]):.1f}°) = "
            f"{_cm(ref.r[0])} cm is {100 * best:.3g} cm from the nearest point the hand reaches",
            file=file,
            key="trajectory",
            expected="a circle the hand can reach (centre, radius)",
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
            r, J = (np.asarray(x) for x in F["rJ"](q))
            q = q + np.linalg.lstsq(J, ref.r[k] - r.ravel(), rcond=None)[0]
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
            f"leaves the reachable workspace at φ = {np.degrees(ref.phi[k]) % 360:.1f}° (t = {ref.t[k]:.3f} s): "
            f"r = {_cm(ref.r[k])} cm is {100 * dist:.3g} cm from the nearest point the hand reaches",
            file=file,
            key="trajectory",
            expected="a circle inside the arm's reach (centre, radius)",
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
            f"passes a singular arm pose at φ = {np.degrees(ref.phi[k]) % 360:.1f}° (t = {ref.t[k]:.3f} s): "
            f"the Jacobian loses rank ({how})",
            file=file,
            key="trajectory",
            expected="a circle clear of the arm's singular poses (hand off the base axis, elbow not stretched)",
        )
    dqs = np.linalg.solve(J, ref.dr[..., None])[..., 0]
    jd = np.asarray(F["Jdot_dq"].map(n)(qs.T, dqs.T)).T
    ddqs = np.linalg.solve(J, (ref.ddr - jd)[..., None])[..., 0]
    return JointPath(q=qs, dq=dqs, ddq=ddqs, condition=cond, branch=elbow)


def _cm(r) -> str:
    return "(" + ", ".join(f"{100 * x:.1f}" for x in r) + ")"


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
