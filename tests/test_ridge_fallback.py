"""The ridge solver's fallback when the Cholesky factorisation of its Gram matrix fails.

X^T X + lam I is positive definite in exact arithmetic, but rounding can spoil that for a
tiny lam; the solver then solves the symmetric system directly. Cholesky is made to fail
here (monkeypatch) so that seeded small problems take the fallback on both forms (primal
N >= P, dual N < P), and the result is compared with numpy's dense closed form.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

from pusupu.identification import estimation
from pusupu.identification.estimation import ridge_least_squares

SOLVER_RTOL = 1e-8  # [-] a factorised solve against numpy's dense one


def _failing_cholesky(*args, **kwargs):
    raise sla.LinAlgError("not positive definite (forced)")


@pytest.mark.parametrize(("n", "p"), [(40, 12), (9, 25)])
def test_when_cholesky_fails_the_symmetric_solve_gives_the_closed_form(monkeypatch, n, p):
    """P0 + (X^T X + lam I)^-1 X^T (Y - X P0), lam = 0.3, with Cholesky refusing to factorise."""
    monkeypatch.setattr(estimation.sla, "cho_factor", _failing_cholesky)
    rng = np.random.default_rng(n + p)
    xd = rng.normal(size=(n, p)) * (rng.random((n, p)) < 0.6)
    y = rng.normal(size=(n, 2))
    p0 = rng.normal(size=(p, 2))
    expected = p0 + np.linalg.solve(xd.T @ xd + 0.3 * np.eye(p), xd.T @ (y - xd @ p0))
    got = ridge_least_squares(sp.csr_matrix(xd), y, 0.3, p0)
    np.testing.assert_allclose(got, expected, rtol=SOLVER_RTOL, atol=SOLVER_RTOL)
