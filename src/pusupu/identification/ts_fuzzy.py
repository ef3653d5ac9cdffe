r"""A fitted first-order T-S fuzzy model of one output (MISO), Eqs. (38)-(41).

.. math:: y = \sum_r g_r(x)\,\bigl(p_{r0} + \textstyle\sum_k p_{rk}\,\xi_{rk}(x)\bigr),
          \qquad g_r = w_r / \textstyle\sum_s w_s

with :math:`w_r` the product (default) or minimum of the Eq. (37) triangles and
:math:`\xi_{rk}` the rule's local normalised coordinates (see :mod:`.rule_base`).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from .exceptions import IdentificationError
from .fitting import fit_consequents
from .metrics import FitMetrics
from .presets import PAPER_ALPHA
from .rule_base import RuleBase
from .storage import load_models, save_models
from .validation import real_array


def check_pose(x: np.ndarray, n: int, names: Sequence[str]) -> None:
    """Check one input vector (the cheap test of the single-sample path).

    Args:
        x: Float array.
        n: Expected length.
        names: Input names, used in messages.

    Raises:
        InputError: If ``x`` is not of shape (n,) or holds NaN or inf.
    """
    if x.shape != (n,):
        raise InputError(f"a single input must have shape ({n},), got {x.shape}")
    if not np.isfinite(x).all():
        bad = int(np.flatnonzero(~np.isfinite(x))[0])
        raise InputError(f"input {names[bad]!r} is {x[bad]}; inputs must be finite")


@dataclass(frozen=True, eq=False)
class TSFuzzyModel:
    """An identified grid T-S model of one output. Immutable; build it with :meth:`fit`.

    Attributes:
        rule_base: Normalisation, partition and stored rules.
        consequents: Parameters ``[p_r0, p_r1, ..., p_rn]`` per stored rule, in output units,
            of shape (R, n_active + 1), read-only; slopes are per local coordinate (see
            :meth:`consequents_in_input_units` for the paper's form).
        output_name: Name of the output, e.g. ``"F3"``.
        output_unit: Unit of the output, e.g. ``"N"``.
        train_metrics: Metrics on the training data, or None.
    """

    rule_base: RuleBase
    consequents: np.ndarray
    output_name: str = "y"
    output_unit: str = ""
    train_metrics: FitMetrics | None = None

    def __post_init__(self) -> None:
        theta = np.array(self.consequents, dtype=float, copy=True)
        expected = (self.rule_base.n_rules, self.rule_base.n_consequents)
        if theta.shape != expected:
            raise IdentificationError(f"consequents must have shape {expected}, got "
                                      f"{theta.shape}")
        theta.flags.writeable = False
        object.__setattr__(self, "consequents", theta)

    @classmethod
    def fit(cls, inputs: object, output: object, partitions: int | Sequence[int] | None = None,
            *, method: str = "rls", tnorm: str = "product", alpha: float = PAPER_ALPHA,
            lam: float | None = None, rls_form: str = "information", prior: str = "affine",
            input_names: Sequence[str] | None = None, input_units: Sequence[str] | None = None,
            output_name: str = "y", output_unit: str = "") -> TSFuzzyModel:
        """Identify a model from input-output data, Eq. (34).

        Args:
            inputs: Training inputs of shape (N, n), in input units (e.g. poses: x, y, z [m],
                alpha, beta [rad]).
            output: Training output of shape (N,), in output units.
            partitions: Fuzzy sets per input, an int or one per input (each >= 2); None:
                :data:`~.presets.DEFAULT_PARTITIONS` for five inputs, else 3.
            method: ``"rls"`` (Eqs. (43)-(44), default) or ``"ls"`` (batch ridge).
            tnorm: ``"product"`` (default, a partition of unity) or ``"minimum"``.
            alpha: RLS initial covariance scale, Q0 = alpha I (paper: 1e4).
            lam: Ridge weight of ``"ls"`` (None: 1/alpha; 0: unregularised).
            rls_form: ``"information"`` (exact closed form) or ``"recursive"``.
            prior: ``"affine"`` (default): regularise towards the global affine fit of the
                output, so unexcited rules fall back to it; ``"zero"``: the paper's P0 = 0.
            input_names: Input names (default: pose names for n = 5, else x0, x1, ...).
            input_units: Input units (default: pose units for n = 5, else none).
            output_name: Name of the output.
            output_unit: Unit of the output.

        Returns:
            The fitted model, with :attr:`train_metrics`.

        Raises:
            InputError: On bad shapes, non-finite, complex or non-numeric data.
            IdentificationError: On invalid settings or ill-posed data (see
                :func:`~.fitting.fit_consequents`).
        """
        y = real_array(output, "output")
        if y.ndim != 1:
            raise InputError(f"output must have shape (N,), got {y.shape}")
        res = fit_consequents(inputs, y[:, None], partitions, method=method, tnorm=tnorm,
                              alpha=alpha, lam=lam, rls_form=rls_form, prior=prior,
                              input_names=input_names,
                              input_units=input_units, output_names=(output_name,),
                              stacklevel=3)
        return cls(res.rule_base, res.consequents[:, :, 0], output_name, output_unit,
                   res.train_metrics[0])

    # ------------------------------------------------------------------ queries
    @property
    def input_names(self) -> tuple[str, ...]:
        """Names of the inputs, in column order."""
        return self.rule_base.input_names

    @property
    def n_rules(self) -> int:
        """Number of stored rules."""
        return self.rule_base.n_rules

    @property
    def n_parameters(self) -> int:
        """Number of consequent parameters."""
        return self.rule_base.n_parameters

    def predict(self, inputs: object) -> np.ndarray | float:
        """Model output, Eq. (40).

        Args:
            inputs: One input of shape (n,), or a batch of shape (N, n), in input units.

        Returns:
            A float for one input, else an array of shape (N,), in output units.

        Raises:
            InputError: On a bad shape, or a non-finite, complex or non-numeric input.

        Warns:
            ExtrapolationWarning: If an input is outside its training range (it is clamped).
            UncoveredInputWarning: If a sample fires no stored rule.
        """
        x = real_array(inputs, "inputs")
        rb = self.rule_base
        if x.ndim == 1:
            check_pose(x, rb.n_inputs, rb.input_names)
            return rb.evaluate_one(x, self.consequents)
        return rb.evaluate(rb.validate(x), self.consequents)

    def coverage(self, inputs: object) -> np.ndarray:
        """Share of each sample's firing strength on trained rules; see RuleBase.coverage.

        Args:
            inputs: Inputs of shape (N, n), in input units.

        Returns:
            Array of shape (N,) in [0, 1].
        """
        return self.rule_base.coverage(inputs)

    def consequents_in_input_units(self) -> np.ndarray:
        r"""Consequents in the paper's form, Eq. (38): :math:`y_r = c_0 + \sum_k c_k x_k`.

        Returns:
            Array of shape (R, n_active + 1): intercept in output units, then the slope on
            each active input in output units per input unit (e.g. [N/m], [N/rad]).
        """
        return to_input_units(self.rule_base, self.consequents)

    # ------------------------------------------------------------------ storage
    def save(self, path: str | os.PathLike) -> Path:
        """Write the model to an ``.npz`` file; :meth:`load` reproduces it exactly.

        Args:
            path: File path (``.npz`` is appended when missing).

        Returns:
            The path written.
        """
        return save_models(path, self.rule_base, self.consequents[:, :, None],
                           (self.output_name,), (self.output_unit,), (self.train_metrics,),
                           None)

    @classmethod
    def load(cls, path: str | os.PathLike) -> TSFuzzyModel:
        """Read a model written by :meth:`save`.

        Args:
            path: File path.

        Returns:
            The model.

        Raises:
            IdentificationError: If the file is not a single-output model file.
        """
        rule_base, theta, meta = load_models(path)
        if theta.shape[2] != 1:
            raise IdentificationError(f"{path} holds {theta.shape[2]} outputs; load it with "
                                      "BranchForceModels.load")
        return cls(rule_base, theta[:, :, 0], meta["output_names"][0],
                   meta["output_units"][0], meta["train_metrics"][0])


def to_input_units(rule_base: RuleBase, theta: np.ndarray) -> np.ndarray:
    """Convert local-coordinate consequents to intercept + slopes on raw inputs.

    With spacing h_k and rule centre c_rk (input units), xi_k = (x_k - c_rk) / h_k, so the
    slopes are p_rk / h_k and the intercept p_r0 - sum_k p_rk c_rk / h_k.

    Args:
        rule_base: The rule base the consequents belong to.
        theta: Consequents of shape (R, n_active + 1[, m]).

    Returns:
        Array of the same shape as ``theta``.
    """
    h = rule_base.grid_spacing()
    centres = rule_base.rule_centres()
    extra = (None,) * (theta.ndim - 2)
    slopes = theta[:, 1:] / h[(slice(None),) + extra]
    intercept = theta[:, 0] - (slopes * centres[(...,) + extra]).sum(axis=1)
    return np.concatenate([intercept[:, None], slopes], axis=1)
