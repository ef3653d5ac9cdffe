"""The Smith predictor's state after reset and its check of the primary command.

Also simulate_loop's recorded reference.
"""

import numpy as np
import pytest

from pusupu.controllers import DiscreteStateSpace, PIController, PIGains, SmithPredictor
from pusupu.controllers.base import Controller
from pusupu.controllers.smith_predictor import simulate_loop
from pusupu.errors import PusupuError

DT = 1e-3  # [s]


def _plant():
    return DiscreteStateSpace.from_transfer_function([10.0], [0.05, 1.0], DT)


def test_reset_zeroes_the_model_output():
    """After steps and reset(), model_output is zeros of the model's output count."""
    smith = SmithPredictor(PIController(PIGains(0.05, 1.2), DT), _plant(), 0.01)
    for _ in range(30):
        smith.step(1.0, 0.2)
    assert np.abs(smith.model_output).max() > 0.0
    smith.reset()
    np.testing.assert_array_equal(smith.model_output, np.zeros(1))


class _TwoCommands(Controller):
    """A primary controller that returns two finite commands for a one-input model."""

    dt = DT

    def reset(self):
        pass

    def step(self, reference, measurement, feedforward=None):
        return np.array([1.0, 2.0])


def test_a_primary_command_of_the_wrong_size_is_refused():
    """Two finite commands for a one-input model: refused at that sample, naming the count."""
    smith = SmithPredictor(_TwoCommands(), _plant(), 0.01)
    with pytest.raises(PusupuError) as err:
        smith.step(1.0, 0.0)
    assert str(err.value) == ("primary controller returned array([1., 2.]) at sample 0; the "
                              "Smith model needs 1 finite input(s)")


def test_loop_response_records_the_reference_as_floats():
    """An integer reference list is recorded as float64 samples."""
    res = simulate_loop(PIController(PIGains(0.05, 1.2), DT), _plant(), [0, 1, 1, 1])
    assert res.reference.dtype == np.float64
    np.testing.assert_array_equal(res.reference, [0.0, 1.0, 1.0, 1.0])
