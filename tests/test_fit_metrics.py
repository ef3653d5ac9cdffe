"""Training metrics of a fit, from hand-computed residuals, and estimate()'s default form."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from pusupu.identification import FitMetrics
from pusupu.identification.estimation import estimate, rls_information

EXACT = 1e-12  # [-] round-off of a few float64 operations


def test_metrics_of_one_error_of_six_by_hand():
    """Outputs 1, 2, 3, 4 fitted as 1, 2, 3, 10: one error of 6 [output units].

    RMSE = sqrt(36 / 4) = 3, max |err| = 6, std(y) = sqrt(1.25) (population), so
    NRMSE = 3 / sqrt(1.25) and R^2 = 1 - SSE / SST = 1 - 36 / 5 = -6.2 (worse than the mean);
    the counts are ints. (An RMSE of 1 or 2 would not tell rmse**2 from rmse**3 or 2 rmse.)
    """
    m = FitMetrics.from_residuals(np.array([1.0, 2.0, 3.0, 4.0]),
                                  np.array([1.0, 2.0, 3.0, 10.0]), np.int64(7), np.int64(21))
    assert m.rmse == pytest.approx(3.0, rel=EXACT)
    assert m.max_abs_error == pytest.approx(6.0, rel=EXACT)
    assert m.nrmse == pytest.approx(3.0 / np.sqrt(1.25), rel=EXACT)
    assert m.r2 == pytest.approx(-6.2, rel=EXACT)
    assert (m.n_samples, m.n_rules, m.n_parameters) == (4, 7, 21)
    assert all(type(v) is int for v in (m.n_samples, m.n_rules, m.n_parameters))


def test_estimate_defaults_to_the_information_form_of_rls():
    """estimate(x, y, "rls", alpha, None) without rls_form is the closed (information) form."""
    rng = np.random.default_rng(4)
    x = sp.csr_matrix(rng.normal(size=(20, 6)))
    y = rng.normal(size=(20, 2))
    np.testing.assert_array_equal(estimate(x, y, "rls", 40.0, None), rls_information(x, y, 40.0))
