"""Batched linear algebra on many tiny symmetric positive-definite matrices.

numpy's batched LAPACK calls pay a per-matrix overhead that dominates for 5 x 5 systems; these
routines run the Cholesky factorisation element by element over the whole batch instead (the
matrix index is the last, contiguous axis), which is several times faster for N >= 100.
"""

from __future__ import annotations

import numpy as np


def _columns(M: np.ndarray) -> np.ndarray:
    """(N, n, n) -> contiguous (n, n, N)."""
    return np.ascontiguousarray(np.moveaxis(M, 0, -1))


def cholesky(M: np.ndarray) -> np.ndarray:
    """Lower Cholesky factors of a batch of SPD matrices.

    Args:
        M: Matrices of shape (N, n, n), symmetric positive definite.

    Returns:
        L of shape (n, n, N) (batch last) with M = L L^T; entries above the diagonal are zero.
        A non-positive pivot gives NaN in that sample's factor (callers check).
    """
    A = _columns(M)
    n = A.shape[0]
    L = np.zeros_like(A)
    with np.errstate(invalid="ignore", divide="ignore"):
        for j in range(n):
            s = A[j, j] - (L[j, :j] ** 2).sum(axis=0)
            L[j, j] = np.sqrt(s)
            inv = 1.0 / L[j, j]
            for i in range(j + 1, n):
                L[i, j] = (A[i, j] - (L[i, :j] * L[j, :j]).sum(axis=0)) * inv
    return L


def solve(M: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Solve M X = B for a batch of SPD matrices.

    Args:
        M: Matrices of shape (N, n, n).
        B: Right-hand sides of shape (N, n, k).

    Returns:
        X of shape (N, n, k).
    """
    L = cholesky(M)
    n = L.shape[0]
    b = np.ascontiguousarray(np.moveaxis(B, 0, -1))  # (n, k, N)
    y = np.empty_like(b)
    for i in range(n):
        acc = b[i] - (L[i, :i, None, :] * y[:i]).sum(axis=0) if i else b[i]
        y[i] = acc / L[i, i]
    x = np.empty_like(b)
    for i in range(n - 1, -1, -1):
        acc = y[i] - (L[i + 1:, i, None, :] * x[i + 1:]).sum(axis=0) if i < n - 1 else y[i]
        x[i] = acc / L[i, i]
    return np.moveaxis(x, -1, 0)


def inverse_trace(M: np.ndarray) -> np.ndarray:
    """trace(M^-1) of a batch of SPD matrices (N, n, n) -> (N,): ||L^-1||_F^2."""
    L = cholesky(M)
    n = L.shape[0]
    X = np.zeros_like(L)  # X = L^-1, lower triangular
    for i in range(n):
        X[i, i] = 1.0 / L[i, i]
        for j in range(i):
            X[i, j] = -(L[i, j:i] * X[j:i, j]).sum(axis=0) * X[i, i]
    return (X * X).sum(axis=(0, 1))
