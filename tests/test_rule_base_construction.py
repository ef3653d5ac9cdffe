"""A T–S rule base built by hand: its checks, what it stores, and its evaluation by hand.

Two inputs on [0, 2] x [0, 1] with K = (3, 2) sets (grid spacing 1 and 1), the six grid nodes
numbered i * 2 + j (C order). With constant local models c_ij = 10 i + j the product-t-norm
output is the membership-weighted mean of c_ij, i.e. 10 E[i] + E[j], which at a point inside
a cell is 10 (i0 + t0) + (j0 + t1): the point's own grid coordinates (Eq. (37) triangles are
a partition of unity and linear between nodes).
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from pusupu.identification import IdentificationError, RuleBase, TSFuzzyModel

EXACT = 1e-12  # [-] round-off of a few float64 operations


def _rule_base(rules=range(6), tnorm="product", **kw) -> RuleBase:
    args = dict(input_names=["x", "y"], input_units=["m", "rad"], lower=[0, 0], upper=[2, 1],
                active=[1, 1], partitions=[3, 2], tnorm=tnorm, rules=list(rules))
    args.update(kw)
    return RuleBase(**args)


def _constant_model(rb: RuleBase, weights=(10.0, 1.0)) -> TSFuzzyModel:
    """Constant local models (no slopes) on the stored rules: c = weights . grid indices."""
    theta = np.zeros((rb.n_rules, rb.n_consequents))
    theta[:, 0] = rb.rule_grid_indices() @ np.asarray(weights)
    return TSFuzzyModel(rb, theta)


def test_a_hand_built_rule_base_stores_typed_read_only_fields():
    """Lists in, tuples of str and read-only float64 / bool / int64 arrays out."""
    rb = _rule_base()
    assert rb.input_names == ("x", "y") and rb.input_units == ("m", "rad")
    assert rb.partitions == (3, 2)
    for name, dtype in (("lower", np.float64), ("upper", np.float64), ("active", np.bool_),
                        ("rules", np.int64)):
        array = getattr(rb, name)
        assert array.dtype == dtype, name
        assert not array.flags.writeable, name
    assert rb.n_grid_rules == 6 and rb.n_rules == 6 and rb.n_active == 2
    assert rb.n_consequents == 3 and rb.n_parameters == 18
    np.testing.assert_allclose(rb.grid_spacing(), [1.0, 1.0], rtol=EXACT)
    np.testing.assert_array_equal(rb.rule_grid_indices(),
                                  [[0, 0], [0, 1], [1, 0], [1, 1], [2, 0], [2, 1]])


@pytest.mark.parametrize("tnorm", ["product", "minimum"])
def test_the_output_of_constant_local_models_is_the_grid_coordinate_mean(tnorm):
    """Product t-norm: y = 10 (i0 + t0) + (j0 + t1), by hand at three points.

    With the minimum t-norm the weights are min(...) of the triangles, normalised: at
    (0.5, 0.25) the four corner weights are min(0.5, 0.75), min(0.5, 0.25), ... =
    0.5, 0.25, 0.5, 0.25 for nodes (0,0), (0,1), (1,0), (1,1): y = (0 + 0.25 + 5 + 2.75) / 1.5.
    """
    model = _constant_model(_rule_base(tnorm=tnorm))
    points = np.array([[0.5, 0.25], [1.75, 0.5], [2.0, 1.0]])
    if tnorm == "product":
        expected = [10 * 0.5 + 0.25, 10 * 1.75 + 0.5, 21.0]
    else:
        expected = [(0.0 * 0.5 + 1.0 * 0.25 + 10.0 * 0.5 + 11.0 * 0.25) / 1.5,
                    (10.0 * 0.25 + 11.0 * 0.25 + 20.0 * 0.5 + 21.0 * 0.5) / 1.5, 21.0]
    np.testing.assert_allclose(model.predict(points), expected, rtol=EXACT)
    for p, e in zip(points, expected, strict=True):
        assert model.predict(p) == pytest.approx(e, rel=EXACT)


def test_a_rule_base_with_a_dropped_input_evaluates_on_the_active_one():
    """Input x inactive: the grid is y's K = 2 nodes; the output is j0 + t1 whatever x is."""
    rb = _rule_base(rules=range(2), active=[False, True])
    assert rb.n_grid_rules == 2 and rb.n_active == 1 and rb.n_consequents == 2
    model = _constant_model(rb, weights=(1.0,))
    np.testing.assert_allclose(model.predict(np.array([[0.3, 0.25], [7.0, 0.75]])),
                               [0.25, 0.75], rtol=EXACT)


@pytest.mark.parametrize(("kw", "message"), [
    ({"input_units": ["m"]}, "rule base field input_units has 1 entries, expected 2"),
    ({"lower": [0, 0, 0]}, "rule base field lower has 3 entries, expected 2"),
    ({"upper": [2]}, "rule base field upper has 1 entries, expected 2"),
    ({"active": [1, 1, 1]}, "rule base field active has 3 entries, expected 2"),
    ({"active": [0, 0]}, "rule base has no active input"),
    ({"rules": [0, 2, 1]}, "rule base 'rules' must be sorted, unique grid indices in [0, 6)"),
    ({"rules": [0, 1, 1]}, "rule base 'rules' must be sorted, unique grid indices in [0, 6)"),
    ({"rules": [-1, 0]}, "rule base 'rules' must be sorted, unique grid indices in [0, 6)"),
    ({"rules": [0, 6]}, "rule base 'rules' must be sorted, unique grid indices in [0, 6)"),
    ({"rules": []}, "rule base 'rules' must be sorted, unique grid indices in [0, 6)"),
    ({"rules": [[0, 1]]}, "rule base 'rules' must be sorted, unique grid indices in [0, 6)"),
    ({"partitions": [3, 1]}, "partitions for input 'y' is 1; a grid needs at least K = 2"),
    ({"tnorm": "max"}, "unknown t-norm 'max'; expected one of "),
])
def test_inconsistent_fields_are_refused_by_name(kw, message):
    """Each field's count, the active set, the rule indices, K and the t-norm are checked."""
    with pytest.raises(IdentificationError, match="^" + re.escape(message)):
        _rule_base(**kw)


def test_the_last_grid_node_alone_is_a_valid_rule_set():
    """The last grid node alone (rules = [5] of 6 nodes) is accepted: the top index is G - 1."""
    rb = _rule_base(rules=[5])
    assert rb.n_rules == 1
    assert rb.rule_grid_indices().tolist() == [[2, 1]]
