"""PI gains and settings as stored: frozen read-only float arrays, their shape and limit checks."""

import numpy as np
import pytest

from pusupu.controllers import PIController, PIGains, PISettings
from pusupu.errors import InputError


def test_stored_gains_and_limits_are_read_only():
    """The frozen dataclasses' arrays cannot be written through either."""
    gains = PIGains(0.5, [1.0, 2.0], 0.1)
    settings = PISettings(output_min=-1.0, output_max=[1.0, 2.0])
    for array in (gains.kp, gains.ki, gains.kd, settings.output_min, settings.output_max):
        assert not array.flags.writeable
        with pytest.raises(ValueError, match="read-only"):
            array[...] = 0.0


def test_limits_are_stored_as_floats():
    """Integer limits become float arrays."""
    settings = PISettings(output_min=-1, output_max=3)
    assert settings.output_min.dtype == settings.output_max.dtype == np.float64


@pytest.mark.parametrize(("lo", "hi"), [(1.0, 0.0), (np.nan, 1.0), (0.0, [1.0, np.nan]),
                                        (None, 1.0)])
def test_limits_must_be_ordered_numbers(lo, hi):
    """Min > max, a NaN or a missing limit: refused with both limits in the message."""
    with pytest.raises(InputError, match=r"^need output_min <= output_max, got "):
        PISettings(output_min=lo, output_max=hi)


def test_equal_limits_fix_the_output():
    """output_min == output_max is allowed: the command is that value whatever the error."""
    pi = PIController(PIGains(0.5, 2.0), 1e-3, PISettings(output_min=2.0, output_max=2.0))
    assert [pi.step(e, 0.0) for e in (5.0, -5.0, 0.0)] == [2.0, 2.0, 2.0]


def test_a_derivative_gain_of_another_shape_is_refused():
    """Kd of 3 entries against kp of 2: refused, the message giving all three shapes."""
    with pytest.raises(InputError) as err:
        PIGains([1.0, 2.0], 1.0, [0.1, 0.2, 0.3])
    assert str(err.value) == "gain shapes (2,), (), (3,) do not broadcast"
