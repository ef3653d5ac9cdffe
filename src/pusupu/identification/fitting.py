"""The fit pipeline shared by the single-output and the per-branch models."""

from __future__ import annotations

import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .estimation import affine_fit, check_alpha, check_method, check_prior, estimate
from .exceptions import IdentificationError, UnderdeterminedWarning
from .membership import check_partitions, check_tnorm
from .metrics import FitMetrics
from .presets import DEFAULT_PARTITIONS
from .rule_base import CONSTANT_INPUT_RTOL, RuleBase, default_input_names
from .validation import as_matrix, check_pair, real_array


@dataclass(frozen=True, eq=False)
class FitResult:
    """What :func:`fit_consequents` produces.

    Attributes:
        rule_base: The rule base built from the training inputs.
        consequents: Parameters of shape (R, n_active + 1, m), one slice per output.
        train_metrics: Training metrics, one per output.
        fit_time_s: Wall time of the whole fit in [s].
    """

    rule_base: RuleBase
    consequents: np.ndarray
    train_metrics: tuple[FitMetrics, ...]
    fit_time_s: float


def resolve_partitions(partitions: int | Sequence[int] | None, n: int) -> int | Sequence[int]:
    """The partitions to use: :data:`DEFAULT_PARTITIONS` for five inputs when None.

    Args:
        partitions: Requested partitions, or None.
        n: Number of inputs.

    Returns:
        ``partitions``, or the default (3 sets per input when n != 5).
    """
    if partitions is not None:
        return partitions
    return DEFAULT_PARTITIONS if n == len(DEFAULT_PARTITIONS) else 3


def fit_consequents(inputs: object, outputs: object,
                    partitions: int | Sequence[int] | None = None, *, method: str = "rls",
                    tnorm: str = "product", alpha: float = 1.0e4, lam: float | None = None,
                    rls_form: str = "information", prior: str = "affine",
                    input_names: Sequence[str] | None = None,
                    input_units: Sequence[str] | None = None,
                    output_names: Sequence[str] = ("y",), stacklevel: int = 2) -> FitResult:
    """Build the rule base of the inputs and estimate the consequents of every output.

    Args:
        inputs: Training inputs of shape (N, n), in input units.
        outputs: Training outputs of shape (N, m).
        partitions: ``K`` for every input or one per input; None for the default.
        method: ``"rls"`` (Eqs. (43)-(44)) or ``"ls"`` (batch ridge least squares).
        tnorm: ``"product"`` or ``"minimum"``.
        alpha: RLS initial covariance scale Q0 = alpha I; ``"ls"`` defaults to lam = 1/alpha.
        lam: Ridge weight of ``"ls"``; 0 for unregularised least squares.
        rls_form: ``"information"`` (closed form, exact, sparse) or ``"recursive"``.
        prior: What the regularisation shrinks towards (the RLS P0): ``"affine"``, the
            global affine least-squares fit of each output (default), or ``"zero"``, the
            paper's P0 = 0.
        input_names: Names of the inputs.
        input_units: Units of the inputs.
        output_names: Names of the m outputs, used in messages.
        stacklevel: Frame the warnings point at (2: the caller).

    Returns:
        The fit result.

    Raises:
        InputError: On bad shapes, NaN/inf, complex or non-numeric data, or mismatched
            sample counts.
        IdentificationError: On invalid settings, a constant output, all inputs constant, or
            fewer samples than parameters with ``method="ls", lam=0``.

    Warns:
        ConstantInputWarning: For each constant input (dropped).
        UnderdeterminedWarning: If there are fewer samples than parameters (regularised).
    """
    start = time.perf_counter()
    x = real_array(inputs, "inputs")
    if x.ndim != 2:
        raise InputError(f"inputs must have shape (N, n), got {x.shape}")
    n = x.shape[1]
    names = tuple(input_names) if input_names is not None else default_input_names(n)
    if len(names) != n:
        raise InputError(f"got {len(names)} input names for {n} inputs")
    x = as_matrix(x, "inputs", n, names)
    y = as_matrix(outputs, "outputs", len(output_names), output_names)
    check_pair(x, y, "inputs", "outputs")
    # Cheap configuration checks first, so a typo fails before any work.
    check_method(method, lam, rls_form)
    check_alpha(alpha)
    check_prior(prior)
    check_tnorm(tnorm)
    check_partitions(resolve_partitions(partitions, n), n, names)
    lower, upper = y.min(axis=0), y.max(axis=0)
    scale = np.maximum(1.0, np.maximum(np.abs(lower), np.abs(upper)))
    for j in np.flatnonzero(upper - lower <= CONSTANT_INPUT_RTOL * scale):
        raise IdentificationError(
            f"output {output_names[int(j)]!r} is constant ({lower[j]:.6g}) over the "
            f"{y.shape[0]} samples; a constant force means a dead channel or wrong data, "
            "there is nothing to identify")

    rule_base = RuleBase.from_data(x, resolve_partitions(partitions, n), tnorm, names,
                                   input_units, stacklevel=stacklevel + 1)
    n_samples, n_params = y.shape[0], rule_base.n_parameters
    unregularised = method == "ls" and lam == 0.0
    if n_samples < n_params:
        what = (f"{n_samples} samples for {n_params} consequent parameters per output "
                f"({rule_base.n_rules} fired rules x {rule_base.n_consequents})")
        if unregularised:
            raise IdentificationError(
                f"{what}: unregularised least squares needs at least {n_params} samples; "
                "give more data, fewer fuzzy sets, or a ridge weight lam > 0")
        weight = 1.0 / alpha if lam is None else lam
        warnings.warn(f"{what}; a fit determined by the data alone would need at least "
                      f"{n_params} samples, the ridge weight {weight:.3g} fixes the rest",
                      UnderdeterminedWarning, stacklevel=stacklevel)

    regression = rule_base.regression_matrix(x)
    p0 = None
    if prior == "affine":
        coef = affine_fit(rule_base.normalise(x), y)
        p0 = rule_base.affine_consequents(coef).reshape(n_params, y.shape[1])
    theta = estimate(regression, y, method, alpha, lam, rls_form, p0)  # (P, m)
    fitted = regression @ theta
    metrics = tuple(FitMetrics.from_residuals(y[:, j], fitted[:, j], rule_base.n_rules,
                                              n_params) for j in range(y.shape[1]))
    consequents = theta.reshape(rule_base.n_rules, rule_base.n_consequents, y.shape[1])
    return FitResult(rule_base, consequents, metrics, time.perf_counter() - start)
