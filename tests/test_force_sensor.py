"""The branch-6 force sensor (pusupu.actuators.force_sensor) against hand values.

The closed-loop behaviour and the step response at 20 Hz are in ``tests/test_realism.py``;
here: a sub-hertz low-pass at its time constant and a bias of exactly one newton.
"""

from __future__ import annotations

import math

import pytest

from pusupu.actuators import ForceSensor, SensorSpec

#: A first-order low-pass reads 1 - 1/e of a unit step after one time constant.
ONE_TAU = 1.0 - math.exp(-1.0)  # 0.632120558...


def test_a_sub_hertz_sensor_filters_and_reaches_63_percent_at_one_time_constant():
    """f_c = 1/(2 pi) Hz (0.16 Hz, tau = 1 s) at dt = 1 ms: 1000 unit steps read 1 - 1/e.

    Any positive bandwidth turns the low-pass on, below 1 Hz too: the discrete pole is
    exp(-dt / tau) = exp(-1e-3), and the reading after k = tau / dt samples is the continuous
    step response at t = tau.
    """
    spec = SensorSpec.from_bandwidth(1.0 / (2.0 * math.pi), 1e-3)
    assert spec.filtered and not spec.ideal
    assert spec.pole == pytest.approx(math.exp(-1e-3), rel=1e-15)
    sensor = ForceSensor(spec, 0.0)
    assert sensor.read(1.0, 0.0) == 0.0  # the settled state, not the new force
    for _ in range(1000):
        sensor.update(1.0)
    assert sensor.read(0.0, 0.0) == pytest.approx(ONE_TAU, rel=1e-12)


@pytest.mark.parametrize("bias", [1.0, -1.0, 0.5])
def test_a_bias_of_one_newton_is_added_like_any_other(bias):
    """No filter, no quantisation: the reading is F + noise + b [N], b = 1 N included."""
    sensor = ForceSensor(SensorSpec.from_bandwidth(0.0, 1e-3, bias=bias), 0.0)
    assert sensor.read(10.0, 0.25) == 10.25 + bias
