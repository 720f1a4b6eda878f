"""The settling-time and overshoot definitions against closed-form responses."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import optimize

from workbench.metrics import overshoot, settling_time


def test_first_order_settling_closed_form():
    # y = 1 − e^{−t/τ}: |y − 1| ≤ 1 % from t = τ·ln(100) on.
    tau = 0.05
    t = np.linspace(0, 1, 2001)
    ts = settling_time(t, 1 - np.exp(-t / tau), 1.0, band=0.01)
    assert ts == pytest.approx(tau * np.log(100), abs=1e-5)


def test_second_order_settling_and_overshoot_closed_form():
    # y = 1 − e^{−ζωt}(cos ω_d t + ζ/√(1−ζ²) sin ω_d t): overshoot e^{−ζπ/√(1−ζ²)};
    # the settling time is the last crossing of the 1 % band, found here by root-finding.
    z, w = 0.4, 20.0
    wd = w * np.sqrt(1 - z * z)

    def y(t):
        return 1 - np.exp(-z * w * t) * (np.cos(wd * t) + z / np.sqrt(1 - z * z) * np.sin(wd * t))

    t = np.linspace(0, 2, 40001)
    yy = y(t)
    assert overshoot(yy, 1.0) == pytest.approx(np.exp(-z * np.pi / np.sqrt(1 - z * z)), rel=1e-6)
    # exact last crossing: bracket it on a dense grid, refine with brentq
    out = np.nonzero(np.abs(yy - 1) > 0.01)[0][-1]
    f = lambda s: abs(y(s) - 1) - 0.01  # noqa: E731
    exact = optimize.brentq(f, t[out], t[out + 1], xtol=1e-14)
    coarse = np.linspace(0, 2, 4001)  # the metric on a 20× coarser grid, interpolated
    assert settling_time(coarse, y(coarse), 1.0, band=0.01) == pytest.approx(exact, abs=2e-5)


def test_batch_and_edge_cases():
    t = np.linspace(0, 1, 11)
    y = np.stack([np.ones(11), np.linspace(0, 0.5, 11), np.full(11, np.nan)])
    ts = settling_time(t, y, np.ones(3), band=0.01)
    assert ts[0] == 0.0 and np.isinf(ts[1]) and np.isinf(ts[2])
    assert overshoot(-np.linspace(0, 1.2, 5), -1.0) == pytest.approx(0.2)  # a negative step
