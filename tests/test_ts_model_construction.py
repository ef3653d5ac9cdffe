"""Building T–S models from their parts: the constructors' checks and what they store.

A model built from a rule base and consequents (as ``load`` and ``from_models`` do) checks the
shapes and counts against the rule base and keeps its own frozen float64 copy of the
consequents and tuples of the names, units and metrics, whatever sequences it was given.
"""

from __future__ import annotations

import numpy as np
import pytest

from pusupu.identification import BranchForceModels, IdentificationError, TSFuzzyModel


def _parts():
    """A fitted 2-input, 3-output stack's rule base (R rules, q = 3), its consequents, metrics."""
    rng = np.random.default_rng(8)
    x = rng.uniform([0.0, -1.0], [1.0, 1.0], size=(200, 2))
    y = np.column_stack([np.sin(3 * x[:, 0]), x[:, 1] ** 2, x[:, 0] * x[:, 1]])
    stack = BranchForceModels.fit(x, y, (3, 3))
    return stack.rule_base, np.array(stack.consequents), list(stack.train_metrics)


def test_consequents_of_the_wrong_shape_are_refused_with_both_shapes():
    """(R, q, m) expected from the rule base and the names; the message gives both shapes."""
    rb, theta, _ = _parts()
    r = rb.n_rules
    with pytest.raises(IdentificationError, match=(
            rf"^consequents must have shape \({r}, 3, 3\), got \({r}, 2, 3\)$")):
        BranchForceModels(rb, theta[:, :2], ("a", "b", "c"), ("N", "N", "N"))
    with pytest.raises(IdentificationError, match=(
            rf"^consequents must have shape \({r}, 3\), got \({r}, 3, 3\)$")):
        TSFuzzyModel(rb, theta)


def test_units_and_metrics_must_each_match_the_outputs():
    """Two units for three outputs, or one metrics entry: each refused with both counts."""
    rb, theta, metrics = _parts()
    names = ("a", "b", "c")
    with pytest.raises(IdentificationError,
                       match="^need 3 output units and 0 or 3 metrics, got 2 and 3$"):
        BranchForceModels(rb, theta, names, ("N", "N"), metrics)
    with pytest.raises(IdentificationError,
                       match="^need 3 output units and 0 or 3 metrics, got 3 and 1$"):
        BranchForceModels(rb, theta, names, ("N", "N", "N"), metrics[:1])


def test_a_stack_stores_a_frozen_float_copy_and_tuples():
    """Integer consequents in a list become float64, read-only, not the caller's array.

    The caller's array stays writable and editing it afterwards leaves the model unchanged;
    names, units and metrics given as lists are stored as tuples.
    """
    rb, theta, metrics = _parts()
    ints = np.rint(theta * 100).astype(np.int64)
    stack = BranchForceModels(rb, ints.tolist(), ["a", "b", "c"], ["N", "N", "N"], metrics)
    assert isinstance(stack.consequents, np.ndarray)
    assert stack.consequents.dtype == np.float64
    np.testing.assert_array_equal(stack.consequents, ints)
    assert not stack.consequents.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        stack.consequents[0, 0, 0] = 1.0
    assert stack.output_names == ("a", "b", "c")
    assert stack.output_units == ("N", "N", "N")
    assert stack.train_metrics == tuple(metrics)
    kept = theta.copy()
    own = BranchForceModels(rb, theta, ("a", "b", "c"), ("N", "N", "N"))
    assert theta.flags.writeable
    theta += 1.0
    np.testing.assert_array_equal(own.consequents, kept)


def test_a_single_model_stores_a_frozen_float_copy():
    """TSFuzzyModel: integer consequents become float64, read-only, independent of the input."""
    rb, theta, _ = _parts()
    ints = np.rint(theta[:, :, 0] * 100).astype(np.int64)
    model = TSFuzzyModel(rb, ints.tolist())
    assert model.consequents.dtype == np.float64
    np.testing.assert_array_equal(model.consequents, ints)
    assert not model.consequents.flags.writeable
    floats = theta[:, :, 0].copy()
    kept = floats.copy()
    own = TSFuzzyModel(rb, floats)
    assert floats.flags.writeable
    floats += 1.0
    np.testing.assert_array_equal(own.consequents, kept)
