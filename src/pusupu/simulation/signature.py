r"""What a run's force errors say about their cause: per-window E and an error regression.

Table 1's E (the mean |F_actual - F_theory| over 7 s) is one number per branch; candidate causes
of a given E leave different marks in the error signal :math:`e_i(t)`:

* **Time windows**: E over the first, middle and last third of the run (the paper says the
  errors are largest "at the beginning and the end"; a start-up transient sits in the first
  third only).
* **Regression** of each branch's signed error on :math:`\{1, v_i, a_i, \dot F^*_i\}`, the
  slider's reference velocity [m/s] and acceleration [m/s^2] and the rate of its theoretical
  force [N/s], by least squares over the recorded samples: a constant offset (a sensor bias, a
  static misfit) loads the constant, a viscous friction the velocity, an inertia or mass
  error the acceleration, a lag the force rate (a lag :math:`\tau` leaves
  :math:`e \approx -\tau \dot F^*`). The coefficients are in physical units (N, N s/m,
  N s^2/m, s) and :math:`R^2` says how much of the error the four explain.

The rates are central differences (``numpy.gradient``) of the recorded references, which are
smooth planned signals (no measurement noise).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .result import SimulationResult

#: The regressors' names and the units of their coefficients.
REGRESSORS = ("offset", "velocity", "acceleration", "force_rate")
REGRESSOR_UNITS = {"offset": "N", "velocity": "N s/m", "acceleration": "N s^2/m",
                   "force_rate": "s"}
#: The time windows, as fractions of the run.
WINDOWS = ("first", "middle", "last")


@dataclass(frozen=True)
class ErrorSignature:
    """The per-window errors and the error regression of one run.

    Attributes:
        E_windows: Mean |F_actual - F_theory| per window (first, middle, last third of the
            recorded samples) and branch, shape (3, 6) [N].
        coefficients: Per branch, the least-squares coefficients of the signed error on
            (1, v, a, dF*/dt), shape (6, 4) [N, N s/m, N s^2/m, s].
        r_squared: Per branch, the share of the error's variance about zero the regression
            explains, shape (6,) [-] (1 for a zero error).
        max_position_error: Largest |slider - reference| of branches 1-5 [m].
        peak_internal_force: Largest |n^T F_actual| [N].
    """

    E_windows: np.ndarray
    coefficients: np.ndarray
    r_squared: np.ndarray
    max_position_error: float
    peak_internal_force: float

    def to_dict(self) -> dict:
        """JSON-friendly dict (``pusupu compare --json``'s ``signature``)."""
        return {"E_windows_N": {w: self.E_windows[k].tolist() for k, w in enumerate(WINDOWS)},
                "regression": {r: self.coefficients[:, k].tolist()
                               for k, r in enumerate(REGRESSORS)},
                "regression_units": dict(REGRESSOR_UNITS),
                "r_squared": self.r_squared.tolist(),
                "max_position_error_m": self.max_position_error,
                "peak_internal_force_N": self.peak_internal_force}

    @property
    def largest_window(self) -> np.ndarray:
        """Per branch, the index of the window with the largest E (0 first, 2 last), (6,)."""
        return np.argmax(self.E_windows, axis=0)


def error_signature(result: SimulationResult) -> ErrorSignature:
    """The :class:`ErrorSignature` of a run.

    Raises:
        InputError: Fewer than 6 recorded samples (three windows of two need six), or
            non-finite forces (the message names the signal).
    """
    m = result.t.size
    if m < 6:
        raise InputError(f"error_signature: {m} recorded samples; the three windows and the "
                         f"rates need at least 6")
    fa, ft = np.asarray(result.forces_actual), np.asarray(result.forces_theory)
    for name, x in (("forces_actual", fa), ("forces_theory", ft)):
        bad = np.argwhere(~np.isfinite(x))
        if bad.size:
            k, i = bad[0]
            raise InputError(f"error_signature: {name} is not finite at sample {k}, branch "
                             f"{i + 1}")
    e = fa - ft
    edges = np.linspace(0, m, 4).round().astype(int)
    windows = np.array([np.abs(e[a:b]).mean(axis=0) for a, b in zip(edges[:-1], edges[1:],
                                                                     strict=True)])
    t = np.asarray(result.t)
    v = np.gradient(result.slider_ref, t, axis=0)
    a = np.gradient(v, t, axis=0)
    df = np.gradient(ft, t, axis=0)
    coef = np.zeros((6, 4))
    r2 = np.ones(6)
    for i in range(6):
        X = np.column_stack([np.ones(m), v[:, i], a[:, i], df[:, i]])
        scale = np.abs(X).max(axis=0)
        scale[scale == 0] = 1.0  # a regressor that is zero throughout: coefficient 0
        sol, *_ = np.linalg.lstsq(X / scale, e[:, i], rcond=None)
        coef[i] = sol / scale
        total = float(e[:, i] @ e[:, i])
        if total > 0:
            resid = e[:, i] - X @ coef[i]
            r2[i] = 1.0 - float(resid @ resid) / total
    pos = result.sliders[:, :5] - result.slider_ref[:, :5]
    n_f = np.einsum("mk,mk->m", fa, result.internal_direction)
    return ErrorSignature(E_windows=windows, coefficients=coef, r_squared=r2,
                          max_position_error=float(np.abs(pos).max()),
                          peak_internal_force=float(np.abs(n_f).max()))
