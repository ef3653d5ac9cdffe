"""The shared fit pipeline's defaults, the default partitions and the estimators' P0 paths."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.sparse as sp
from conftest import attributed_to_caller

from pusupu.identification import (
    DEFAULT_PARTITIONS,
    ConstantInputWarning,
    IdentificationError,
    TSFuzzyModel,
)
from pusupu.identification.estimation import check_prior, estimate
from pusupu.identification.fitting import fit_consequents, resolve_partitions


def test_the_default_partitions_are_the_pose_default_for_five_inputs_else_three():
    """None: DEFAULT_PARTITIONS = (2, 2, 2, 2, 2) for five inputs, K = 3 otherwise; given: kept."""
    assert DEFAULT_PARTITIONS == (2, 2, 2, 2, 2)
    assert resolve_partitions(None, 5) == (2, 2, 2, 2, 2)
    assert resolve_partitions(None, 2) == 3
    assert resolve_partitions((4, 5), 2) == (4, 5)


def test_fit_consequents_defaults_are_the_documented_settings():
    """No settings: RLS, product, alpha = 1e4, information form, affine prior (bit for bit)."""
    rng = np.random.default_rng(2)
    x = rng.uniform(size=(120, 2))
    y = np.sin(3 * x[:, 0]) + x[:, 1] ** 2
    res = fit_consequents(x, y[:, None], (3, 3))
    ref = TSFuzzyModel.fit(x, y, (3, 3), method="rls", tnorm="product", alpha=1.0e4,
                           rls_form="information", prior="affine")
    np.testing.assert_array_equal(res.consequents[:, :, 0], ref.consequents)
    assert res.rule_base.tnorm == "product"


def test_fit_consequents_warns_at_its_caller_by_default():
    """By default a constant input warns at the line calling fit_consequents (stacklevel 2)."""
    rng = np.random.default_rng(3)
    x = np.column_stack([rng.uniform(size=60), np.full(60, 0.5)])
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        fit_consequents(x, np.sin(3 * x[:, :1]), 3)
    assert [r.category for r in rec] == [ConstantInputWarning]
    assert attributed_to_caller(rec[0], __file__)


def test_unregularised_least_squares_starts_from_p0():
    """Unregularised on a rank-deficient X (8 x 12): P0 + pinv(X) (Y - X P0), P0 matters."""
    rng = np.random.default_rng(6)
    xd = rng.normal(size=(8, 12))
    y = rng.normal(size=(8, 2))
    p0 = rng.normal(size=(12, 2))
    got = estimate(sp.csr_matrix(xd), y, "ls", 1.0, 0.0, p0=p0)
    np.testing.assert_allclose(got, p0 + np.linalg.pinv(xd) @ (y - xd @ p0), rtol=1e-8,
                               atol=1e-10)


def test_an_unknown_prior_lists_the_known_ones():
    """The message names the bad prior and the two known ones, comma-separated."""
    with pytest.raises(IdentificationError,
                       match="^unknown prior 'flat'; expected one of 'affine', 'zero'$"):
        check_prior("flat")
