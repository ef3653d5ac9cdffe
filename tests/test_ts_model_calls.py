"""The public calls of the T–S model classes: what each argument reaches, defaults, messages.

Small hand-built problems (two inputs, a 3 x 3 grid): each expected value is read off the
arguments given (names, units, a size by hand), a second algorithm (the global affine fit) or
a property (the single-pose and batch paths agree), not recomputed by the code under test.
"""

from __future__ import annotations

import json
import re
import time
import warnings
from fractions import Fraction

import numpy as np
import pytest
from conftest import attributed_to_caller

from pusupu.errors import InputError
from pusupu.identification import (
    AffineModel,
    BranchForceModels,
    ConstantInputWarning,
    IdentificationError,
    TSFuzzyModel,
    UncoveredInputWarning,
    UnderdeterminedWarning,
    estimation,
)
from pusupu.identification.storage import FORMAT, VERSION

EXACT = 1e-12  # [-] round-off of a few float64 operations
PRIOR = 1e-6  # [-] relative: RLS with alpha = 1e-12 (ridge weight 1e12) against its prior


def _data(n: int = 300, seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Inputs (n, 2) in [0, 1] x [-1, 1] and three smooth nonlinear outputs (n, 3)."""
    rng = np.random.default_rng(seed)
    x = rng.uniform([0.0, -1.0], [1.0, 1.0], size=(n, 2))
    y = np.column_stack([np.sin(3 * x[:, 0]) + x[:, 1] ** 2, x[:, 0] * x[:, 1],
                         np.cos(2 * x[:, 1]) - x[:, 0]])
    return x, y


# --------------------------------------------------------------------------- fit arguments
def test_a_single_output_fit_without_names_is_output_y_without_unit():
    """The documented defaults of TSFuzzyModel.fit: output name "y", unit "" (none)."""
    x, y = _data()
    model = TSFuzzyModel.fit(x, y[:, 0], (3, 3))
    assert model.output_name == "y"
    assert model.output_unit == ""


def test_a_single_output_of_two_dimensions_is_refused_with_its_shape():
    """The output of a single-output fit must be 1-D; the message gives the shape received."""
    x, y = _data()
    with pytest.raises(InputError, match=r"^output must have shape \(N,\), got \(300, 1\)$"):
        TSFuzzyModel.fit(x, y[:, :1], (3, 3))


def test_a_tiny_alpha_gives_the_global_affine_fit():
    """RLS with Q0 = alpha I shrinks towards its prior by 1/alpha: alpha = 1e-12 is the prior.

    The "affine" prior is the global affine least-squares fit, so the model then predicts what
    AffineModel (a separate solve on the raw inputs) predicts, to 1e-6; the default alpha = 1e4
    fits the curvature of sin(3 x0) + x1^2 instead, far from the affine fit.
    """
    x, y = _data()
    affine = AffineModel.fit(x, y[:, :1]).predict(x)[:, 0]
    shrunk = TSFuzzyModel.fit(x, y[:, 0], (3, 3), alpha=1e-12).predict(x)
    np.testing.assert_allclose(shrunk, affine, rtol=PRIOR, atol=PRIOR)
    local = TSFuzzyModel.fit(x, y[:, 0], (3, 3)).predict(x)
    assert np.abs(local - affine).max() > 0.1


def test_the_recursive_form_is_the_one_used_when_asked(monkeypatch):
    """rls_form="recursive" reaches the estimator: with its memory cap at 0 bytes it refuses.

    Both forms give the same parameters, so the form is seen by what only the recursive one
    does: refuse a covariance above RECURSIVE_MAX_BYTES (set to 0 here); the information form
    (the default) fits.
    """
    monkeypatch.setattr(estimation, "RECURSIVE_MAX_BYTES", 0)
    x, y = _data()
    TSFuzzyModel.fit(x, y[:, 0], (3, 3))
    with pytest.raises(IdentificationError, match="^recursive RLS needs a dense 27 x 27 "):
        TSFuzzyModel.fit(x, y[:, 0], (3, 3), rls_form="recursive")


def test_a_constant_output_is_named_by_its_output_name():
    """The constant-output error names the output as the caller named it, not "y"."""
    x, _ = _data()
    with pytest.raises(IdentificationError, match="^output 'F3' is constant "):
        TSFuzzyModel.fit(x, np.full(300, 2.0), (3, 3), output_name="F3")


def test_outputs_given_as_complex_numbers_are_refused_not_cut_to_their_real_part():
    """A list of complex outputs or forces is refused by name before any fit.

    A plain float conversion of a complex array would only warn (numpy's ComplexWarning) and
    fit the real parts.
    """
    x, y = _data()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputError, match="^output must be real numbers, got complex"):
            TSFuzzyModel.fit(x, [complex(v, 1.0) for v in y[:, 0]], (3, 3))
        with pytest.raises(InputError, match="^forces must be real numbers, got complex"):
            BranchForceModels.fit(x, [[complex(v, 1.0) for v in row] for row in y], (3, 3))


def test_branch_names_and_units_must_match_the_force_columns():
    """Two names (or two units) for three force columns: the message gives all three counts."""
    x, y = _data()
    with pytest.raises(InputError, match="^got 2 output names and 3 units for 3 force columns$"):
        BranchForceModels.fit(x, y, (3, 3), output_names=("a", "b"))
    with pytest.raises(InputError, match="^got 3 output names and 2 units for 3 force columns$"):
        BranchForceModels.fit(x, y, (3, 3), output_units=("N", "N"))


def test_branch_input_names_and_units_reach_the_rule_base():
    """The input names and units given to BranchForceModels.fit are those of its rule base."""
    x, y = _data()
    stack = BranchForceModels.fit(x, y, (3, 3), input_names=("a", "b"),
                                  input_units=("m", "rad"))
    assert stack.input_names == ("a", "b")
    assert stack.rule_base.input_units == ("m", "rad")
    assert stack[2].input_names == ("a", "b")


def test_branch_fit_time_is_within_the_wall_time_of_the_call():
    """fit_time_s is the fit's wall time: positive and at most the time around the call [s]."""
    x, y = _data()
    start = time.perf_counter()
    stack = BranchForceModels.fit(x, y, (3, 3))
    elapsed = time.perf_counter() - start
    assert isinstance(stack.fit_time_s, float)
    assert 0.0 < stack.fit_time_s <= elapsed


# --------------------------------------------------------------------------- predict
def test_one_pose_of_exact_rationals_is_read_as_floats_like_a_batch():
    """Any real array-like is an input: one pose of Fractions gives the batch path's value.

    The batch path converts to float64 (as_matrix); the single-pose path must too, not hand
    an object array to the finiteness check.
    """
    x, y = _data()
    model = TSFuzzyModel.fit(x, y[:, 0], (3, 3))
    stack = BranchForceModels.fit(x, y, (3, 3))
    pose = [Fraction(1, 4), Fraction(-1, 3)]
    batch = np.array([[0.25, -1 / 3]])
    assert model.predict(pose) == pytest.approx(model.predict(batch)[0], rel=EXACT)
    np.testing.assert_allclose(stack.predict(pose), stack.predict(batch)[0], rtol=EXACT)


def test_a_non_finite_single_pose_of_stacked_models_names_the_input():
    """A NaN in one pose is refused naming the input by the name the caller gave it."""
    x, y = _data()
    stack = BranchForceModels.fit(x, y, (3, 3), input_names=("a", "b"))
    with pytest.raises(InputError, match="^input 'b' is nan; inputs must be finite$"):
        stack.predict(np.array([0.5, np.nan]))


# --------------------------------------------------------------------------- files
def test_loading_a_stack_as_one_model_names_the_loader_to_use(tmp_path):
    """TSFuzzyModel.load of a three-output file says how many outputs and which loader."""
    x, y = _data()
    path = BranchForceModels.fit(x, y, (3, 3)).save(tmp_path / "stack")
    with pytest.raises(IdentificationError, match=(
            rf"^{re.escape(str(path))} holds 3 outputs; load it with BranchForceModels\.load$")):
        TSFuzzyModel.load(path)


def test_the_file_metadata_is_one_line_of_sorted_compact_json(tmp_path):
    """The .npz 'meta' entry is one JSON line with sorted keys and the documented fields.

    Expected fields by hand: the format name and version, the names, units and t-norm, the
    metrics (none for a hand-made model) and the fit time.
    """
    x, y = _data()
    fitted = TSFuzzyModel.fit(x, y[:, 0], (3, 3), input_names=("a", "b"), output_name="F1",
                              output_unit="N")
    model = TSFuzzyModel(fitted.rule_base, fitted.consequents, "F1", "N", None)
    path = model.save(tmp_path / "one")
    with np.load(path, allow_pickle=False) as f:
        text = str(f["meta"])
    assert "\n" not in text
    meta = json.loads(text)
    assert meta == {"format": FORMAT, "version": VERSION, "input_names": ["a", "b"],
                    "input_units": ["", ""], "tnorm": "product", "output_names": ["F1"],
                    "output_units": ["N"], "train_metrics": [None], "fit_time_s": None}
    assert text == json.dumps(meta, sort_keys=True)


# --------------------------------------------------------------------------- warnings
def test_fit_warnings_point_at_the_caller():
    """A constant input and too few samples warn at the line calling fit (both classes)."""
    rng = np.random.default_rng(5)
    x = np.column_stack([rng.uniform(size=40), np.full(40, 0.5), rng.uniform(size=40)])
    y = np.column_stack([np.sin(3 * x[:, 0]), x[:, 2] ** 2])
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        TSFuzzyModel.fit(x, y[:, 0], (9, 3, 9), method="ls")
        BranchForceModels.fit(x, y, (9, 3, 9), method="ls")
    kinds = [r.category for r in rec]
    assert kinds == [ConstantInputWarning, UnderdeterminedWarning] * 2
    for r in rec:
        assert attributed_to_caller(r, __file__), (r.category, r.filename)


def test_a_batch_in_an_empty_cell_warns_at_the_caller():
    """A batch sample that fires no stored rule warns at the line calling predict."""
    rng = np.random.default_rng(12)
    x = np.vstack([rng.uniform([0, 0], [0.3, 1], size=(400, 2)), [[1.0, 1.0]]])
    model = TSFuzzyModel.fit(x, np.sin(3 * x[:, 0]) + x[:, 1], (5, 5))
    with pytest.warns(UncoveredInputWarning) as rec:
        model.predict(np.array([[0.8, 0.1], [0.1, 0.5]]))
    assert attributed_to_caller(rec[0], __file__)
