"""fit_consequents called directly: its own refusals word for word, their order, the thresholds.

The model classes check most settings before they reach ``fit_consequents``, so these checks
are only seen by a caller of the shared pipeline itself (it is public in
``pusupu.identification.fitting``). Expected texts are the documented messages; thresholds come from
``CONSTANT_INPUT_RTOL`` and the rule-base sizes the result reports.
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

from pusupu.errors import InputError
from pusupu.identification import (
    DEFAULT_PARTITIONS,
    IdentificationError,
    UnderdeterminedWarning,
)
from pusupu.identification.fitting import fit_consequents
from pusupu.identification.rule_base import CONSTANT_INPUT_RTOL


def _data(n: int = 80) -> tuple[np.ndarray, np.ndarray]:
    """Two inputs in [0, 1] and one smooth output."""
    x = np.random.default_rng(21).uniform(size=(n, 2))
    return x, (np.sin(3.0 * x[:, 0]) + x[:, 1] ** 2)[:, None]


def _raises(error: type[Exception], text: str):
    return pytest.raises(error, match="^" + re.escape(text) + "$")


def test_a_non_finite_input_is_named_as_an_input():
    x, y = _data()
    x[5, 1] = np.nan
    with _raises(InputError, "inputs holds nan at sample 5, column 'b' (1 non-finite entries "
                 "in all); remove or repair those samples"):
        fit_consequents(x, y, 3, input_names=("a", "b"))


def test_a_non_finite_output_is_named_as_an_output():
    x, y = _data()
    y[7, 0] = -np.inf
    with _raises(InputError, "outputs holds -inf at sample 7, column 'F' (1 non-finite entries "
                 "in all); remove or repair those samples"):
        fit_consequents(x, y, 3, output_names=("F",))


def test_outputs_must_have_one_column_per_output_name():
    x, y = _data()
    with _raises(InputError, "outputs must have shape (N, 1), got (80, 2)"):
        fit_consequents(x, np.hstack([y, y]), 3)


def test_sample_counts_of_inputs_and_outputs_must_agree():
    x, y = _data()
    with _raises(InputError, "inputs has 80 samples but outputs has 79; they must have the "
                 "same number of rows"):
        fit_consequents(x, y[:-1], 3)


def test_lam_with_rls_is_refused_by_the_pipeline_itself():
    x, y = _data()
    with _raises(IdentificationError, "lam applies to method='ls'; RLS is regularised by alpha "
                 "(lam = 1/alpha)"):
        fit_consequents(x, y, 3, method="rls", lam=1e-3)


def test_a_bad_partition_is_reported_before_a_constant_output():
    """Configuration first: the partition error wins over the (later) data error."""
    x, y = _data()
    with _raises(IdentificationError, "partitions for input 'x1' is 1; a grid needs at least "
                 "K = 2 fuzzy sets"):
        fit_consequents(x, np.full_like(y, 4.0), (3, 1))


def test_a_constant_second_output_is_named_with_its_value_and_sample_count():
    """Each output is tested against its own range (a varying first output does not hide it)."""
    x, y = _data()
    outputs = np.column_stack([10.0 * y[:, 0], np.full(80, 3.0)])
    with _raises(IdentificationError, "output 'F2' is constant (3) over the 80 samples; a "
                 "constant force means a dead channel or wrong data, there is nothing to "
                 "identify"):
        fit_consequents(x, outputs, 3, output_names=("F1", "F2"))


#: (the output's two values, whether it is constant): the range at, below and above
#: CONSTANT_INPUT_RTOL * max(1, |value|), absolute near zero and relative at 1e3.
THRESHOLD_CASES = [((0.0, 1.0e-12), True), ((0.0, 1.5e-12), False),
                   ((1.0e3, 1.0e3 + 5.0e-10), True), ((1.0e3, 1.0e3 + 2.0e-9), False)]


@pytest.mark.parametrize(("values", "constant"), THRESHOLD_CASES)
def test_an_output_is_constant_up_to_the_documented_relative_range(values, constant):
    assert CONSTANT_INPUT_RTOL == 1e-12  # the cases are written for this threshold
    x, _ = _data()
    y = np.where(np.arange(80) % 2 == 0, *values)[:, None]
    if constant:
        with pytest.raises(IdentificationError, match="^output 'y' is constant"):
            fit_consequents(x, y, 3, method="ls")
    else:
        res = fit_consequents(x, y, 3, method="ls")
        assert np.isfinite(res.train_metrics[0].rmse)


def test_five_inputs_without_partitions_get_the_default_partitions():
    x = np.random.default_rng(22).uniform(size=(200, 5))
    res = fit_consequents(x, x[:, :1] + x[:, 1:2] ** 2)
    assert res.rule_base.partitions == DEFAULT_PARTITIONS


def _one_input(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Samples of one input spanning [0, 1] (both sets of K = 2 fire) and a curved output."""
    x = np.linspace(0.0, 1.0, n)[:, None]
    return x, (x[:, 0] ** 3 + 1.0)[:, None]


def test_exactly_as_many_samples_as_parameters_is_enough_for_unregularised_ls():
    """K = 2 on one input: 2 rules x (1 + 1) = 4 parameters; 4 samples are fitted silently.

    The two rules' blend (1 - t)(a0 + a1 t) + t (b0 + b1 (t - 1)) spans the quadratics in t, so
    the fit's residual is that of the least-squares parabola (numpy.polyfit).
    """
    x, y = _one_input(4)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = fit_consequents(x, y, 2, method="ls", lam=0.0)
    assert res.rule_base.n_parameters == 4
    parabola = np.polyval(np.polyfit(x[:, 0], y[:, 0], 2), x[:, 0])
    rmse = float(np.sqrt(np.mean((parabola - y[:, 0]) ** 2)))
    assert res.train_metrics[0].rmse == pytest.approx(rmse, rel=1e-9)


def test_too_few_samples_for_unregularised_ls_is_an_error_with_the_counts():
    x, y = _one_input(3)
    with _raises(IdentificationError, "3 samples for 4 consequent parameters per output (2 fired "
                 "rules x 2): unregularised least squares needs at least 4 samples; give more "
                 "data, fewer fuzzy sets, or a ridge weight lam > 0"):
        fit_consequents(x, y, 2, method="ls", lam=0.0)


@pytest.mark.parametrize(("settings", "weight"), [({"method": "ls", "lam": 0.5}, "0.5"),
                                                  ({"method": "rls", "alpha": 1.0e4}, "0.0001"),
                                                  ({"method": "ls", "alpha": 200.0}, "0.005")])
def test_the_underdetermined_warning_names_the_ridge_weight_in_use(settings, weight):
    """The lam given, else 1/alpha (the RLS prior's weight)."""
    x, y = _one_input(3)
    with pytest.warns(UnderdeterminedWarning) as rec:
        fit_consequents(x, y, 2, **settings)
    assert str(rec[0].message) == (
        "3 samples for 4 consequent parameters per output (2 fired rules x 2); a fit "
        f"determined by the data alone would need at least 4 samples, the ridge weight {weight} "
        "fixes the rest")
