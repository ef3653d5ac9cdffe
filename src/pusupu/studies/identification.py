"""The identification study (paper Sect. 3, Fig. 9): fit, baselines, three sets, partition choice.

The T–S models are fitted on the training set and scored, beside two baselines, on the three
sets of :func:`~pusupu.force_data.identification_sets`:

* ``"ts"``: the T–S models (grid partition, RLS, the project's default settings);
* ``"affine"``: one global affine least-squares fit of each force on the pose, same training
  data (:class:`~pusupu.identification.AffineModel`);
* ``"static"``: the Kane force at rest F(q, 0, 0), no fit at all. A pose-only model cannot see
  the rates and accelerations, so this baseline's error, exactly the rate- and
  acceleration-dependent part of the force, is the physics floor of pose-only inputs.

The held-out numbers that are reported are the test set's; the partition and the prior are
chosen on the validation set (:func:`partition_search`), which never sees the test set.
"""

from __future__ import annotations

import dataclasses
import itertools
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..description.robot import Robot
from ..force_data import (
    ROLES,
    DataSet,
    DesignConditioning,
    IdentificationSets,
    TrainingData,
    design_conditioning,
    identification_sets,
    static_forces,
)
from ..force_models import fit_default_models
from ..identification import AffineModel, BranchForceModels
from ..identification.exceptions import IdentificationWarning

#: The models of the study, in table order.
MODEL_NAMES = ("ts", "affine", "static")
#: Their labels in tables.
MODEL_LABELS = {"ts": "T–S", "affine": "affine LS", "static": "Kane static"}
#: The priors the partition search tries.
SEARCH_PRIORS = ("affine", "zero")


@dataclass(frozen=True)
class ModelErrors:
    """Per-branch errors of one model on one data set.

    Attributes:
        rmse: RMS error per branch (6,) [N].
        max_error: Largest absolute error per branch (6,) [N].
    """

    rmse: np.ndarray
    max_error: np.ndarray

    @classmethod
    def of(cls, predicted: np.ndarray, actual: np.ndarray) -> ModelErrors:
        """Errors of predictions (N, 6) against the Kane forces (N, 6) [N]."""
        e = np.abs(np.asarray(predicted) - np.asarray(actual))
        return cls(rmse=np.sqrt(np.mean(e * e, axis=0)), max_error=e.max(axis=0))

    @property
    def mean_rmse(self) -> float:
        """Mean of the six branch RMS errors [N] (the headline number)."""
        return float(self.rmse.mean())


@dataclass(frozen=True, eq=False)
class IdentificationStudy:
    """T–S models of the six branch forces and their baselines on three data sets.

    Attributes:
        models: The fitted T–S models (one rule base, six consequent sets); the same object
            the fuzzy-PI controller's default feedback uses (branch 6) for default settings.
        affine: The affine least-squares baseline fitted on the same training set.
        sets: The training, validation and test sets.
        reference: The reference trajectory's samples (part of the training set; the path the
            controllers run and Fig. 9 shows).
        method: ``"rls"`` or ``"ls"``.
        prior: ``"affine"`` or ``"zero"``.
        fit_s: Wall time of the T–S fit of the six branches [s].
        errors: ``errors[model][role]`` for model in :data:`MODEL_NAMES` and role in
            ``("train", "validation", "test")``.
        reference_errors: ``reference_errors[model]`` on the reference trajectory alone.
        conditioning: Rank and condition number of the training poses.
    """

    models: BranchForceModels
    affine: AffineModel
    sets: IdentificationSets
    reference: TrainingData
    method: str
    prior: str
    fit_s: float
    errors: dict[str, dict[str, ModelErrors]] = field(repr=False)
    reference_errors: dict[str, ModelErrors] = field(repr=False)
    conditioning: DesignConditioning = field(repr=False)

    @property
    def train_rmse(self) -> np.ndarray:
        """The T–S models' RMS error per branch on the training set (6,) [N]."""
        return self.errors["ts"]["train"].rmse

    @property
    def test_rmse(self) -> np.ndarray:
        """The T–S models' RMS error per branch on the test set (6,) [N]."""
        return self.errors["ts"]["test"].rmse

    @property
    def gain_over_affine(self) -> float:
        """Relative test improvement of T–S over the affine fit, 1 - mean RMSE ratio [-]."""
        return 1.0 - self.errors["ts"]["test"].mean_rmse / self.errors["affine"]["test"].mean_rmse

    def to_dict(self) -> dict:
        """JSON-friendly dict (``pusupu identify --json`` and the report's results.json)."""
        rb = self.models.rule_base
        return {
            "partitions": list(rb.partitions), "method": self.method, "prior": self.prior,
            "rules": int(rb.n_rules), "parameters": int(self.models.consequents[:, :, 0].size),
            "fit_s": self.fit_s, "data": self.sets.to_dict(),
            "rmse_N": {m: {r: e.rmse.tolist() for r, e in by.items()}
                       for m, by in self.errors.items()},
            "max_error_N": {m: {r: e.max_error.tolist() for r, e in by.items()}
                            for m, by in self.errors.items()},
            "mean_rmse_N": {m: {r: e.mean_rmse for r, e in by.items()}
                            for m, by in self.errors.items()},
            "reference_path_rmse_N": {m: e.rmse.tolist()
                                      for m, e in self.reference_errors.items()},
            "test_gain_over_affine": self.gain_over_affine,
        }

    def table(self) -> str:
        """Markdown table: RMS error per branch of each model on each set, and the means."""
        cols = [(m, r) for m in MODEL_NAMES for r in ROLES]
        head = ("| branch | " + " | ".join(f"{MODEL_LABELS[m]} {r}" for m, r in cols)
                + " | T–S on reference path |")
        sep = "|---" * (len(cols) + 2) + "|"
        rows = []
        for i in range(self.train_rmse.size):
            vals = [self.errors[m][r].rmse[i] for m, r in cols]
            rows.append(f"| F{i + 1} | " + " | ".join(f"{v:.3f}" for v in vals)
                        + f" | {self.reference_errors['ts'].rmse[i]:.3f} |")
        means = [self.errors[m][r].mean_rmse for m, r in cols]
        rows.append("| mean | " + " | ".join(f"{v:.3f}" for v in means)
                    + f" | {self.reference_errors['ts'].mean_rmse:.3f} |")
        return "\n".join([head, sep, *rows])


def _errors(models: BranchForceModels, affine: AffineModel, robot: Robot,
            data: DataSet | TrainingData) -> dict[str, ModelErrors]:
    poses, forces = data.poses, data.forces
    return {"ts": ModelErrors.of(models.predict(poses), forces),
            "affine": ModelErrors.of(affine.predict(poses), forces),
            "static": ModelErrors.of(static_forces(robot, poses), forces)}


def identification_study(robot: Robot, partitions: Sequence[int] | None = None,
                         method: str = "rls", prior: str = "affine",
                         sets: IdentificationSets | None = None) -> IdentificationStudy:
    """Fit the T–S and affine models on the training set, score them and the static floor.

    Args:
        robot: The robot.
        partitions: Fuzzy sets per input (``None``: the project's default).
        method: ``"rls"`` (Eqs. (43)-(44)) or ``"ls"``.
        prior: ``"affine"`` (default) or ``"zero"``.
        sets: The data (``None``: :func:`~pusupu.force_data.identification_sets` of the
            robot); e.g. with a user's trajectories added
            (:func:`~pusupu.force_data.with_trajectories`).

    Returns:
        The study.
    """
    own = sets is None
    sets = identification_sets(robot) if sets is None else sets
    models = fit_default_models(robot, None if partitions is None else tuple(partitions),
                                method, prior, train=None if own else sets.train)
    affine = AffineModel.fit(sets.train.poses, sets.train.forces)
    by_role = {r: _errors(models, affine, robot, sets.role(r)) for r in ROLES}
    reference = sets.train.part("reference")
    return IdentificationStudy(
        models=models, affine=affine, sets=sets, reference=reference, method=method,
        prior=prior, fit_s=float(models.fit_time_s or 0.0),
        errors={m: {r: by_role[r][m] for r in ROLES} for m in MODEL_NAMES},
        reference_errors=_errors(models, affine, robot, reference),
        conditioning=design_conditioning(sets.train.poses))


@dataclass(frozen=True)
class PartitionScore:
    """Validation score of one partition and prior.

    Attributes:
        partitions: Fuzzy sets per input.
        prior: ``"affine"`` or ``"zero"``.
        rules: Rules stored (those that fire on the training data).
        parameters: Consequent parameters per branch.
        train_rmse: Mean over the six branches of the RMS error on the training set [N].
        validation_rmse: Same on the validation set [N] (the score).
        fit_s: Wall time of the fit of the six branches [s].
    """

    partitions: tuple[int, ...]
    prior: str
    rules: int
    parameters: int
    train_rmse: float
    validation_rmse: float
    fit_s: float


def partition_candidates() -> list[tuple[int, ...]]:
    """Every K_i in {2, 3} per input, plus uniform K = 4 and the paper's K = 5."""
    return [tuple(p) for p in itertools.product((2, 3), repeat=5)] + [(4,) * 5, (5,) * 5]


@dataclass(frozen=True)
class PartitionSearch:
    """Partitions and priors scored on the validation set, best first, with the baselines.

    Attributes:
        scores: One score per candidate partition and prior.
        affine_validation_rmse: The affine fit's mean branch RMSE on the validation set [N].
        static_validation_rmse: The Kane static force's, same set [N].
    """

    scores: tuple[PartitionScore, ...]
    affine_validation_rmse: float
    static_validation_rmse: float

    @property
    def best(self) -> PartitionScore:
        """The lowest validation score."""
        return self.scores[0]

    def to_dict(self) -> dict:
        """JSON-friendly dict (``pusupu identify --search --json``)."""
        return {"search": [dataclasses.asdict(sc) for sc in self.scores],
                "affine_validation_rmse_N": self.affine_validation_rmse,
                "static_validation_rmse_N": self.static_validation_rmse}

    def table(self) -> str:
        """Markdown table, best validation score first, then the two baselines."""
        lines = ["| partition | prior | rules fired | parameters / branch | train RMSE [N] | "
                 "validation RMSE [N] | fit time (6 branches) [s] |",
                 "|---|---|---|---|---|---|---|"]
        lines += [f"| {','.join(map(str, sc.partitions))} | {sc.prior} | {sc.rules} | "
                  f"{sc.parameters} | {sc.train_rmse:.4f} | {sc.validation_rmse:.3f} | "
                  f"{sc.fit_s:.3f} |" for sc in self.scores]
        lines += [f"| affine LS (baseline) | - | - | 6 | - | {self.affine_validation_rmse:.3f} "
                  "| - |",
                  f"| Kane static F(q,0,0) (floor) | - | - | 0 | - | "
                  f"{self.static_validation_rmse:.3f} | - |"]
        return "\n".join(lines)


def _mean_rmse(predicted: np.ndarray, actual: np.ndarray) -> float:
    return ModelErrors.of(predicted, actual).mean_rmse


def partition_search(robot: Robot, candidates: Sequence[Sequence[int]] | None = None,
                     priors: Sequence[str] = SEARCH_PRIORS, method: str = "rls",
                     sets: IdentificationSets | None = None) -> PartitionSearch:
    """Score partitions and priors on the validation set (fit on the training set).

    The test set is not read: a choice made here does not bias the reported test numbers.
    The score is the mean over the six branches of the validation RMS error.

    Args:
        robot: The robot (for the static baseline).
        candidates: Partitions to try (None: :func:`partition_candidates`).
        priors: Priors to try with each partition.
        method: ``"rls"`` or ``"ls"``.
        sets: The data (None: :func:`~pusupu.force_data.identification_sets` of the robot).

    Returns:
        Scores sorted from the best validation RMSE, and the baselines' scores.
    """
    sets = identification_sets(robot) if sets is None else sets
    train, val = sets.train, sets.validation
    p_tr, f_tr, p_va, f_va = train.poses, train.forces, val.poses, val.forces
    out = []
    for parts in (partition_candidates() if candidates is None else candidates):
        for prior in priors:
            t0 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", IdentificationWarning)
                m = BranchForceModels.fit(p_tr, f_tr, tuple(parts), method=method, prior=prior)
                fit_s = time.perf_counter() - t0
                score_tr = _mean_rmse(m.predict(p_tr), f_tr)
                score_va = _mean_rmse(m.predict(p_va), f_va)
            out.append(PartitionScore(tuple(int(k) for k in parts), prior,
                                      int(m.rule_base.n_rules),
                                      int(m.consequents[:, :, 0].size), score_tr, score_va,
                                      fit_s))
    affine = AffineModel.fit(p_tr, f_tr)
    return PartitionSearch(tuple(sorted(out, key=lambda r: r.validation_rmse)),
                           _mean_rmse(affine.predict(p_va), f_va),
                           _mean_rmse(static_forces(robot, p_va), f_va))
