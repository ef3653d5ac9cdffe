"""The baseline a fuzzy model has to beat: one global affine least-squares fit per output."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .exceptions import IdentificationError
from .validation import as_matrix, check_pair, real_array


@dataclass(frozen=True, eq=False)
class AffineModel:
    r"""Global affine least squares :math:`y \approx c + x W`, one column per output.

    The straight-line model of the outputs on the inputs (for the robot: the six forces on the
    pose). A T–S model is a blend of local affine models; this is one affine model for the
    whole box, so the T–S model's gain over it is what the fuzzy partition buys.

    Attributes:
        intercept: Output at x = 0, shape (m,) [output units].
        slopes: Output change per input unit, shape (n, m) [output units per input unit].
        n_samples: Number of training samples.
    """

    intercept: np.ndarray = field(repr=False)
    slopes: np.ndarray = field(repr=False)
    n_samples: int

    @classmethod
    def fit(cls, inputs: object, outputs: object) -> AffineModel:
        """Least-squares fit on training inputs (N, n) and outputs (N, m).

        The inputs are centred and scaled by their standard deviation for the solve (the
        robot's poses mix a 0.6 m offset with +-15 mm and radians), then the coefficients are
        turned back into input units. Collinear inputs get the minimum-norm slopes.

        Raises:
            InputError: On bad shapes, NaN/inf, complex or non-numeric data, or mismatched
                sample counts.
            IdentificationError: With fewer than n + 1 samples.
        """
        x = as_matrix(inputs, "inputs")
        y = as_matrix(outputs, "outputs")
        check_pair(x, y, "inputs", "outputs")
        n = x.shape[1]
        if x.shape[0] < n + 1:
            raise IdentificationError(f"an affine fit of {n} inputs needs at least {n + 1} "
                                      f"samples, got {x.shape[0]}")
        # A constant input gets slope 0 and stays out of the solve: its float mean can miss
        # the value by an ulp, and scaling that centred column by its std (an ulp too) would
        # make a unit-size column of it and a slope of round-off over an ulp.
        varies = (x != x[0]).any(axis=0)
        x_mean, y_mean = x.mean(axis=0), y.mean(axis=0)
        xv = x[:, varies] - x_mean[varies]
        scale = xv.std(axis=0)
        slopes = np.zeros((n, y.shape[1]))
        slopes[varies] = np.linalg.lstsq(xv / scale, y - y_mean, rcond=None)[0] / scale[:, None]
        return cls(intercept=y_mean - x_mean @ slopes, slopes=slopes, n_samples=x.shape[0])

    def predict(self, inputs: object) -> np.ndarray:
        """Outputs (N, m) for inputs (N, n), or (m,) for one input (n,).

        Raises:
            InputError: On a wrong number of inputs, NaN/inf, or complex or non-numeric data.
        """
        a = real_array(inputs, "inputs")
        single = a.ndim == 1
        x = as_matrix(a[None] if single else a, "inputs", self.slopes.shape[0])
        y = self.intercept + x @ self.slopes
        return y[0] if single else y
