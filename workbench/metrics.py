"""Step-response figures, defined once and used everywhere (design, verify, sweep).

Settling time: the time after which |y − y_target| stays within
``band``·|y_target − y_0|, with y_target the commanded final value (not the
simulated final value: a loop that stops short of its target has not settled).
The crossing is interpolated linearly between samples. ``inf`` when the response
is still outside the band at the end of the record.

Overshoot: max(0, max_t (y − y_target)/(y_target − y_0)), a fraction.

Rise time: from the first time y reaches 10 % of the step to the first time it reaches 90 %
(MATLAB's ``stepinfo`` default), interpolated linearly; ``inf`` when it never reaches 90 %.

All functions work on a batch: ``y`` is (..., n_t) and the figures are (...).
"""

from __future__ import annotations

import numpy as np

__all__ = ["settling_time", "overshoot", "rise_time", "tracking_figures", "baseline_comparison"]


def settling_time(t: np.ndarray, y: np.ndarray, target, y0=0.0, band: float = 0.01) -> np.ndarray:
    """Settling time of ``y(t)`` into ``band`` around ``target`` (see module doc)."""
    y = np.asarray(y, dtype=float)
    t = np.asarray(t, dtype=float)
    target = np.asarray(target, dtype=float)[..., None]
    scale = np.abs(target - np.asarray(y0, dtype=float)[..., None])
    dev = np.abs(y - target) - band * scale  # > 0 outside the band
    dev = np.where(np.isfinite(dev), dev, np.inf)
    outside = dev > 0
    n = y.shape[-1]
    any_out = outside.any(axis=-1)
    # index of the last sample outside the band
    last = n - 1 - np.argmax(outside[..., ::-1], axis=-1)
    res = np.zeros(y.shape[:-1])
    res = np.where(any_out, np.inf, t[0] if n else 0.0)
    inside_after = any_out & (last < n - 1)
    if np.any(inside_after):
        li = np.where(inside_after, last, 0)
        d0 = np.take_along_axis(dev, li[..., None], axis=-1)[..., 0]
        d1 = np.take_along_axis(dev, (li + 1)[..., None], axis=-1)[..., 0]
        frac = np.where(np.isfinite(d0) & (d0 - d1 > 0), d0 / np.where(d0 - d1 > 0, d0 - d1, 1.0), 1.0)
        tc = t[li] + np.clip(frac, 0.0, 1.0) * (t[li + 1] - t[li])
        res = np.where(inside_after, tc, res)
    return res


def _first_crossing(t: np.ndarray, frac: np.ndarray, level: float) -> np.ndarray:
    """The first time ``frac`` (..., n_t) reaches ``level``, interpolated; inf if never."""
    above = np.where(np.isfinite(frac), frac, -np.inf) >= level
    first = np.argmax(above, axis=-1)
    ok = above.any(axis=-1)
    i0 = np.maximum(first - 1, 0)
    f0 = np.take_along_axis(frac, i0[..., None], axis=-1)[..., 0]
    f1 = np.take_along_axis(frac, first[..., None], axis=-1)[..., 0]
    with np.errstate(invalid="ignore", divide="ignore"):
        w = np.where((first > 0) & (f1 != f0), (level - f0) / (f1 - f0), 1.0)
    tc = t[i0] + np.clip(w, 0.0, 1.0) * (t[first] - t[i0])
    return np.where(ok, np.where(first > 0, tc, t[0]), np.inf)


def rise_time(t: np.ndarray, y: np.ndarray, target, y0=0.0, low: float = 0.1, high: float = 0.9) -> np.ndarray:
    """10–90 % rise time of ``y(t)`` towards ``target`` (see module doc)."""
    y = np.asarray(y, dtype=float)
    t = np.asarray(t, dtype=float)
    target = np.asarray(target, dtype=float)[..., None]
    y0 = np.asarray(y0, dtype=float)[..., None]
    frac = (y - y0) / (target - y0)
    return _first_crossing(t, frac, high) - _first_crossing(t, frac, low)


def overshoot(y: np.ndarray, target, y0=0.0) -> np.ndarray:
    """Overshoot as a fraction of the step (0 when the response never passes the target)."""
    y = np.asarray(y, dtype=float)
    target = np.asarray(target, dtype=float)
    step = target - np.asarray(y0, dtype=float)
    rel = (y - target[..., None]) / step[..., None]
    rel = np.where(np.isfinite(rel), rel, np.inf)
    return np.maximum(0.0, rel.max(axis=-1))


def tracking_figures(t: np.ndarray, deviation: np.ndarray, torque: np.ndarray, blowup_time: np.ndarray) -> dict:
    """Figures of a batch tracking C: ``deviation`` (members, n) in m, ``torque`` (members, n, 3).

    max / rms / final deviation in mm (final: the last sample), peak |T_i| over
    joints and time (N·m), ``stable`` (no divergence). A diverged member's
    figures are NaN (its run has no meaningful maximum).
    """
    dev = np.asarray(deviation, dtype=float)
    stable = ~np.isfinite(blowup_time)
    with np.errstate(invalid="ignore"):
        mx = np.where(stable, np.nanmax(np.where(np.isfinite(dev), dev, -np.inf), axis=1), np.nan)
        rms = np.where(stable, np.sqrt(np.nanmean(dev**2, axis=1)), np.nan)
        peak = np.where(stable, np.nanmax(np.abs(torque).reshape(dev.shape[0], -1), axis=1), np.nan)
    return {
        "stable": stable,
        "max_error_mm": 1e3 * mx,
        "rms_error_mm": 1e3 * rms,
        "final_error_mm": np.where(stable, 1e3 * dev[:, -1], np.nan),
        "peak_torque": peak,
        "blowup_time": np.asarray(blowup_time, dtype=float),
    }


def baseline_comparison(max_error_mm, base_max_error_mm) -> dict:
    """``max_error_change_mm`` (difference) and ``max_error_ratio`` (NaN for a zero
    baseline) of a scenario's maximum deviation against its baseline scenario's."""
    mx = np.asarray(max_error_mm, dtype=float)
    base = np.asarray(base_max_error_mm, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(base != 0, mx / np.where(base != 0, base, 1.0), np.nan)
    return {"max_error_change_mm": mx - base, "max_error_ratio": ratio}
