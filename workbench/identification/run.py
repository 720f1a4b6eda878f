"""The identification run: a record and the design it completes → the fitted model, validated.

:func:`identify` takes a record (:mod:`~workbench.identification.data`) and the design it completes,
fits the grey-box model of (1)–(3) (:mod:`~workbench.identification.model`) by a frequency-domain
start and a prediction-error refinement (:mod:`~workbench.identification.fit`), validates it on the
held-out blocks of the record and returns an :class:`Identification` record; the design-file text is
:func:`~workbench.identification.design_file.design_text`. Nothing here prints or writes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.errors import DataError, DesignFileError, SolverError
from workbench.identification import fit as F
from workbench.identification.model import Physical, levers, structure_of

__all__ = ["Identification", "identify", "ModeExcitation"]

#: A mode counts as excited when the current's density within ±15 % of it is at least this fraction of
#: its peak over the record (the coherence there is reported, not judged: with a short record its
#: estimate is too noisy to decide on); after the fit, a natural frequency known to worse than
#: MODE_PRECISION (relative standard error) is a mode the record does not determine.
EXCITED_POWER = 1e-4
MODE_PRECISION = 0.01


@dataclass(frozen=True)
class ModeExcitation:
    """How well the record excites one mode of the start model (``kind``: clamped / free)."""

    kind: str
    index: int
    frequency: float  # rad/s
    relative_power: float
    coherence: float
    excited: bool


@dataclass(frozen=True, eq=False)
class Identification:
    """What ``identify`` found (docs/how-to/identification.md, "Identification"): the estimates in the design contract's keys
    with their standard errors, the fit, the validation and the curves of the page."""

    design: object  # the DesignSpec it completes
    spec: object  # the IdentifySpec
    record: object  # the Record
    structure: object
    start: Physical
    start_from: str
    fit: F.Fit
    estimates: dict
    standard_errors: dict  # cluster-robust (fit.py)
    standard_errors_white: dict  # white residuals assumed
    design_values: dict
    modes: tuple[ModeExcitation, ...]
    figures: dict  # per output: fit %, residual rms, whiteness, on estimation and validation
    curves: dict  # what the page draws (computed here: a report draws, it does not compute)
    segments: tuple[int, int]  # (estimation, validation) segments
    warnings: tuple[str, ...]
    design_text: str = (
        ""  # the identified design file, checked physical (:func:`~workbench.stages.identify.physical_design_text`)
    )

    @property
    def names(self) -> tuple[str, ...]:
        return self.structure.estimate

    def correlation(self) -> np.ndarray:
        s = np.sqrt(np.diag(self.fit.cov))
        with np.errstate(invalid="ignore", divide="ignore"):
            return self.fit.cov / np.outer(s, s)


def _whiteness(pieces: list[np.ndarray], lags: int = 40) -> tuple[np.ndarray, float]:
    """The residual's autocorrelation within segments (pairs across a segment's end are not neighbours)
    and the fraction of lags 1..``lags`` outside ±1.96/√N."""
    pieces = [p - np.mean(p) for p in pieces if p.size > lags]
    if not pieces:
        return np.full(lags + 1, np.nan), float("nan")
    den = sum(float(np.dot(p, p)) for p in pieces) or 1.0
    ac = np.array([sum(float(np.dot(p[: p.size - k], p[k:])) for p in pieces) / den for k in range(lags + 1)])
    band = 1.96 / np.sqrt(sum(p.size for p in pieces))
    return ac, float(np.mean(np.abs(ac[1:]) > band))


def _mode_excitation(rec, e: F.Etfe, ph: Physical) -> tuple[ModeExcitation, ...]:
    from workbench.plants.arm import arm_modes

    clamped, free = arm_modes(ph.masses, ph.stiffness, ph.input, ph.coupling, ph.inertia, ph.viscous, ph.torque_constant)
    peak = float(np.max(e.input_psd[1:]))
    out = []
    beam = [j for j, k in enumerate(rec.kinds) if k != "motor"] or [0]
    for kind, freqs in (("clamped", clamped), ("free", free)):
        for i, w in enumerate(freqs):
            f = w / (2 * np.pi)
            near = (e.freq >= 0.85 * f) & (e.freq <= 1.15 * f)
            if not np.any(near):
                near = np.abs(e.freq - f) == np.min(np.abs(e.freq - f))
            rel = float(np.mean(e.input_psd[near]) / peak)
            coh = float(np.max(np.mean(e.coherence[beam][:, near], axis=1)))
            nyq = f < 0.5 / rec.period
            out.append(ModeExcitation(kind, i + 1, float(w), rel, coh, bool(nyq and rel >= EXCITED_POWER)))
    return tuple(out)


#: The record is cut into this many blocks; the validation holds out every few (spread over the record,
#: so that for a chirp it covers the whole band, not only the end of the sweep).
BLOCKS = 10


def held_out_blocks(N: int, fraction: float) -> list[tuple[int, int]]:
    """The validation's sample ranges: round(fraction·BLOCKS) of BLOCKS equal blocks, spread evenly."""
    k = int(round(fraction * BLOCKS))
    edges = np.linspace(0, N, BLOCKS + 1).astype(int)
    picks = sorted({int((j + 0.5) * BLOCKS / k) for j in range(k)}) if k else []
    return [(int(edges[i]), int(edges[i + 1])) for i in picks]


def _complement(blocks, N: int) -> list[tuple[int, int]]:
    out, at = [], 0
    for a, b in blocks:
        if a > at:
            out.append((at, a))
        at = b
    if at < N:
        out.append((at, N))
    return out


def _bounds(st, begin: Physical, Q0: np.ndarray, ident) -> tuple[np.ndarray, np.ndarray]:
    """The fit's bounds on p: V, CF ≥ 0 and ``[bounds]`` of the identification file (in the design's
    units), which must hold the start (the fit starts there)."""
    lo, hi = st.lower(), np.full(len(st.estimate), np.inf)
    value = {
        "inertia": begin.inertia, "viscous": begin.viscous, "coulomb": begin.coulomb,
        "stiffness_scale": float(begin.Q[0, 0] / Q0[0, 0]),
    }  # fmt: skip
    for k, (a, b) in ident.bounds.items():
        if k not in st.estimate:
            continue  # held (known): its bound has nothing to bound
        v, j = value[k], st.estimate.index(k)
        if not a <= v <= b:
            raise DesignFileError(
                f"[{a:g}, {b:g}] excludes the start value {v:.6g}", file=ident.file, key=f"bounds.{k}",
                expected="bounds around the design's value (the fit starts there)",
            )  # fmt: skip
        if k in ("inertia", "stiffness_scale"):  # log-ratios to the start
            lo[j], hi[j] = np.log(max(a, 1e-300) / v), np.log(b / v)
        else:
            sc = st.friction_scale[0 if k == "viscous" else 1]
            lo[j], hi[j] = max(lo[j], (a - v) / sc), (b - v) / sc
    return lo, hi


def _figures_and_curves(rec, fit, e, seg_est, seg_val, held, n: int) -> tuple[dict, dict, list[str]]:
    """The fit's figures on the estimation and validation segments, the page's curves (computed here:
    a report draws, it does not compute) and the warnings they call for."""
    Ti, N, K = rec.period, rec.t.size, fit.physical.torque_constant
    code, sigma = rec.modes
    d = 2 + 2 * n
    sm = F.sampled(fit.physical, Ti, rec.kinds)
    figures, curves = {}, {"kinds": rec.kinds}
    for label, seg in (("estimation", seg_est), ("validation", seg_val)):
        if seg is None or seg.start.size == 0:
            continue
        r, fitted, mask = F.segment_fit(sm, fit.physical.coulomb, rec.outputs, fit.weights, seg, rec.current, code, sigma)
        idx = seg.start[:, None] + np.arange(seg.L)[None, :]
        y = rec.outputs[np.minimum(idx, N - 1)]
        per = {}
        for j, kind in enumerate(rec.kinds):
            yy, ff = y[..., j][mask], fitted[..., j][mask]
            res = yy - ff
            # whiteness on segments long enough that fitting their initial state (d numbers) leaves the rest free
            long = [
                y[s, : seg.length[s], j] - fitted[s, : seg.length[s], j] for s in range(seg.start.size) if seg.length[s] >= 8 * d
            ]
            ac, outside = _whiteness(long)
            per[kind] = {
                "fit_percent": float(100 * (1 - np.linalg.norm(res) / max(np.linalg.norm(yy - yy.mean()), 1e-300))),
                "residual_rms": float(np.sqrt(np.mean(res**2))),
                "output_rms": float(np.std(yy)),
                "whiteness_outside": outside,
            }
            curves.setdefault("autocorrelation", {})[f"{label}.{kind}"] = ac
        figures[label] = {"segments": int(seg.start.size), "samples": int(seg.samples), "outputs": per}
        if label == "validation":  # the held-out record, measured and predicted (NaN outside the segments)
            pred = np.full((N, len(rec.kinds)), np.nan)
            meas = np.full((N, len(rec.kinds)), np.nan)
            for s in range(seg.start.size):
                k0, L = seg.start[s], seg.length[s]
                pred[k0 : k0 + L] = fitted[s, :L]
            for a, b in held:
                meas[a:b] = rec.outputs[a:b]
            curves["validation"] = {
                "t": rec.t,
                "measured": meas,
                "predicted": pred,
                "blocks": [(rec.t[a], rec.t[b - 1]) for a, b in held],
            }
    Gm = F.model_frf(sm, e.freq[1:], Ti)
    # the record's current less the identified Coulomb torque (σ·CF/K: what the linear model's input is
    # while the motor moves): its empirical response is the one to set beside the linear model's
    net = F.etfe(rec.current - sigma * fit.physical.coulomb / K, rec.outputs, Ti)
    curves["frequency"] = {
        "freq": e.freq[1:], "measured": e.G[:, 1:], "net": net.G[:, 1:], "coherence": net.coherence[:, 1:], "model": Gm,
    }  # fmt: skip
    tip = f"mass_{n}"
    if tip in rec.kinds:  # θ_n/θ_m of (6): empirical (θ_m as its input) against the identified g_n(s)
        from workbench.plants.beam import beam_model
        from workbench.spec.schema import ArmSpec

        ph = fit.physical
        g = beam_model(ArmSpec(masses=ph.masses, stiffness=ph.stiffness, input=ph.input, coupling=ph.coupling)).tip
        et = F.etfe(rec.motor, rec.outputs[:, [rec.kinds.index(tip)]], Ti)
        s_ = 2j * np.pi * et.freq[1:]
        curves["tip"] = {
            "freq": et.freq[1:], "measured": et.G[0, 1:], "coherence": et.coherence[0, 1:],
            "model": np.polyval(g.num, s_) / np.polyval(g.den, s_),
        }  # fmt: skip
    warnings = []
    for lab, f in figures.items():
        for kind, v in f["outputs"].items():
            # a residual at the fit's numerical floor (a noise-free encoder) is not noise: its correlation says nothing
            if v["whiteness_outside"] > 0.2 and v["residual_rms"] > 1e-4 * v["output_rms"]:
                warnings.append(
                    f"{lab} residuals of {kind} are not white ({v['whiteness_outside']:.0%} of 40 lags outside ±1.96/√N): "
                    "the white-residual standard errors are optimistic (the reported ones are robust to it within a segment)"
                )
    return figures, curves, warnings


def identify(rec, design, ident, *, progress=None) -> Identification:
    """Estimate the arm and motor of ``design`` (a flexible arm's DesignSpec) from the record ``rec``.

    Parameters
    ----------
    rec
        The :class:`~workbench.identification.data.Record`.
    design
        The design it completes: where the masses sit (the levers ρ), the start values, the torque
        constant (unless ``[known]`` gives it) and the controllers of the design file written.
    ident
        The :class:`~workbench.spec.identification.IdentifySpec`: structure, known values, bounds.

    Raises
    ------
    DataError
        Too short a record, a current saturated throughout, a mode of the structure not excited
        or not determined.
    SolverError
        The prediction-error fit did not converge (exit 4: nothing is reported).
    DesignFileError
        The design has no ``[motor]``, its beam is not a cantilever's, or the identification file
        asks for what the record cannot give (the free stiffness without every Θ, bounds that
        exclude the start).
    """
    step = (lambda what, f: progress(what, f)) if progress else (lambda what, f: None)
    if design.motor is None:
        raise DesignFileError(
            "is missing", file=design.path, key="motor", expected="a [motor] table: identify estimates the motor with the arm"
        )
    arm, motor = design.arm, design.motor
    n = arm.n
    masses_measured = sum(k.startswith("mass_") for k in rec.kinds)
    if masses_measured > n:
        raise DataError(f"names {masses_measured} mass angles; the design has {n} masses", file=ident.file, key="columns.masses")
    if ident.stiffness == "free" and masses_measured < n:
        raise DesignFileError(
            "the free stiffness needs every mass angle measured", file=ident.file, key="identify.stiffness",
            expected=f"stiffness = 'scale', or {n} columns in masses",
        )  # fmt: skip
    rho, Q0 = levers(design)
    kn = ident.known
    K = float(kn.get("torque_constant", motor.torque_constant))
    m0 = np.asarray(kn.get("masses", arm.masses), dtype=float)
    if m0.size != n:
        raise DesignFileError(f"has {m0.size} entries; the design has {n} masses", file=ident.file, key="known.masses")
    start = Physical(
        masses=m0, Q=Q0 * float(kn.get("stiffness_scale", 1.0)), rho=rho, inertia=float(kn.get("inertia", motor.inertia)),
        viscous=float(kn.get("viscous", motor.viscous)), coulomb=float(kn.get("coulomb", motor.coulomb)), torque_constant=K,
    )  # fmt: skip
    known = {k for k in kn if k != "torque_constant"} | ({"stiffness"} if "stiffness_scale" in kn else set())
    st = structure_of(start, stiffness=ident.stiffness, known=known)
    Ti, N = rec.period, rec.t.size
    slowest = 2 * np.pi / float(np.min(F.derived(start)["plant.natural_frequencies"]))
    held = held_out_blocks(N, ident.validation)
    n_est = N - int(sum(b1 - b0 for b0, b1 in held))
    if n_est * Ti < 5 * slowest or n_est < 200:
        raise DataError(
            f"the record is too short: {n_est * Ti:.3g} s to fit ({N * Ti:.3g} s in all, {ident.validation:.0%} held out)",
            file=rec.file, expected=f"at least {5 * slowest:.3g} s to fit: 5 periods of the slowest mode (2π/{2 * np.pi / slowest:.4g} rad/s)",
        )  # fmt: skip
    imax = float(np.max(np.abs(rec.current)))
    at_limit = float(np.mean(np.abs(rec.current) >= 0.999 * imax)) if imax > 0 else 1.0
    if at_limit > 0.5:
        raise DataError(
            f"the current is at ±{imax:g} A in {at_limit:.0%} of the samples: saturated throughout",
            file=rec.file, key=f"column '{rec.columns[0] if rec.columns else 'current'}'",
            expected="a record in which the amplifier mostly follows the loop (lower the excitation)",
        )  # fmt: skip
    # 1. the frequency-domain start
    step("frequency-domain start", 0.0)
    band = (4.0 / (N * Ti), 0.45 / Ti)  # from four cycles over the record to just below Nyquist
    e = F.etfe(rec.current, rec.outputs, Ti)  # the start and the excitation check see the whole record; the fit does not
    modes = _mode_excitation(rec, e, start)
    missing = [m for m in modes if m.kind == "clamped" and not m.excited]
    if missing:
        m = missing[0]
        raise DataError(
            f"mode {m.index} of the structure ({m.frequency:.4g} rad/s, {m.frequency / (2 * np.pi):.3g} Hz) is not excited: "
            f"the current's density there is {m.relative_power:.2g} of its peak, coherence {m.coherence:.2f}",
            file=rec.file, expected=f"an excitation up to at least {1.5 * m.frequency / (2 * np.pi):.3g} Hz "
            f"(density ≥ {EXCITED_POWER:g} of the peak)",
        )  # fmt: skip
    code, sigma = rec.modes
    d = 2 + 2 * n
    longest = max(int(round(ident.segment / Ti)), 4 * d)
    seg_est = F.join([F.segments(code, sigma, a, b, longest, 2 * d) for a, b in _complement(held, N)])
    seg_val = F.join([F.segments(code, sigma, a, b, longest, 2 * d) for a, b in held]) if held else None
    if seg_est.start.size == 0:
        raise DataError("the motor never moves one way long enough to fit", file=rec.file, expected="a record with motion")
    try:
        fstart, _ = F.frequency_start(st, e, band, Ti, rec.kinds)
    except (np.linalg.LinAlgError, ValueError):  # no start from the spectra: the design's values alone
        fstart = None
    step("frequency-domain start", 1.0)

    # the refinement starts from the better of the frequency-domain start and the design's values
    def cost(ph):
        w = 1.0 / np.maximum(np.std(rec.outputs, axis=0), 1e-12)
        r, _, mk = F.segment_fit(F.sampled(ph, Ti, rec.kinds), ph.coulomb, rec.outputs, w, seg_est, rec.current, code, sigma)
        return float(np.sum(r[mk] ** 2))

    begin, start_from = start, "the design's values"
    if fstart is not None:
        ph_f = Physical(fstart.masses, fstart.Q, rho, fstart.inertia, start.viscous, start.coulomb, K)
        if cost(ph_f) <= cost(start):
            begin, start_from = ph_f, "frequency-domain fit"
    st = st.with_start(begin)
    lo, hi = _bounds(st, begin, Q0, ident)
    step("prediction-error fit", 0.0)
    fit = F.refine(st, rec, seg_est, rec.kinds, bounds=(lo, hi))
    step("prediction-error fit", 1.0)
    if not fit.converged:  # an iterate is not an optimum: nothing is reported as one
        raise SolverError(
            f"the prediction-error fit did not converge ({fit.message}, {fit.nfev} evaluations): no estimate is reported",
            file=rec.file, expected="a richer or longer record, or [bounds] and [known] values that narrow the search",
        )  # fmt: skip
    est = F.derived(fit.physical)
    se = F.standard_errors(st, fit.p, fit.cov)
    se_white = F.standard_errors(st, fit.p, fit.cov_white)
    wn, wse = est["plant.natural_frequencies"], se["plant.natural_frequencies"]
    for i in range(wn.size):
        if not wse[i] <= MODE_PRECISION * wn[i]:
            raise DataError(
                f"mode {i + 1} of the structure ({wn[i]:.4g} rad/s) is not excited enough: the fit determines it to "
                f"±{wse[i] / wn[i]:.1%}", file=rec.file,
                expected=f"a record that determines every natural frequency to {MODE_PRECISION:.0%} (a longer or richer excitation)",
            )  # fmt: skip
    design_values = F.derived(Physical(np.asarray(arm.masses, float), Q0, rho, motor.inertia, motor.viscous, motor.coulomb, K))

    figures, curves, warnings = _figures_and_curves(rec, fit, e, seg_est, seg_val, held, n)
    result = Identification(
        design=design, spec=ident, record=rec, structure=st, start=begin, start_from=start_from, fit=fit, estimates=est,
        standard_errors=se, standard_errors_white=se_white, design_values=design_values, modes=modes, figures=figures, curves=curves,
        segments=(int(seg_est.start.size), int(seg_val.start.size) if seg_val is not None else 0), warnings=tuple(warnings),
    )  # fmt: skip
    return result
