"""The PI's stored gains, its state after reset, its sample count and its return type.

Gains are float copies (the caller's array stays the caller's); reset() clears the trapezoid's
and the derivative's memory too; the sample count in an error is the count of steps since
reset; a scalar PI returns Python floats.
"""

import numpy as np
import pytest

from pusupu.controllers import PIController, PIGains, PISettings
from pusupu.errors import InputError

DT = 1e-3  # [s]


def test_gains_are_float_copies_of_the_callers_values():
    """Integer gains are stored as floats; a caller's array is copied, and stays writable."""
    gains = PIGains(1, 2)
    assert gains.kp.dtype == gains.ki.dtype == np.float64
    mine = np.array([0.5, 0.25])
    gains = PIGains(mine, 1.0)
    assert mine.flags.writeable
    mine[0] = 9.0
    np.testing.assert_array_equal(gains.kp, [0.5, 0.25])


ERRORS = (1.0, 0.5, -0.25, 0.0, 2.0)


@pytest.mark.parametrize("integration", ["backward_euler", "trapezoidal"])
@pytest.mark.parametrize("kd", [0.0, 0.01])
def test_reset_forgets_the_previous_error_and_the_derivative(integration, kd):
    """After reset() the PI repeats a new PI's commands (trapezoid and D filter included)."""
    def make():
        return PIController(PIGains(0.5, 2.0, kd), DT, PISettings(integration=integration))

    new = make()
    fresh = [new.step(e, 0.0) for e in ERRORS]
    used = make()
    for e in (3.0, -1.0, 4.0):
        used.step(e, 0.0)
    used.reset()
    assert [used.step(e, 0.0) for e in ERRORS] == fresh


def test_the_sample_count_in_an_error_counts_steps_since_reset():
    """Three steps, then a NaN: "at sample 3"; after reset, a NaN first: "at sample 0"."""
    pi = PIController(PIGains(0.5, 2.0), DT)
    for _ in range(3):
        pi.step(1.0, 0.0)
    with pytest.raises(InputError, match="at sample 3: "):
        pi.step(np.nan, 0.0)
    pi.reset()
    with pytest.raises(InputError, match="at sample 0: "):
        pi.step(1.0, np.inf)


def test_a_scalar_pi_returns_python_floats():
    """Scalar gains and signals: each command is a float, not a 0-d array."""
    pi = PIController(PIGains(0.5, 2.0), DT)
    assert all(type(pi.step(e, 0.0)) is float for e in ERRORS)
