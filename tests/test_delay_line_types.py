"""What DelayLine.push returns: a float for a scalar, a new array for an array.

Its docstring's contract (and, for n = 0, the very object pushed: tests/test_smith.py).
"""

import numpy as np

from pusupu.controllers import DelayLine


def test_a_scalar_line_returns_python_floats():
    """Scalars in, floats out (the initial value too), not 0-d arrays."""
    line = DelayLine(2e-3, 1e-3, initial=0.5)
    out = [line.push(x) for x in (1.0, 2.0, 3.0)]
    assert out == [0.5, 0.5, 1.0] and all(type(v) is float for v in out)


def test_an_array_line_returns_new_arrays():
    """Arrays in, copies out: writing into a returned sample does not change the line."""
    line = DelayLine(1e-3, 1e-3)
    line.push(np.array([1.0, 2.0]))
    first = line.push(np.array([3.0, 4.0]))
    first[:] = -1.0
    np.testing.assert_array_equal(line.push(np.array([5.0, 6.0])), [3.0, 4.0])
