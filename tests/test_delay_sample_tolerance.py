"""The tolerance of delay_samples' "exact" mode: 1e-9 sample (relative above one sample).

Float noise up to that is a whole number of samples; more is refused.
"""

import pytest

from pusupu.controllers.delay import delay_samples
from pusupu.errors import InputError


def test_a_billionth_of_a_sample_is_float_noise():
    """A ratio tau / dt of exactly 1e-9 (the tolerance itself) is 0 samples, not an error."""
    assert delay_samples(1e-9, 1.0) == 0


def test_one_and_a_half_billionths_over_one_sample_is_refused():
    """A ratio of 1 + 1.5e-9 is beyond 1e-9 x max(1, ratio): not a whole number of samples."""
    with pytest.raises(InputError, match="not a whole number"):
        delay_samples(1e-3 * (1 + 1.5e-9), 1e-3)
    assert delay_samples(1e-3 * (1 + 0.5e-9), 1e-3) == 1
