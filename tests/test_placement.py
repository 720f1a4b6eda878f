"""Issue 28, item 3: pole placement for one input without importing scipy.signal
(workbench/control/placement.py) gives scipy.signal.place_poles's gain bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import DESIGNS


def _scipy(A, B, poles):
    from scipy.signal import place_poles

    return np.asarray(place_poles(A, B, poles, method="YT").gain_matrix, dtype=float)


def test_the_shipped_retunes_place_scipys_gains():
    # every payload the two-mass design's "poles" retune reads over 30-160 g, and the design's nominal poles
    import workbench
    from workbench.control.placement import place
    from workbench.plants.beam import state_matrices

    d = workbench.design(workbench.load_design(DESIGNS / "feliu-two-mass.toml"), optimise=False)
    arm = d.spec.arm
    poles = d.outer.closed_loop_poles  # what the retune re-places (analysis/loop.py, control/retune.py)
    for m in np.linspace(0.3, 1.6, 14) * arm.masses[-1]:
        A, B = state_matrices(arm, m)
        assert np.array_equal(place(A, B, poles), _scipy(A, B, poles))


@pytest.mark.parametrize("n", [2, 3, 4, 6])
def test_random_systems_place_scipys_gains(n):
    from workbench.control.placement import place

    rng = np.random.default_rng(n)
    for _ in range(20):
        A, B = rng.normal(size=(n, n)), rng.normal(size=(n, 1))
        k = rng.integers(0, n // 2 + 1)  # k complex pairs, the rest real
        pairs = rng.normal(-1, 0.5, k) + 1j * rng.uniform(0.2, 2, k)
        poles = np.concatenate([pairs, pairs.conj(), rng.normal(-2, 1, n - 2 * k)])
        rng.shuffle(poles)
        got, want = place(A, B, poles), _scipy(A, B, poles)
        assert np.array_equal(got, want)
        assert np.allclose(np.sort_complex(np.linalg.eigvals(A - B @ got)), np.sort_complex(poles), atol=1e-6 * n)


def test_what_cannot_be_placed_is_scipys_error():
    from workbench.control.placement import place

    A = np.diag([1.0, 2.0])
    with pytest.raises(ValueError, match="conjugates"):
        place(A, np.array([[1.0], [1.0]]), [-1 + 1j, -2.0])
    with pytest.raises(ValueError, match="can't be placed"):
        place(np.diag([1.0, 1.0]), np.array([[1.0], [0.0]]), [-1.0, -2.0])  # the second state is not reached


def test_a_verify_with_the_poles_retune_does_not_import_scipy_signal(tmp_path):
    import subprocess
    import sys

    code = (
        "import sys, workbench\n"
        f"vr = workbench.verify(workbench.load_design({str(DESIGNS / 'feliu-two-mass.toml')!r}))\n"
        "assert any(s.retune == 'poles' for s in vr.design.spec.scenarios)\n"
        "print('scipy.signal' in sys.modules)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "False"
