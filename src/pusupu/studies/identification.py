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
from ..dynamics import KaneModel
from ..errors import InputError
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
from ..identification.lpv import LPVFuzzyModel
from ..measured_data import SG_ORDER, SG_WINDOW, MeasuredData, load_measured_data
from ..physics_regressor import PhysicsModel

#: The models of the study, in table order.
MODEL_NAMES = ("ts", "affine", "static")
#: Their labels in tables.
MODEL_LABELS = {"ts": "T–S", "affine": "affine LS", "static": "Kane static"}
#: The priors the partition search tries.
SEARCH_PRIORS = ("affine", "zero")



def _error_tables(errors: dict) -> dict:
    """``rmse_N``, ``max_error_N``, ``mean_rmse_N`` keyed model -> set of per-set errors [N]."""
    return {"rmse_N": {m: {r: e.rmse.tolist() for r, e in by.items()}
                       for m, by in errors.items()},
            "max_error_N": {m: {r: e.max_error.tolist() for r, e in by.items()}
                            for m, by in errors.items()},
            "mean_rmse_N": {m: {r: e.mean_rmse for r, e in by.items()}
                            for m, by in errors.items()}}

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
        dynamic_errors: ``dynamic_errors[model][role]`` of the models that see the rates and
            accelerations (``"lpv"``, ``"physics"``; :func:`identify_from_data` has them on
            logs), fitted on the same training set, scored on the training and test sets.
        dynamic_fit_s: Their fit times [s].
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
    dynamic_errors: dict[str, dict[str, ModelErrors]] = field(default_factory=dict, repr=False)
    dynamic_fit_s: dict[str, float] = field(default_factory=dict, repr=False)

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
            **_error_tables(self.errors),
            "reference_path_rmse_N": {m: e.rmse.tolist()
                                      for m, e in self.reference_errors.items()},
            "test_gain_over_affine": self.gain_over_affine,
            "dynamic_models": {m: {"rmse_N": {r: e.rmse.tolist() for r, e in by.items()},
                                   "mean_rmse_N": {r: e.mean_rmse for r, e in by.items()},
                                   "fit_s": self.dynamic_fit_s.get(m)}
                               for m, by in self.dynamic_errors.items()},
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


def _dynamic_errors(robot: Robot, sets: IdentificationSets
                    ) -> tuple[dict[str, dict[str, ModelErrors]], dict[str, float]]:
    """The LPV T–S and physics models on the sets' training data, scored on train and test."""
    tr = sets.train
    t0 = time.perf_counter()
    lpv = LPVFuzzyModel.fit(tr.poses, tr.vel, tr.acc, tr.forces)
    t1 = time.perf_counter()
    physics = PhysicsModel.fit(robot, tr.poses, tr.vel, tr.acc, tr.forces)
    t2 = time.perf_counter()
    out: dict[str, dict[str, ModelErrors]] = {"lpv": {}, "physics": {}}
    for role in ("train", "test"):
        ds = sets.role(role)
        out["lpv"][role] = ModelErrors.of(lpv.predict(ds.poses, ds.vel, ds.acc), ds.forces)
        out["physics"][role] = ModelErrors.of(physics.predict(ds.poses, ds.vel, ds.acc),
                                              ds.forces)
    return out, {"lpv": t1 - t0, "physics": t2 - t1}


def identification_study(robot: Robot, partitions: Sequence[int] | None = None,
                         method: str = "rls", prior: str = "affine",
                         sets: IdentificationSets | None = None,
                         dynamic_models: bool = True) -> IdentificationStudy:
    """Fit the T–S and affine models on the training set, score them and the static floor.

    Args:
        robot: The robot.
        partitions: Fuzzy sets per input (``None``: the project's default).
        method: ``"rls"`` (Eqs. (43)-(44)) or ``"ls"``.
        prior: ``"affine"`` (default) or ``"zero"``.
        sets: The data (``None``: :func:`~pusupu.force_data.identification_sets` of the
            robot); e.g. with a user's trajectories added
            (:func:`~pusupu.force_data.with_trajectories`).
        dynamic_models: Also fit and score the LPV T–S and the physics models (a few seconds).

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
    dyn, dyn_s = _dynamic_errors(robot, sets) if dynamic_models else ({}, {})
    return IdentificationStudy(
        models=models, affine=affine, sets=sets, reference=reference, method=method,
        prior=prior, fit_s=float(models.fit_time_s or 0.0),
        errors={m: {r: by_role[r][m] for r in ROLES} for m in MODEL_NAMES},
        reference_errors=_errors(models, affine, robot, reference),
        conditioning=design_conditioning(sets.train.poses), dynamic_errors=dyn,
        dynamic_fit_s=dyn_s)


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


# --------------------------------------------------------------------------- measured data
#: The models of :func:`identify_from_data`, in table order.
DATA_MODEL_NAMES = ("physics", "lpv", "ts", "affine", "static", "kane")
#: Their labels in tables.
DATA_MODEL_LABELS = {"physics": "physics regressor", "lpv": "LPV T–S", "ts": "T–S (pose)",
                     "affine": "affine LS", "static": "Kane static", "kane": "Kane nominal"}


def _projected(forces: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Forces (N, 6) with their component along the internal direction n (N, 6) removed."""
    return forces - np.einsum("nk,nk->n", forces, n)[:, None] * n


@dataclass(frozen=True, eq=False)
class DataIdentificationStudy:
    r"""Models of the six forces identified on measured logs, scored on held-out logs.

    Every error here is of the **part the dynamics determines**: the forces projected off the
    internal direction n (the null vector of :math:`J_H^T` at the logged pose, from the model
    robot), :math:`(I - n n^T) F`, which is the minimum-norm force of :math:`J_H^T F` (the
    generalised forces). The part along n, :math:`n \cdot F`, depends on the controller's
    history, not on the state; it is reported apart (``internal``) and no model predicts it.

    Attributes:
        train: The training logs.
        test: The held-out logs (may be empty: then only training errors).
        logs: Description of each log (role, samples, source, filter).
        physics: The physics regressor (weighted LS on :math:`J_H^T F`).
        lpv: The LPV T–S model (pose premises; accelerations and rate products).
        ts: The pose-only T–S models (the paper's), fitted on the projected forces.
        affine: The affine baseline, fitted on the projected forces.
        errors: ``errors[model][role]`` for model in :data:`DATA_MODEL_NAMES`.
        internal: ``internal[role]``: RMS and mean of n . F [N].
        fit_s: Fit time of each fitted model [s].
    """

    train: DataSet
    test: DataSet
    logs: tuple[dict, ...]
    physics: PhysicsModel
    lpv: LPVFuzzyModel
    ts: BranchForceModels
    affine: AffineModel
    errors: dict[str, dict[str, ModelErrors]] = field(repr=False)
    internal: dict[str, dict[str, float]] = field(repr=False)
    fit_s: dict[str, float] = field(repr=False)

    def to_dict(self) -> dict:
        """JSON-friendly dict (``pusupu identify --data ... --json``)."""
        return {
            "scored": "forces projected off the internal direction n, (I - n n^T) F",
            "logs": list(self.logs),
            **_error_tables(self.errors),
            "internal_force_N": self.internal, "fit_s": self.fit_s,
            "physics": self.physics.to_dict(),
            "lpv": {"partitions": list(self.lpv.partitions), "rules": self.lpv.n_rules,
                    "parameters": self.lpv.n_parameters},
            "ts": {"partitions": list(self.ts.rule_base.partitions),
                   "rules": int(self.ts.rule_base.n_rules)},
        }

    def table(self) -> str:
        """Markdown: RMS error of the projected forces per branch, each model and set."""
        roles = tuple(self.errors["kane"])
        cols = [(m, r) for m in DATA_MODEL_NAMES for r in roles]
        head = "| branch | " + " | ".join(f"{DATA_MODEL_LABELS[m]} {r}" for m, r in cols) + " |"
        rows = [head, "|---" * (len(cols) + 1) + "|"]
        for i in range(6):
            rows.append(f"| F{i + 1} | " + " | ".join(
                f"{self.errors[m][r].rmse[i]:.3f}" for m, r in cols) + " |")
        rows.append("| mean | " + " | ".join(f"{self.errors[m][r].mean_rmse:.3f}"
                                             for m, r in cols) + " |")
        est = self.physics.estimates()
        rows.append("")
        rows.append("| parameter | estimate | std error | nominal | unit |")
        rows.append("|---|---|---|---|---|")
        rows += [f"| {n} | {e.value:.5g} | {e.std_error:.2g} | {e.nominal:.5g} | {e.unit} |"
                 for n, e in est.items() if e.identified]
        return "\n".join(rows)


def _as_part(item: object, robot: Robot, window: int, order: int
             ) -> tuple[TrainingData, dict]:
    """The log as training data, and its description (file, source, filter)."""
    if isinstance(item, TrainingData):
        return item, {"name": item.name, "samples": item.n_samples}
    if isinstance(item, MeasuredData):
        return item.as_training_data(), item.describe()
    data = load_measured_data(item, robot, window, order)  # type: ignore[arg-type]
    return data.as_training_data(), {"file": str(item), **data.describe()}


def identify_from_data(robot: Robot, train: Sequence[object], test: Sequence[object] = (),
                       partitions: Sequence[int] | None = None,
                       lpv_partitions: int | tuple[int, ...] = 2,
                       physics_parameters: Sequence[str] | None = None,
                       window: int = SG_WINDOW, order: int = SG_ORDER
                       ) -> DataIdentificationStudy:
    """Fit the physics, LPV T–S, T–S and affine models on logs; score them on held-out logs.

    Args:
        robot: The model robot (geometry, nominal parameters, the internal direction).
        train: Training logs: paths (CSV or Parquet, :mod:`pusupu.measured_data`),
            :class:`~pusupu.measured_data.MeasuredData` or
            :class:`~pusupu.force_data.TrainingData`.
        test: Held-out logs, same kinds (scored only).
        partitions: Fuzzy sets per input of the pose-only T–S models (None: the default).
        lpv_partitions: Fuzzy sets per pose input of the LPV T–S model.
        physics_parameters: Parameters the physics regressor fits (None:
            :data:`~pusupu.physics_regressor.DEFAULT_FIT`).
        window: Savitzky–Golay window [samples] of the logs read from files.
        order: Its polynomial order.

    Returns:
        The study (errors of the projected forces; the internal part apart).

    Raises:
        MeasuredDataError: A log breaks the schema (nothing is fitted).
        InputError: No training log, or two logs of one role with the same name.
    """
    if not train:
        raise InputError("identify_from_data: give at least one training log")
    sets = {}
    logs = []
    for role, items in (("train", train), ("test", test)):
        read = [_as_part(x, robot, window, order) for x in items]
        parts = [p for p, _ in read]
        names = [p.name for p in parts]
        if len(set(names)) != len(names):
            raise InputError(f"{role} logs: two logs are called the same ({names}); rename")
        sets[role] = DataSet(role, tuple(parts))
        logs += [{"role": role, **info} for _, info in read]
    kane = KaneModel(robot)
    tr = sets["train"]
    kin_tr = kane.inverse_dynamics(tr.poses, tr.vel, tr.acc)
    target = _projected(tr.forces, kin_tr.internal_direction)
    fit_s = {}
    t0 = time.perf_counter()
    physics = PhysicsModel.fit(robot, tr.poses, tr.vel, tr.acc, tr.forces,
                               None if physics_parameters is None else tuple(physics_parameters))
    fit_s["physics"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    lpv = LPVFuzzyModel.fit(tr.poses, tr.vel, tr.acc, target, lpv_partitions)
    fit_s["lpv"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IdentificationWarning)
        ts = BranchForceModels.fit(tr.poses, target,
                                   None if partitions is None else tuple(partitions))
    fit_s["ts"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    affine = AffineModel.fit(tr.poses, target)
    fit_s["affine"] = time.perf_counter() - t0
    errors: dict[str, dict[str, ModelErrors]] = {m: {} for m in DATA_MODEL_NAMES}
    internal = {}
    for role, ds in sets.items():
        if ds.n_samples == 0:
            continue
        kin = kin_tr if role == "train" else kane.inverse_dynamics(ds.poses, ds.vel, ds.acc)
        n = kin.internal_direction
        actual = _projected(ds.forces, n)
        zero = np.zeros_like(ds.poses)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IdentificationWarning)
            preds = {"physics": physics.predict(ds.poses, ds.vel, ds.acc),
                     "lpv": lpv.predict(ds.poses, ds.vel, ds.acc),
                     "ts": ts.predict(ds.poses), "affine": affine.predict(ds.poses),
                     "static": kane.inverse_dynamics(ds.poses, zero, zero).forces,
                     "kane": kin.forces}
        for m, pred in preds.items():
            errors[m][role] = ModelErrors.of(_projected(pred, n), actual)
        lam = np.einsum("nk,nk->n", ds.forces, n)
        internal[role] = {"rms_N": float(np.sqrt(np.mean(lam ** 2))),
                          "mean_N": float(lam.mean()), "max_abs_N": float(np.abs(lam).max())}
    return DataIdentificationStudy(train=sets["train"], test=sets["test"], logs=tuple(logs),
                                   physics=physics, lpv=lpv, ts=ts, affine=affine,
                                   errors=errors, internal=internal, fit_s=fit_s)
