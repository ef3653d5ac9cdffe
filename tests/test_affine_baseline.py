"""The affine least-squares baseline of the identification study, against hand-built data."""

from __future__ import annotations

import numpy as np
import pytest

from pusupu.errors import InputError
from pusupu.identification import AffineModel, IdentificationError

EXACT = 1e-10  # [-] a least-squares solve of exactly affine data


def test_exactly_affine_data_is_recovered_with_its_sample_count():
    """An exactly affine y = c + x W is recovered (offset far from 0, inputs on many scales)."""
    rng = np.random.default_rng(1)
    x = np.column_stack([rng.uniform(-0.015, 0.015, 40), 0.6 + rng.uniform(-0.01, 0.01, 40),
                         rng.uniform(-0.03, 0.03, 40)])
    w = np.array([[1e3, -2.0], [5e2, 3.0], [-7.0, 40.0]])
    c = np.array([180.0, -3.0])
    model = AffineModel.fit(x, c + x @ w)
    np.testing.assert_allclose(model.slopes, w, rtol=EXACT)
    np.testing.assert_allclose(model.intercept, c, rtol=EXACT)
    assert model.n_samples == 40
    np.testing.assert_allclose(model.predict(x[3]), c + x[3] @ w, rtol=EXACT)


def test_n_plus_one_samples_suffice_and_n_do_not():
    """With n inputs, n + 1 samples in general position fit exactly; n samples are refused."""
    x = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 2.0]])
    y = (3.0 + x @ np.array([2.0, -1.0]))[:, None]
    model = AffineModel.fit(x, y)
    np.testing.assert_allclose(model.slopes[:, 0], [2.0, -1.0], rtol=EXACT)
    with pytest.raises(IdentificationError,
                       match="an affine fit of 2 inputs needs at least 3 samples, got 2"):
        AffineModel.fit(x[:2], y[:2])


def test_a_constant_input_gets_zero_slope_and_the_rest_still_fits():
    """A constant input column gets slope 0 (not NaN); the other slopes are unaffected."""
    rng = np.random.default_rng(2)
    x = np.column_stack([rng.normal(size=30), np.full(30, 0.6), rng.normal(size=30)])
    y = (1.0 + 2.0 * x[:, 0] - 4.0 * x[:, 2])[:, None]
    model = AffineModel.fit(x, y)
    np.testing.assert_allclose(model.slopes[:, 0], [2.0, 0.0, -4.0], atol=EXACT)
    np.testing.assert_allclose(model.predict(x), y, rtol=EXACT)


def test_a_constant_input_whose_float_mean_is_off_by_an_ulp_still_gets_zero_slope():
    """Constants whose float mean is not the constant (0.1 over 7 samples, 0.3 over 31) get slope 0.

    The centred column is then an ulp, not zero; scaling it by its std (an ulp too) made a
    unit column and a slope of round-off over an ulp (64 per unit for 0.1 over 7 samples)
    with a compensating intercept. Expected: y = 1 + 2 x0 - 4 x2 exactly, slope 0 on x1, and
    moving x1 away from its training value leaves the prediction unchanged.
    """
    for value, n in ((0.1, 7), (0.3, 31), (0.7, 100)):
        rng = np.random.default_rng(0)
        x = np.column_stack([rng.normal(size=n), np.full(n, value), rng.normal(size=n)])
        assert x[:, 1].mean() != value  # the case of the bug: an inexact float mean
        y = (1.0 + 2.0 * x[:, 0] - 4.0 * x[:, 2])[:, None]
        model = AffineModel.fit(x, y)
        np.testing.assert_allclose(model.slopes[:, 0], [2.0, 0.0, -4.0], atol=EXACT)
        np.testing.assert_allclose(model.intercept, [1.0], atol=EXACT)
        moved = x[:5].copy()
        moved[:, 1] = 5.0
        np.testing.assert_allclose(model.predict(moved), y[:5], atol=EXACT)


def test_too_few_samples_names_the_sample_count_not_the_input_count():
    """Three inputs and two samples: 'needs at least 4 samples, got 2' (N, not n = 3)."""
    with pytest.raises(IdentificationError,
                       match="^an affine fit of 3 inputs needs at least 4 samples, got 2$"):
        AffineModel.fit(np.array([[0.0, 1.0, 2.0], [1.0, 0.0, 3.0]]), np.ones((2, 1)))


def test_bad_inputs_and_outputs_are_named():
    """Wrong shapes, counts and column numbers are InputErrors naming inputs or outputs."""
    x, y = np.zeros((5, 2)), np.zeros((5, 1))
    with pytest.raises(InputError, match=r"^inputs must have shape \(N, n\)"):
        AffineModel.fit(np.zeros(5), y)
    with pytest.raises(InputError, match=r"^outputs must have shape \(N, n\)"):
        AffineModel.fit(x, np.zeros((5, 1, 1)))
    with pytest.raises(InputError, match="^inputs has 5 samples but outputs has 4"):
        AffineModel.fit(x, y[:4])
    model = AffineModel.fit(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]), np.ones((3, 1)))
    with pytest.raises(InputError, match=r"^inputs must have shape \(N, 2\), got \(1, 3\)"):
        model.predict(np.zeros(3))
