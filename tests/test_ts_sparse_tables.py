"""The control loop's T–S tables of a grid too large for a dense rule lookup.

Beyond ``DENSE_LOOKUP_MAX`` grid nodes the tables hold no lookup (the sorted rules are
searched); the compiled engine still reads ``lookup`` and ``present`` as typed arrays, so the
empty ones keep their documented dtypes. The limit is lowered here so that a 3 x 4 grid is
beyond it.
"""

from __future__ import annotations

import numpy as np
import pytest

from pusupu.identification import TSFuzzyModel, rule_base
from pusupu.identification.rule_tables import RuleTables

EXACT = 1e-12  # [-] round-off of a few float64 operations


def test_a_grid_beyond_the_dense_limit_has_empty_typed_tables_and_evaluates_alike(monkeypatch):
    """12 grid nodes over a limit of 8: empty int64 lookup, empty float present, same outputs."""
    monkeypatch.setattr(rule_base, "DENSE_LOOKUP_MAX", 8)
    rng = np.random.default_rng(9)
    x = rng.uniform([0.0, -1.0], [1.0, 1.0], size=(300, 2))
    model = TSFuzzyModel.fit(x, np.sin(3 * x[:, 0]) + x[:, 1] ** 2, (3, 4))
    assert model.rule_base.n_grid_rules == 12
    tables = RuleTables.from_model(model)
    assert tables.lookup.shape == (0,) and tables.lookup.dtype == np.int64
    assert tables.present.shape == (0,) and tables.present.dtype == np.float64
    for p in rng.uniform([0.0, -1.0], [1.0, 1.0], size=(20, 2)):
        y, clamped, uncovered = tables.evaluate(p)
        assert not clamped and not uncovered
        assert y == pytest.approx(float(model.predict(p)), rel=EXACT, abs=EXACT)
