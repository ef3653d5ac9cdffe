"""The six branch driving forces as functions of the platform pose: one MISO model each.

The paper splits the MIMO pose -> forces map into MISO models (Sect. 3.1). All six share the
training poses, hence the rule base and the regression matrix; the six least-squares
problems are solved together (one factorisation, six right-hand sides), which gives the
same parameters as six separate fits, and evaluated together (one firing computation).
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
from .presets import FORCE_UNIT, PAPER_ALPHA
from .rule_base import RuleBase
from .storage import load_models, save_models
from .ts_fuzzy import TSFuzzyModel, check_pose
from .validation import real_array


def default_output_names(m: int) -> tuple[str, ...]:
    """Branch force names F1 ... Fm.

    Args:
        m: Number of outputs.

    Returns:
        Tuple of ``m`` names.
    """
    return tuple(f"F{i + 1}" for i in range(m))


@dataclass(frozen=True, eq=False)
class BranchForceModels:
    """Identified T-S models of the branch forces, sharing one rule base. Immutable.

    Build with :meth:`fit`; index with ``models[i]`` or ``models["F3"]`` to get one branch
    as a :class:`TSFuzzyModel`.

    Attributes:
        rule_base: The shared normalisation, partition and stored rules.
        consequents: Parameters of shape (R, n_active + 1, m), one slice per branch, in
            output units; read-only.
        output_names: Names of the m outputs, e.g. ``("F1", ..., "F6")``.
        output_units: Units of the outputs, e.g. ``("N",) * 6``.
        train_metrics: Training metrics per branch (empty when unknown).
        fit_time_s: Wall time of the fit of all branches in [s], or None.
    """

    rule_base: RuleBase
    consequents: np.ndarray
    output_names: tuple[str, ...]
    output_units: tuple[str, ...]
    train_metrics: tuple[FitMetrics, ...] = ()
    fit_time_s: float | None = None

    def __post_init__(self) -> None:
        theta = np.array(self.consequents, dtype=float, copy=True)
        m = len(self.output_names)
        expected = (self.rule_base.n_rules, self.rule_base.n_consequents, m)
        if theta.shape != expected:
            raise IdentificationError(f"consequents must have shape {expected}, got "
                                      f"{theta.shape}")
        if len(self.output_units) != m or len(self.train_metrics) not in (0, m):
            raise IdentificationError(f"need {m} output units and 0 or {m} metrics, got "
                                      f"{len(self.output_units)} and {len(self.train_metrics)}")
        theta.flags.writeable = False
        object.__setattr__(self, "consequents", theta)
        object.__setattr__(self, "output_names", tuple(self.output_names))
        object.__setattr__(self, "output_units", tuple(self.output_units))
        object.__setattr__(self, "train_metrics", tuple(self.train_metrics))

    @classmethod
    def fit(cls, poses: object, forces: object, partitions: int | Sequence[int] | None = None,
            *, method: str = "rls", tnorm: str = "product", alpha: float = PAPER_ALPHA,
            lam: float | None = None, rls_form: str = "information", prior: str = "affine",
            input_names: Sequence[str] | None = None, input_units: Sequence[str] | None = None,
            output_names: Sequence[str] | None = None,
            output_units: Sequence[str] | None = None) -> BranchForceModels:
        """Identify one model per force column.

        Args:
            poses: Platform poses of shape (N, 5): x, y, z [m], alpha, beta [rad] (any
                (N, n) with matching names works).
            forces: Driving forces of shape (N, m), m = 6 for the robot, in [N].
            partitions: Fuzzy sets per input, an int or one per input (each >= 2); None:
                :data:`~.presets.DEFAULT_PARTITIONS`. The paper's "c = 5" is
                :data:`~.presets.PAPER_PARTITIONS`.
            method: ``"rls"`` (Eqs. (43)-(44), default) or ``"ls"`` (batch ridge).
            tnorm: ``"product"`` (default) or ``"minimum"``.
            alpha: RLS initial covariance scale, Q0 = alpha I (paper: 1e4).
            lam: Ridge weight of ``"ls"`` (None: 1/alpha; 0: unregularised).
            rls_form: ``"information"`` (exact closed form) or ``"recursive"``.
            prior: ``"affine"`` (default): regularise towards the global affine fit of the
                output, so unexcited rules fall back to it; ``"zero"``: the paper's P0 = 0.
            input_names: Input names (default ``("x", "y", "z", "alpha", "beta")``).
            input_units: Input units (default ``("m", "m", "m", "rad", "rad")``).
            output_names: Output names (default ``("F1", ..., "Fm")``).
            output_units: Output units (default ``"N"`` for each).

        Returns:
            The fitted models, with per-branch :attr:`train_metrics` and :attr:`fit_time_s`.

        Raises:
            InputError: On bad shapes, non-finite, complex or non-numeric data.
            IdentificationError: On invalid settings or ill-posed data.
        """
        f = real_array(forces, "forces")
        if f.ndim != 2:
            raise InputError(f"forces must have shape (N, m), got {f.shape}")
        m = f.shape[1]
        names = tuple(output_names) if output_names is not None else default_output_names(m)
        units = tuple(output_units) if output_units is not None else (FORCE_UNIT,) * m
        if len(names) != m or len(units) != m:
            raise InputError(f"got {len(names)} output names and {len(units)} units for "
                             f"{m} force columns")
        res = fit_consequents(poses, f, partitions, method=method, tnorm=tnorm, alpha=alpha,
                              lam=lam, rls_form=rls_form, prior=prior, input_names=input_names,
                              input_units=input_units, output_names=names, stacklevel=3)
        return cls(res.rule_base, res.consequents, names, units, res.train_metrics,
                   res.fit_time_s)

    # ------------------------------------------------------------------ queries
    def __len__(self) -> int:
        """Number of branch models."""
        return len(self.output_names)

    def __getitem__(self, key: int | str) -> TSFuzzyModel:
        """One branch as a single-output model, by index or by output name."""
        if isinstance(key, str):
            if key not in self.output_names:
                raise KeyError(f"no branch named {key!r}; the branches are "
                               f"{', '.join(self.output_names)}")
            i = self.output_names.index(key)
        else:
            i = range(len(self))[key]  # IndexError with the usual message when out of range
        metrics = self.train_metrics[i] if self.train_metrics else None
        return TSFuzzyModel(self.rule_base, self.consequents[:, :, i], self.output_names[i],
                            self.output_units[i], metrics)

    @property
    def models(self) -> tuple[TSFuzzyModel, ...]:
        """The branch models as single-output models, in column order."""
        return tuple(self[i] for i in range(len(self)))

    @property
    def input_names(self) -> tuple[str, ...]:
        """Names of the inputs, in column order."""
        return self.rule_base.input_names

    def predict(self, poses: object) -> np.ndarray:
        """Branch forces at given poses.

        Args:
            poses: One pose of shape (n,) or a batch of shape (N, n), in input units.

        Returns:
            Forces of shape (m,) for one pose, else (N, m), in output units.

        Raises:
            InputError: On a bad shape, or a non-finite, complex or non-numeric input.

        Warns:
            ExtrapolationWarning: If a pose is outside the training range (it is clamped).
            UncoveredInputWarning: If a pose fires no stored rule.
        """
        x = real_array(poses, "poses")
        rb = self.rule_base
        if x.ndim == 1:
            check_pose(x, rb.n_inputs, rb.input_names)
            return np.asarray(rb.evaluate_one(x, self.consequents))
        return rb.evaluate(rb.validate(x), self.consequents)

    def summary(self) -> str:
        """A short text table of the per-branch training metrics.

        Returns:
            One header line and one line per branch.
        """
        rb = self.rule_base
        lines = [f"{len(self)} branches, {rb.n_rules} of {rb.n_grid_rules} grid rules stored, "
                 f"{rb.n_parameters} parameters per branch, t-norm {rb.tnorm}",
                 f"{'branch':>8} {'RMSE':>12} {'max |err|':>12} {'NRMSE':>9} {'R^2':>9}"]
        for name, unit, m in zip(self.output_names, self.output_units, self.train_metrics,
                                 strict=False):
            lines.append(f"{name:>8} {m.rmse:>10.4g} {unit:<1} {m.max_abs_error:>10.4g} "
                         f"{unit:<1} {m.nrmse:>9.3g} {m.r2:>9.6f}")
        return "\n".join(lines)

    # ------------------------------------------------------------------ storage
    def save(self, path: str | os.PathLike) -> Path:
        """Write all branch models to one ``.npz`` file; :meth:`load` reproduces them exactly.

        Args:
            path: File path (``.npz`` is appended when missing).

        Returns:
            The path written.
        """
        metrics = self.train_metrics or (None,) * len(self)
        return save_models(path, self.rule_base, self.consequents, self.output_names,
                           self.output_units, metrics, self.fit_time_s)

    @classmethod
    def load(cls, path: str | os.PathLike) -> BranchForceModels:
        """Read models written by :meth:`save` (or by :meth:`TSFuzzyModel.save`).

        Args:
            path: File path.

        Returns:
            The models.
        """
        rule_base, theta, meta = load_models(path)
        metrics = meta["train_metrics"]
        return cls(rule_base, theta, tuple(meta["output_names"]), tuple(meta["output_units"]),
                   () if any(m is None for m in metrics) else tuple(metrics),
                   meta["fit_time_s"])

    @classmethod
    def from_models(cls, models: Sequence[TSFuzzyModel]) -> BranchForceModels:
        """Stack single-output models that share one rule base.

        Args:
            models: Models fitted on the same inputs with the same settings.

        Returns:
            The stacked models.

        Raises:
            IdentificationError: If the rule bases differ.
        """
        if not models:
            raise IdentificationError("from_models needs at least one model")
        rb = models[0].rule_base
        for mdl in models[1:]:
            if not _same_rule_base(rb, mdl.rule_base):
                raise IdentificationError(f"model {mdl.output_name!r} has a different rule "
                                          "base; fit all branches on the same inputs")
        metrics = tuple(m.train_metrics for m in models)
        return cls(rb, np.stack([m.consequents for m in models], axis=2),
                   tuple(m.output_name for m in models), tuple(m.output_unit for m in models),
                   () if any(m is None for m in metrics) else metrics)  # type: ignore[arg-type]


def _same_rule_base(a: RuleBase, b: RuleBase) -> bool:
    if a is b:
        return True
    arrays_a, arrays_b = a.to_arrays(), b.to_arrays()
    return a.to_metadata() == b.to_metadata() and all(
        np.array_equal(arrays_a[k], arrays_b[k]) for k in arrays_a)
