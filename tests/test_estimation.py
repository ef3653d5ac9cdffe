"""The consequent solvers of the T–S fit: every code path against a dense closed form.

The solvers switch between dense and sparse algorithms on the size of the problem; the
thresholds are lowered here (monkeypatch) so that small seeded problems take each path, and
each path is compared with numpy's dense formula for the same estimate.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from pusupu.identification import estimation
from pusupu.identification.estimation import (
    estimate,
    min_norm_least_squares,
    ridge_least_squares,
    rls_information,
    rls_recursive,
)
from pusupu.identification.exceptions import IdentificationError

SOLVER_RTOL = 1e-8  # [-] an iterative or factorised solve against numpy's dense one


def _problem(n: int, p: int, outputs: int, seed: int, rank: int | None = None):
    """A sparse X (N, P) of the given rank, Y (N, m) or (N,) for m = 0, and a prior P0."""
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n, p)) * (rng.random((n, p)) < 0.6)
    if rank is not None:
        x = x[:, :rank] @ rng.normal(size=(rank, p))
    shape = (n,) if outputs == 0 else (n, outputs)
    y = rng.normal(size=shape)
    p0 = rng.normal(size=(p,) if outputs == 0 else (p, outputs))
    return sp.csr_matrix(x), y, p0


def _ridge(x, y, lam, p0=None):
    xd = x.toarray()
    p0 = np.zeros((xd.shape[1],) + y.shape[1:]) if p0 is None else p0
    gram = xd.T @ xd + lam * np.eye(xd.shape[1])
    return p0 + np.linalg.solve(gram, xd.T @ (y - xd @ p0))


@pytest.mark.parametrize("gram_max", [0, 10**6])
@pytest.mark.parametrize("x_max", [0, 10**9])
@pytest.mark.parametrize(("n", "p"), [(40, 12), (9, 25)])
@pytest.mark.parametrize("outputs", [0, 2])
def test_ridge_every_path_is_the_closed_form(monkeypatch, gram_max, x_max, n, p, outputs):
    """Primal and dual (Woodbury), dense and sparse Gram, Cholesky and sparse LU: one answer."""
    monkeypatch.setattr(estimation, "DENSE_GRAM_MAX", gram_max)
    monkeypatch.setattr(estimation, "DENSE_X_MAX", x_max)
    x, y, p0 = _problem(n, p, outputs, seed=n + p + outputs)
    for prior in (None, p0):
        got = ridge_least_squares(x, y, 0.3, prior)
        assert got.shape == (p,) + y.shape[1:]
        np.testing.assert_allclose(got, _ridge(x, y, 0.3, prior), rtol=SOLVER_RTOL,
                                   atol=SOLVER_RTOL)


@pytest.mark.parametrize("dense_max", [0, 10**9])
@pytest.mark.parametrize("outputs", [0, 3])
def test_min_norm_solution_is_the_pseudo_inverse_one(monkeypatch, dense_max, outputs):
    """On a rank-deficient X, gelsd and LSMR give P0 + pinv(X) (Y - X P0), with or without P0."""
    monkeypatch.setattr(estimation, "DENSE_LSTSQ_MAX", dense_max)
    x, y, p0 = _problem(30, 20, outputs, seed=7 + outputs, rank=8)
    xd = x.toarray()
    for prior in (None, p0):
        ref = np.zeros_like(p0) if prior is None else prior
        expected = ref + np.linalg.pinv(xd) @ (y - xd @ ref)
        got = min_norm_least_squares(x, y, prior)
        assert got.shape == p0.shape
        np.testing.assert_allclose(got, expected, rtol=1e-6, atol=1e-9)


def test_recursive_rls_memory_cap_is_exactly_the_covariance_size(monkeypatch):
    """The recursive form refuses a P x P covariance of more than the cap, and only then."""
    x, y, _ = _problem(12, 10, 1, seed=3)
    monkeypatch.setattr(estimation, "RECURSIVE_MAX_BYTES", 8 * 10 * 10)
    np.testing.assert_allclose(rls_recursive(x, y, 1e3), rls_information(x, y, 1e3),
                               rtol=1e-6)
    monkeypatch.setattr(estimation, "RECURSIVE_MAX_BYTES", 8 * 10 * 10 - 1)
    with pytest.raises(IdentificationError, match="dense 10 x 10 covariance .* GiB.*information"):
        rls_recursive(x, y, 1e3)


def test_recursive_rls_refusal_gives_the_covariance_size_in_gib_and_the_alternative():
    """P = 2**15 parameters: the P x P float64 covariance is 8 * 2**30 bytes = 8.0 GiB.

    The refusal (over the 256 MiB cap, before any allocation) states that size by hand and
    names the form that gives the same parameters.
    """
    x = sp.csr_matrix((1, 2**15))
    with pytest.raises(IdentificationError, match=(
            r"^recursive RLS needs a dense 32768 x 32768 covariance \(8\.0 GiB\); "
            r"use rls_form='information', which gives the same parameters exactly$")):
        rls_recursive(x, np.zeros(1), 1e3)


def test_recursive_rls_with_a_prior_starts_from_it():
    """With P0, recursive RLS equals P0 + (X^T X + I/alpha)^-1 X^T (Y - X P0)."""
    x, y, p0 = _problem(25, 6, 2, seed=11)
    np.testing.assert_allclose(rls_recursive(x, y, 50.0, p0), _ridge(x, y, 1 / 50.0, p0),
                               rtol=1e-9)
    single = rls_recursive(x, y[:, 0], 50.0, p0[:, 0])
    assert single.shape == (6,)
    np.testing.assert_allclose(single, _ridge(x, y[:, 0], 1 / 50.0, p0[:, 0]), rtol=1e-9)


@pytest.mark.parametrize(("method", "lam", "form", "expected"), [
    ("rls", None, "information", lambda x, y, a: _ridge(x, y, 1 / a)),
    ("rls", None, "recursive", lambda x, y, a: _ridge(x, y, 1 / a)),
    ("ls", None, "information", lambda x, y, a: _ridge(x, y, 1 / a)),
    ("ls", 0.5, "information", lambda x, y, a: _ridge(x, y, 0.5)),
    ("ls", 0.0, "information", lambda x, y, a: np.linalg.pinv(x.toarray()) @ y),
])
def test_estimate_dispatches_to_the_named_estimator(method, lam, form, expected):
    """estimate(): RLS is ridge with lam = 1/alpha (either form); 'ls' takes lam, 0 min-norm."""
    x, y, _ = _problem(20, 8, 2, seed=5)
    got = estimate(x, y, method, 40.0, lam, rls_form=form)
    np.testing.assert_allclose(got, expected(x, y, 40.0), rtol=1e-7, atol=1e-10)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"method": "rls", "lam": 0.1}, "lam applies to method='ls'"),
    ({"method": "ls", "lam": -1.0}, "lam must be a finite number >= 0, got -1.0"),
    ({"method": "ls", "lam": float("nan")}, "lam must be a finite number >= 0, got nan"),
    ({"method": "svd", "lam": None}, "unknown method 'svd'; expected one of 'ls', 'rls'"),
    ({"method": "ls", "lam": None, "alpha": 0.0}, "RLS alpha must be a finite number > 0"),
    ({"method": "ls", "lam": None, "rls_form": "fast"},
     "unknown rls_form 'fast'; expected one of 'information', 'recursive'"),
])
def test_estimate_names_the_bad_choice(kwargs, match):
    """A bad method, form, alpha or lam is an IdentificationError naming the value."""
    x, y, _ = _problem(10, 4, 1, seed=1)
    args = {"alpha": 10.0, "rls_form": "information", **kwargs}
    with pytest.raises(IdentificationError, match=match):
        estimate(x, y, args["method"], args["alpha"], args["lam"], rls_form=args["rls_form"])


def test_ridge_needs_a_positive_weight():
    """ridge_least_squares with lam = 0 names the weight and points to the min-norm solver."""
    x, y, _ = _problem(10, 4, 1, seed=2)
    with pytest.raises(IdentificationError, match="ridge weight lam must be > 0 here, got 0.0"):
        ridge_least_squares(x, y, 0.0)


@pytest.mark.parametrize(("smallest", "consistent", "rtol"), [
    (1e-6, True, 1e-8),    # exact data: the stopping tests on the residual decide
    (1e-9, False, 1e-5),   # noisy data, condition 1e9: the condition limit decides
])
def test_lsmr_path_converges_on_ill_conditioned_problems(monkeypatch, smallest, consistent,
                                                         rtol):
    """The sparse min-norm path reaches the SVD solution at condition numbers up to 1e9."""
    monkeypatch.setattr(estimation, "DENSE_LSTSQ_MAX", 0)
    rng = np.random.default_rng(3)
    n, p = 60, 20
    u, _ = np.linalg.qr(rng.normal(size=(n, p)))
    v, _ = np.linalg.qr(rng.normal(size=(p, p)))
    xd = u * np.logspace(0.0, np.log10(smallest), p) @ v.T
    y = xd @ rng.normal(size=(p, 2)) if consistent else rng.normal(size=(n, 2))
    expected = np.linalg.lstsq(xd, y, rcond=None)[0]
    got = min_norm_least_squares(sp.csr_matrix(xd), y)
    assert np.abs(got - expected).max() <= rtol * np.abs(expected).max()
