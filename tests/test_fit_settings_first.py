"""fit_consequents refuses a bad setting before it looks at the data.

A typo in the settings fails at once, whatever is wrong with the data; here the data are also
bad (a constant output, which the pipeline would refuse next), so the error shows which check
ran first. The estimator checks its settings again later with the same text, so only the order
tells the pipeline's own check from the estimator's.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from pusupu.identification import IdentificationError
from pusupu.identification.fitting import fit_consequents


@pytest.mark.parametrize(("settings", "text"), [
    ({"method": "rls", "lam": 1e-3},
     "lam applies to method='ls'; RLS is regularised by alpha (lam = 1/alpha)"),
    ({"method": "ls", "lam": -1.0}, "lam must be a finite number >= 0, got -1.0"),
])
def test_a_bad_ridge_setting_is_refused_before_a_constant_output(settings, text):
    x = np.random.default_rng(41).uniform(size=(60, 2))
    with pytest.raises(IdentificationError, match="^" + re.escape(text) + "$"):
        fit_consequents(x, np.full((60, 1), 2.0), 3, **settings)
