"""Fitting the grey-box model (:mod:`workbench.identification.model`) to a record.

Two stages (docs/how-to/identification.md, "Identification"):

1. **Frequency-domain start.** The empirical transfer functions current → each output (Welch's
   cross- over auto-spectrum, with its coherence) are matched by the sampled linear model (ZOH over
   T_i, Coulomb friction left out): a coarse search over the stiffness scale (the modes move as
   √(κ/m)), then least squares on the coherence-weighted complex log-ratio over the excited band.
2. **Prediction-error refinement** on the time record with Coulomb friction: the record is cut into
   segments; over each the sampled model (exact ZOH, inputs i and σ·CF) is simulated from the initial
   state that fits that segment best (linear least squares, eliminated), and the residuals of every
   output, weighted by the inverse of its noise level (estimated from a first pass), are minimised by
   scipy's trust-region least squares. The friction mode of each step is read from the encoder: a step
   over which θ_m does not change is *stuck* (the motor held, ω set to 0: the engine's stuck mode),
   else moving with σ = sgn Δθ_m; the segments are the runs of one mode less MARGIN steps at each end.
   The eliminated initial states handle the rigid-body mode
   (an output-error simulation of the whole record would drift); scipy rather than casadi/IPOPT
   because the problem is small (≤ 12 parameters), unconstrained but for optional bounds, and
   its Jacobian at the optimum gives the covariance directly.

Standard errors: the cluster-robust (sandwich) covariance with the segments as clusters,
(JᵀJ)⁻¹·(Σ_s J_sᵀr_s r_sᵀJ_s)·(JᵀJ)⁻¹·S/(S−1), which stays honest when the residuals inside a segment
are correlated (a friction event's model error, coloured noise); the classical σ̂²·(JᵀJ)⁻¹ (white
residuals; σ̂² over the degrees of freedom left after the parameters and the segments' initial
states) is reported beside it. Both are carried to every derived number by the delta method
(central differences); the page shows the residuals' autocorrelation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.identification.model import Physical, Structure

#: Steps left out at each end of a run of one friction mode (an event happens somewhere near them).
MARGIN = 3

__all__ = [
    "SampledModel",
    "sampled",
    "Segments",
    "segments",
    "segment_fit",
    "friction_modes",
    "etfe",
    "frequency_start",
    "refine",
    "Fit",
    "derived",
]


@dataclass(frozen=True, eq=False)
class SampledModel:
    """The exact ZOH maps over T_i: index 0 stuck, 1 moving; ``gi``, ``gf`` the columns of i and σ·CF."""

    Phi: np.ndarray  # (2, d, d)
    gi: np.ndarray  # (2, d)
    gf: np.ndarray  # (2, d)
    C: np.ndarray  # (p, d)


def output_rows(ph: Physical, kinds: tuple[str, ...]) -> np.ndarray:
    """C for the outputs ``kinds``: ``motor`` (θ_m), ``mass_j`` (Θ_j), ``moment`` (C_t = ℋ·Θ + h·θ_m; the
    record's strain column is converted to it by its gain when read)."""
    n = ph.masses.size
    d = 2 + 2 * n
    rows = []
    for k in kinds:
        r = np.zeros(d)
        if k == "motor":
            r[0] = 1.0
        elif k.startswith("mass_"):
            r[1 + int(k[5:])] = 1.0
        elif k == "moment":
            c = ph.coupling
            r[0], r[2 : 2 + n] = c[n], c[:n]
        rows.append(r)
    return np.array(rows)


def sampled(ph: Physical, Ti: float, kinds: tuple[str, ...]) -> SampledModel:
    from scipy.linalg import expm

    M = ph.generator()
    d = M.shape[0] - 2
    E = expm(M * Ti)
    Ms = M.copy()
    Ms[0:2, :] = 0.0
    Es = expm(Ms * Ti)
    Phis = Es[:d, :d].copy()
    Phis[1, :] = 0.0  # stuck: ω_m = 0 at the step's end
    return SampledModel(
        Phi=np.stack([Phis, E[:d, :d]]),
        gi=np.stack([Es[:d, d], E[:d, d]]),
        gf=np.stack([np.zeros(d), E[:d, d + 1]]),
        C=output_rows(ph, kinds),
    )


def friction_modes(motor: np.ndarray, tolerance: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Per step k → k+1: (code: 0 stuck / 1 moving, σ = sgn Δθ_m), read from the encoder."""
    dm = np.diff(motor, append=motor[-1])
    moving = np.abs(dm) > tolerance
    return moving.astype(np.intp), np.where(moving, np.sign(dm), 0.0)


@dataclass(frozen=True, eq=False)
class Segments:
    """Where the model is simulated: segment s covers samples ``start[s]`` .. ``start[s] + length[s] − 1``
    (its steps all of one friction mode), ``L`` the longest; the segments come longest first."""

    start: np.ndarray
    length: np.ndarray

    @property
    def L(self) -> int:
        return int(self.length.max(initial=0))

    @property
    def samples(self) -> int:
        return int(self.length.sum())


def segments(code: np.ndarray, sigma: np.ndarray, k0: int, k1: int, longest: int, shortest: int) -> Segments:
    """The runs of one friction mode inside steps [k0, k1), without MARGIN steps at each end (a
    reversal, a stick or a breakaway happens somewhere near those), cut to at most ``longest``
    samples; a run of fewer than ``shortest`` samples is dropped. Inside a segment the sampled model
    is exact: linear with its inputs held, in one friction mode."""
    key = code[k0:k1] * 3 + (sigma[k0:k1] + 1).astype(np.intp)
    change = np.flatnonzero(np.diff(key)) + 1
    a_s = np.concatenate([[0], change]) + k0
    b_s = np.concatenate([change, [k1 - k0]]) + k0 - 1  # the run's last step
    starts, lengths = [], []
    for a, b in zip(a_s, b_s, strict=True):
        first, n = a + MARGIN, b - a - 2 * (MARGIN - 1)  # samples a+M .. b−M+1: the steps a+M .. b−M between them
        while n >= shortest:
            m = min(n, longest)
            if n - m and n - m < shortest:  # do not leave a stub: split the rest evenly
                m = (n + 1) // 2
            starts.append(first)
            lengths.append(m)
            first, n = first + m, n - m
    order = np.argsort(-np.asarray(lengths, dtype=np.intp), kind="stable")  # longest first: see _responses
    return Segments(np.asarray(starts, dtype=np.intp)[order], np.asarray(lengths, dtype=np.intp)[order])


def join(parts: list[Segments]) -> Segments:
    """The segments of several stretches of a record as one set (longest first)."""
    start = np.concatenate([p.start for p in parts]) if parts else np.zeros(0, dtype=np.intp)
    length = np.concatenate([p.length for p in parts]) if parts else np.zeros(0, dtype=np.intp)
    order = np.argsort(-length, kind="stable")
    return Segments(start[order], length[order])


def _responses(sm: SampledModel, coulomb: float, seg: Segments, current, code, sigma) -> np.ndarray:
    """Y (S, L, p, d+1): each segment's outputs from the d unit initial states (columns :d) and
    from rest under the inputs (column d); rows beyond a segment's length are not meaningful."""
    starts = seg.start
    S, L = starts.size, seg.L
    last = current.size - 1
    d = sm.Phi.shape[1]
    p = sm.C.shape[0]
    X = np.zeros((S, d, d + 1))
    X[:, :, :d] = np.eye(d)
    Y = np.zeros((S, L, p, d + 1))
    active = np.searchsorted(-seg.length, -np.arange(L), side="left")  # segments longer than j (longest first)
    for j in range(L):
        a = int(active[j]) if j else S
        k = np.minimum(starts[:a] + j, last)
        Y[:a, j] = sm.C @ X[:a]
        c = code[k]
        X = sm.Phi[c] @ X[:a]
        X[:, :, d] += sm.gi[c] * current[k][:, None] + sm.gf[c] * (sigma[k] * coulomb)[:, None]
    return Y


def segment_fit(sm: SampledModel, coulomb: float, data: np.ndarray, weights: np.ndarray, seg: Segments, current, code, sigma):
    """(weighted residuals (S, L, p), predictions (S, L, p), mask (S, L)) over the segments, each
    from its least-squares initial state; the residuals are 0 outside a segment.

    The segments are fitted in groups of similar length (:func:`_length_groups`), each group's arrays
    as long as its own longest segment: padded to the longest of all, a record's short segments
    (a median of 20 samples against a longest of 447 in a 100,000-row chirp) made the arrays 17 times
    the samples they hold. Each segment's arithmetic is the same either way."""
    S, L = seg.start.size, seg.L
    p = sm.C.shape[0]
    r = np.zeros((S, L, p))
    fitted = np.full((S, L, p), np.nan)
    for g in _length_groups(seg.length):
        part = Segments(start=seg.start[g], length=seg.length[g])
        rg, fg, _ = _segment_fit_padded(sm, coulomb, data, weights, part, current, code, sigma)
        r[g, : part.L] = rg
        fitted[g, : part.L] = fg
    return r, fitted, np.arange(L)[None, :] < seg.length[:, None]


def _length_groups(length: np.ndarray) -> list[slice]:
    """Slices of the segments (longest first), each of those longer than half its first (its longest is less
    than twice its shortest)."""
    groups, i = [], 0
    while i < length.size:
        j = i + int(np.searchsorted(-length[i:], -(length[i] // 2), side="left"))  # the first at most half as long
        j = max(j, i + 1)
        groups.append(slice(i, j))
        i = j
    return groups


def _segment_fit_padded(
    sm: SampledModel, coulomb: float, data: np.ndarray, weights: np.ndarray, seg: Segments, current, code, sigma
):
    """:func:`segment_fit` of segments padded to the longest of them."""
    Y = _responses(sm, coulomb, seg, current, code, sigma)
    S, L, p, d1 = Y.shape
    d = d1 - 1
    mask = np.arange(L)[None, :] < seg.length[:, None]
    idx = np.minimum(seg.start[:, None] + np.arange(L)[None, :], data.shape[0] - 1)
    y = data[idx]  # (S, L, p)
    wm = weights[None, None, :] * mask[:, :, None]
    A = (Y[..., :d] * wm[..., None]).reshape(S, L * p, d)
    b = ((y - Y[..., d]) * wm).reshape(S, L * p)
    Qm, _ = np.linalg.qr(A)
    c = np.einsum("sij,si->sj", Qm, b)
    r = b - np.einsum("sij,sj->si", Qm, c)
    with np.errstate(divide="ignore", invalid="ignore"):
        fitted = np.where(mask[:, :, None], (b - r).reshape(S, L, p) / wm + Y[..., d], np.nan)
    return r.reshape(S, L, p), fitted, mask


# -- the frequency-domain start ------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Etfe:
    """Empirical transfer functions current → output (Welch): ``freq`` Hz, ``G`` (p, F), ``coherence``,
    and the current's spectral density ``input_psd`` (A²/Hz)."""

    freq: np.ndarray
    G: np.ndarray
    coherence: np.ndarray
    input_psd: np.ndarray


def etfe(current: np.ndarray, outputs: np.ndarray, Ti: float) -> Etfe:
    from scipy.signal import coherence, csd, welch

    N = current.size
    nper = int(2 ** np.floor(np.log2(max(64, min(N // 4, 4096)))))
    kw = dict(fs=1.0 / Ti, nperseg=nper, detrend="linear")
    f, Puu = welch(current, **kw)
    G, coh = [], []
    for y in outputs.T:
        _, Puy = csd(current, y, **kw)
        G.append(Puy / np.where(Puu > 0, Puu, np.inf))
        coh.append(coherence(current, y, **kw)[1])
    return Etfe(freq=f, G=np.array(G), coherence=np.array(coh), input_psd=Puu)


def model_frf(sm: SampledModel, freq: np.ndarray, Ti: float) -> np.ndarray:
    """The moving model's frequency response current → outputs (p, F), friction out."""
    z = np.exp(2j * np.pi * freq * Ti)
    d = sm.Phi.shape[1]
    out = np.empty((sm.C.shape[0], freq.size), dtype=complex)
    for m, zz in enumerate(z):
        out[:, m] = sm.C @ np.linalg.solve(zz * np.eye(d) - sm.Phi[1], sm.gi[1])
    return out


def _band(e: Etfe, band: tuple[float, float]) -> np.ndarray:
    f = e.freq
    strong = e.input_psd >= 1e-3 * np.max(e.input_psd[(f >= band[0]) & (f <= band[1])], initial=0.0)
    return (f >= band[0]) & (f <= band[1]) & strong & (f > 0)


def frequency_start(st: Structure, e: Etfe, band, Ti: float, kinds) -> tuple[Physical, float]:
    """The linear model matched to the ETFE (module docstring): (start point, its cost)."""
    from scipy.optimize import least_squares

    sel = _band(e, band)
    f, Gd, w = e.freq[sel], e.G[:, sel], np.sqrt(np.clip(e.coherence[:, sel], 0.0, 1.0))

    def resid(p, s=st):
        Gm = model_frf(sampled(s.physical(p), Ti, kinds), f, Ti)
        with np.errstate(divide="ignore", invalid="ignore"):
            lr = np.log(Gm / Gd)
        lr = np.where(np.isfinite(lr), lr, 10.0)
        return np.concatenate([(w * lr.real).ravel(), (w * np.angle(Gm / Gd)).ravel()])

    best = None
    linear = st.holding("coulomb", "viscous")  # friction: below the band and nonlinear, left to the refinement
    for kappa in np.geomspace(0.25, 4.0, 9):  # the modes move as √(κ/m): a coarse search first
        ph = linear.start
        trial = linear.with_start(
            Physical(ph.masses, ph.Q * kappa, ph.rho, ph.inertia, ph.viscous, ph.coulomb, ph.torque_constant)
        )
        c = float(np.sum(resid(np.zeros(len(linear.estimate)), trial) ** 2))
        if best is None or c < best[0]:
            best = (c, trial)
    trial = best[1]
    sol = least_squares(lambda p: resid(p, trial), np.zeros(len(trial.estimate)), method="lm", max_nfev=400)
    return trial.physical(sol.x), float(2 * sol.cost)


# -- the prediction-error refinement -----------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Fit:
    """The refined estimate: ``p`` and ``cov`` (of p: cluster-robust by segment), ``cov_white`` (the
    classical σ̂²(JᵀJ)⁻¹, white residuals assumed), the physical point, the output weights used, the
    residual variance, the solver's status and the degrees of freedom."""

    structure: Structure
    p: np.ndarray
    cov: np.ndarray
    cov_white: np.ndarray
    physical: Physical
    weights: np.ndarray
    sigma2: float
    dof: int
    nfev: int
    status: int
    message: str
    converged: bool


def refine(st: Structure, rec, seg: Segments, kinds, *, bounds=None, passes: int = 1) -> Fit:
    """Prediction-error refinement from ``st.start`` on the segments ``seg`` of ``rec`` (module docstring)."""
    from scipy.optimize import least_squares

    code, sigma = rec.modes
    data = rec.outputs
    Ti = rec.period

    def resid(p, w):
        ph = st.physical(p)
        r, _, mask = segment_fit(sampled(ph, Ti, kinds), ph.coulomb, data, w, seg, rec.current, code, sigma)
        return r[mask].ravel()

    # first pass: each output scaled by its spread; then by its residual level (the ML weighting)
    w = 1.0 / np.maximum(np.std(data, axis=0), 1e-12)
    p = np.zeros(len(st.estimate))
    lo, hi = bounds if bounds is not None else (st.lower(), np.inf)
    for _ in range(passes):
        sol = least_squares(resid, p, args=(w,), method="trf", bounds=(lo, hi), x_scale=1.0, max_nfev=200, xtol=1e-10, ftol=1e-12)
        p = sol.x
        r = resid(p, w).reshape(-1, len(kinds))
        w = w / np.maximum(np.sqrt(np.mean(r**2, axis=0)), 1e-300)
    sol = least_squares(resid, p, args=(w,), method="trf", bounds=(lo, hi), x_scale=1.0, max_nfev=200, xtol=1e-10, ftol=1e-12)
    d = 2 + 2 * st.n
    m = sol.fun.size
    dof = max(1, m - sol.x.size - seg.start.size * d)
    sigma2 = float(2 * sol.cost / dof)
    J = sol.jac
    bread = np.linalg.pinv(J.T @ J)
    cov = sigma2 * bread
    # cluster-robust (by segment): residuals correlated within a segment widen it, white ones leave it
    S = seg.start.size
    ids = np.repeat(np.repeat(np.arange(S), seg.length), len(kinds))
    g = np.zeros((S, J.shape[1]))
    np.add.at(g, ids, J * sol.fun[:, None])
    cov_robust = bread @ (g.T @ g) @ bread * (S / max(S - 1, 1))
    return Fit(
        structure=st, p=sol.x, cov=cov_robust, cov_white=cov, physical=st.physical(sol.x), weights=w, sigma2=sigma2, dof=dof,
        nfev=int(sol.nfev),
        status=int(sol.status), message=str(sol.message), converged=bool(sol.status > 0),
    )  # fmt: skip


def derived(ph: Physical) -> dict[str, np.ndarray]:
    """The design contract's numbers of a physical point: ``arm.*``, ``motor.*``, ``plant.*``."""
    from workbench.plants.beam import beam_model
    from workbench.spec.schema import ArmSpec

    arm = ArmSpec(masses=ph.masses, stiffness=ph.stiffness, input=ph.input, coupling=ph.coupling)
    bm = beam_model(arm)
    tz = np.asarray(bm.tip_zeros, dtype=complex)
    tz = tz[np.lexsort((tz.imag, tz.real))]
    return {
        "arm.masses": ph.masses,
        "arm.stiffness": ph.stiffness,
        "arm.input": ph.input,
        "arm.coupling": ph.coupling,
        "motor.inertia": np.float64(ph.inertia),
        "motor.viscous": np.float64(ph.viscous),
        "motor.coulomb": np.float64(ph.coulomb),
        "plant.natural_frequencies": np.asarray(bm.natural_frequencies, dtype=float),
        "plant.tip_zeros": np.column_stack([tz.real, tz.imag]),
    }


def standard_errors(st: Structure, p: np.ndarray, cov: np.ndarray) -> dict[str, np.ndarray]:
    """The delta method: SE of every :func:`derived` number (central differences in p)."""
    base = derived(st.physical(p))
    flat = lambda d: np.concatenate([np.ravel(d[k]) for k in base])  # noqa: E731
    Jd = np.empty((flat(base).size, p.size))
    for j in range(p.size):
        h = 1e-6 * max(1.0, abs(p[j]))
        e = np.zeros_like(p)
        e[j] = h
        Jd[:, j] = (flat(derived(st.physical(p + e))) - flat(derived(st.physical(p - e)))) / (2 * h)
    se = np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", Jd, cov, Jd), 0.0))
    out, i = {}, 0
    for k, v in base.items():
        sz = np.size(v)
        out[k] = se[i : i + sz].reshape(np.shape(v))
        i += sz
    return out
