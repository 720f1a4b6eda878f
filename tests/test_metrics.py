"""Step-information figures against closed forms (workbench/metrics.py)."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.metrics import overshoot, rise_time, settling_time


def test_first_order_step():
    # y = 1 − e^(−t): 10–90 % rise ln 9 = 2.1972 s, 1 % settling ln 100 = 4.6052 s, no overshoot
    t = np.linspace(0, 20, 200_001)
    y = (1 - np.exp(-t))[None, :]
    assert rise_time(t, y, np.array([1.0]))[0] == pytest.approx(np.log(9), abs=1e-6)
    assert settling_time(t, y, np.array([1.0]))[0] == pytest.approx(np.log(100), abs=1e-6)
    assert overshoot(y, np.array([1.0]))[0] == 0.0


def test_second_order_step():
    # ζ = 0.5, ω_n = 1: overshoot e^(−πζ/√(1−ζ²)) = 16.3 %; a response that never reaches 90 % never rises
    z, w = 0.5, 1.0
    t = np.linspace(0, 40, 400_001)
    wd = w * np.sqrt(1 - z * z)
    y = 1 - np.exp(-z * w * t) * (np.cos(wd * t) + z / np.sqrt(1 - z * z) * np.sin(wd * t))
    assert overshoot(y[None, :], np.array([1.0]))[0] == pytest.approx(np.exp(-np.pi * z / np.sqrt(1 - z * z)), abs=1e-6)
    assert rise_time(t, 0.5 * y[None, :], np.array([1.0]))[0] == np.inf
