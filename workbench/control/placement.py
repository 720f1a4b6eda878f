"""Pole placement for one input, without importing ``scipy.signal`` (1.5 s of a fresh command).

``scipy.signal.place_poles`` (Kautsky, Nichols & Van Dooren 1985, "Robust pole assignment in linear state
feedback", Int. J. Control 41, pp. 1129-1155) has nothing to optimise when B has rank one: the transfer
matrix X is one vector of each pole's kernel, and K follows from two solves. :func:`place` is that branch
transcribed — the same ordering of the poles, the same ``scipy.linalg.qr`` calls and numpy operations in the
same order — so its gain is scipy's bit for bit (``tests/test_placement.py`` holds them equal). A B of rank
above one goes to ``scipy.signal.place_poles`` itself (method "YT").
"""

from __future__ import annotations

import numpy as np

__all__ = ["place"]


def _ordered(poles: np.ndarray) -> np.ndarray:
    """The real poles sorted, then each complex pair (negative imaginary part first), sorted: scipy's
    ``_order_complex_poles``. Raises ``ValueError`` for a complex pole without its conjugate."""
    ordered = np.sort(poles[np.isreal(poles)])
    pairs = []
    for p in np.sort(poles[np.imag(poles) < 0]):
        if np.conj(p) in poles:
            pairs.extend((p, np.conj(p)))
    ordered = np.hstack((ordered, pairs))
    if poles.shape[0] != len(ordered):
        raise ValueError("Complex poles must come with their conjugates")
    return ordered


def place(A, B, poles) -> np.ndarray:
    """The gain K (inputs × states) that puts the eigenvalues of A − B·K at ``poles``.

    Parameters
    ----------
    A, B
        The state matrices (n × n, n × m).
    poles
        n poles, complex ones in conjugate pairs.

    Raises
    ------
    ValueError
        Shapes that do not fit, a pole repeated more often than rank(B), or poles that cannot be placed
        (an uncontrollable pair (A, B)): scipy's messages.
    """
    import scipy.linalg

    A, B = np.asarray(A), np.asarray(B)
    poles = np.asarray(poles)
    if poles.ndim > 1:
        raise ValueError("Poles must be a 1D array like.")
    poles = _ordered(poles)
    if A.ndim != 2 or B.ndim != 2 or A.shape[0] != A.shape[1] or len(poles) != A.shape[0]:
        raise ValueError(f"A {A.shape}, B {B.shape} and {len(poles)} poles do not fit")
    rank = np.linalg.matrix_rank(B)
    if rank != 1 or B.shape[0] == rank:  # something to optimise (or B square): scipy's own loop
        from scipy.signal import place_poles

        return np.asarray(place_poles(A, B, poles, method="YT").gain_matrix, dtype=float)
    for p in poles:
        if sum(p == poles) > rank:
            raise ValueError("at least one of the requested pole is repeated more than rank(B) times")
    u, z = scipy.linalg.qr(B, mode="full")  # step A (KNV p. 1132)
    u0, u1, z = u[:, :rank], u[:, rank:], z[:rank, :]
    columns = []
    skip = False
    for j in range(B.shape[0]):  # step F: one vector of each pole's kernel
        if skip:
            skip = False
            continue
        space = np.dot(u1.T, A - poles[j] * np.eye(B.shape[0])).T
        Q, _ = scipy.linalg.qr(space, mode="full")
        kernel = Q[:, space.shape[1] :]
        x = np.sum(kernel, axis=1)[:, np.newaxis]
        x = x / np.linalg.norm(x)
        if ~np.isreal(poles[j]):
            x = np.hstack([np.real(x), np.imag(x)])
            skip = True
        columns.append(x)
    X = columns[0]
    for x in columns[1:]:
        X = np.hstack((X, x))
    X = X.astype(complex)
    idx = 0
    while idx < poles.shape[0] - 1:  # a complex pair's columns back to Re ∓ i·Im
        if ~np.isreal(poles[idx]):
            re, im = X[:, idx].copy(), X[:, idx + 1]
            X[:, idx] = re - 1j * im
            X[:, idx + 1] = re + 1j * im
            idx += 1
        idx += 1
    try:
        m = np.linalg.solve(X.T, np.dot(np.diag(poles), X.T)).T
        gain = np.linalg.solve(z, np.dot(u0.T, m - A))
    except np.linalg.LinAlgError as exc:
        raise ValueError(
            "The poles you've chosen can't be placed. Check the controllability matrix and try another set of poles"
        ) from exc
    return np.real(-gain)
