"""Training metrics of one identified output (one branch force)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class FitMetrics:
    """How well a model reproduces its training data.

    Attributes:
        rmse: Root-mean-square error, in output units (e.g. [N]).
        max_abs_error: Largest absolute error, in output units.
        nrmse: RMSE divided by the standard deviation of the output [-].
        r2: Coefficient of determination, 1 - SSE / SST [-].
        n_samples: Number of training samples.
        n_rules: Number of stored (fired) rules.
        n_parameters: Number of consequent parameters of this output.
    """

    rmse: float
    max_abs_error: float
    nrmse: float
    r2: float
    n_samples: int
    n_rules: int
    n_parameters: int

    @classmethod
    def from_residuals(cls, y: np.ndarray, y_hat: np.ndarray, n_rules: int,
                       n_parameters: int) -> FitMetrics:
        """Metrics of a fit from its targets and predictions.

        Args:
            y: Training outputs of shape (N,), not constant.
            y_hat: Model outputs at the training inputs, of shape (N,).
            n_rules: Number of stored rules.
            n_parameters: Number of consequent parameters.

        Returns:
            The metrics.
        """
        err = y_hat - y
        rmse = float(np.sqrt(np.mean(err**2)))
        std = float(np.std(y))
        return cls(rmse=rmse, max_abs_error=float(np.max(np.abs(err))), nrmse=rmse / std,
                   r2=1.0 - rmse**2 / std**2, n_samples=int(y.shape[0]), n_rules=int(n_rules),
                   n_parameters=int(n_parameters))

    def to_dict(self) -> dict:
        """The metrics as a JSON-serialisable dict.

        Returns:
            Mapping of field names to values.
        """
        return asdict(self)
