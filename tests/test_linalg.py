"""Batched SPD linear algebra against numpy's LAPACK results."""

from __future__ import annotations

import numpy as np

from pusupu import linalg


def _spd(n_batch: int, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n_batch, n, n + 3))
    return a @ np.swapaxes(a, 1, 2) + 0.1 * np.eye(n)


def test_cholesky_reconstructs():
    """L L^T equals M and L is lower triangular."""
    M = _spd(200, 5, 1)
    L = np.moveaxis(linalg.cholesky(M), -1, 0)
    assert np.allclose(L @ np.swapaxes(L, 1, 2), M, rtol=1e-12, atol=1e-12)
    assert np.all(np.triu(L, 1) == 0.0)


def test_solve_matches_numpy():
    """solve(M, B) equals numpy.linalg.solve for several right-hand sides."""
    M = _spd(300, 5, 2)
    B = np.random.default_rng(3).normal(size=(300, 5, 2))
    assert np.allclose(linalg.solve(M, B), np.linalg.solve(M, B), rtol=1e-10, atol=1e-12)


def test_inverse_trace_matches_numpy():
    """trace(M^-1) equals the trace of numpy's inverse."""
    M = _spd(300, 5, 4)
    ref = np.trace(np.linalg.inv(M), axis1=1, axis2=2)
    assert np.allclose(linalg.inverse_trace(M), ref, rtol=1e-10)


def test_indefinite_gives_nan_not_a_number():
    """A matrix that is not positive definite yields NaN (the caller's signal), not garbage."""
    M = _spd(3, 5, 5)
    M[1] = -M[1]
    tr = linalg.inverse_trace(M)
    assert np.isnan(tr[1]) and np.all(np.isfinite(tr[[0, 2]]))
