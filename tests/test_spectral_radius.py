"""spectral_radius(): the largest eigenvalue modulus of A, 0 for a static model (no states)."""

import numpy as np
import pytest

from pusupu.controllers import DiscreteStateSpace
from pusupu.controllers.smith_predictor import spectral_radius

DT = 1e-3  # [s]


def test_a_static_model_has_radius_zero():
    """A pure gain (no states) has no poles: radius 0, i.e. stable."""
    gain = DiscreteStateSpace(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)),
                              np.array([[2.0]]), DT)
    assert spectral_radius(gain) == 0.0


@pytest.mark.parametrize(("a", "radius"), [
    ([[0.5]], 0.5),
    ([[-1.25]], 1.25),
    ([[0.0, -0.81], [1.0, 0.0]], 0.9),  # poles +-0.9j
])
def test_radius_is_the_largest_pole_modulus(a, radius):
    """One state or a complex pair: |largest pole|."""
    n = len(a)
    model = DiscreteStateSpace(np.array(a), np.ones((n, 1)), np.ones((1, n)), np.zeros((1, 1)),
                               DT)
    assert spectral_radius(model) == pytest.approx(radius, rel=1e-14)
