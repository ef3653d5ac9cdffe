"""A model must be sampled at the controller's period, to a relative 1e-12 (float noise)."""

import pytest

from pusupu.controllers import DiscreteStateSpace, PIController, PIGains, SmithPredictor
from pusupu.errors import InputError

DT = 1e-3  # [s]


def _model(dt):
    return DiscreteStateSpace.from_transfer_function([1.0], [0.05, 1.0], dt)


@pytest.mark.parametrize("relative", [1e-13, -1e-13, 0.0])
def test_float_noise_in_the_models_period_is_accepted(relative):
    """A period within 1e-12 of the controller's (e.g. computed as 0.2 / 200) is the same."""
    SmithPredictor(PIController(PIGains(0.05, 1.2), DT), _model(DT * (1 + relative)), 0.01)


@pytest.mark.parametrize("relative", [1e-10, -1e-10, 1e-6])
def test_a_model_at_another_period_is_refused(relative):
    """A period 1e-10 off (beyond float noise, below math.isclose's default 1e-9) is refused."""
    with pytest.raises(InputError, match="resample the model at the control period"):
        SmithPredictor(PIController(PIGains(0.05, 1.2), DT), _model(DT * (1 + relative)), 0.01)
