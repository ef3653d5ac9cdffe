"""Complex and non-numeric data are refused by name at every identification entry point.

NumPy's float conversion would drop an imaginary part with only a ComplexWarning (a spectrum
passed by mistake would be fitted as its real part) and fails on text with a bare TypeError or
ValueError that does not say which argument was wrong.
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

from pusupu.errors import InputError
from pusupu.identification import AffineModel, BranchForceModels, TSFuzzyModel
from pusupu.identification.validation import as_matrix, real_array

RNG = np.random.default_rng(51)
POSES = RNG.uniform(size=(120, 5))
FORCES = np.column_stack([np.sin(3.0 * POSES[:, 0]) + j * POSES[:, 1] for j in range(2)])


def _strict(call, what: str, text: str) -> None:
    """``call()`` raises InputError "<what> <text>" and no warning on the way."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputError, match="^" + re.escape(f"{what} {text}")):
            call()


COMPLEX = "must be real numbers, got complex values"
TEXT = "must be an array of real numbers ("


@pytest.fixture(scope="module")
def models():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return BranchForceModels.fit(POSES, FORCES, 2, method="ls")


def test_real_array_converts_numbers_of_any_real_kind_to_float64():
    for value in ([1, 2], [True, False], np.arange(3, dtype=np.int32), ["1.5", "2"]):
        a = real_array(value, "x")
        assert a.dtype == np.float64
    same = np.ones(3)
    assert real_array(same, "x") is same


@pytest.mark.parametrize(("value", "text"), [
    (np.ones(3) + 1j, COMPLEX), ([1.0, 2j], COMPLEX), (["a", "b"], TEXT),
    ([[1.0, 2.0], [3.0]], TEXT), (np.array([1.0, 2j], dtype=object), TEXT)])
def test_real_array_refuses_complex_text_and_ragged_data(value, text):
    _strict(lambda: real_array(value, "poses"), "poses", text)
    _strict(lambda: as_matrix(value, "poses"), "poses", text)


def test_fitting_refuses_complex_poses_forces_and_outputs():
    _strict(lambda: BranchForceModels.fit(POSES + 0j, FORCES, 2), "inputs", COMPLEX)
    _strict(lambda: BranchForceModels.fit(POSES, FORCES + 1j, 2), "forces", COMPLEX)
    _strict(lambda: TSFuzzyModel.fit(POSES, FORCES[:, 0] + 1j, 2), "output", COMPLEX)
    _strict(lambda: TSFuzzyModel.fit(POSES.astype(str).astype(object) + "x", FORCES[:, 0], 2),
            "inputs", TEXT)


def test_prediction_refuses_complex_poses_one_and_many(models):
    _strict(lambda: models.predict(POSES[0] + 1j), "poses", COMPLEX)
    _strict(lambda: models.predict(POSES + 1j), "poses", COMPLEX)
    _strict(lambda: models.models[0].predict(POSES[0] + 1j), "inputs", COMPLEX)
    _strict(lambda: models.models[0].predict(POSES + 1j), "inputs", COMPLEX)
    affine = AffineModel.fit(POSES, FORCES)
    _strict(lambda: affine.predict(POSES[0] + 1j), "inputs", COMPLEX)
