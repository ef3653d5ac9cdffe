"""The project's standard identification: T–S models of the six Kane forces on the reference.

The training data are the paper's: the platform pose along the 1400-sample reference
trajectory as inputs, the six theoretical (Kane minimum-norm) driving forces as outputs.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..robot import Robot
from .branches import BranchForceModels
from .ts_fuzzy import TSFuzzyModel


@dataclass(frozen=True)
class TrainingData:
    """Inputs and outputs of an identification run.

    Attributes:
        name: Trajectory name.
        poses: Platform poses (N, 5) [m, rad].
        forces: Kane minimum-norm driving forces (N, 6) [N].
    """

    name: str
    poses: np.ndarray
    forces: np.ndarray


def training_data(robot: Robot, which: str = "reference") -> TrainingData:
    """Poses and Kane forces along the reference (training) or validation (held-out) path."""
    from ..dynamics import KaneModel
    from ..trajectory import reference_trajectory, validation_trajectory

    tr = (reference_trajectory if which == "reference" else validation_trajectory)(robot)
    u = KaneModel(robot).inverse_dynamics(tr.pose, tr.vel, tr.acc).forces
    return TrainingData(name=which, poses=tr.pose, forces=u)


_CACHE: dict[tuple, BranchForceModels] = {}


def fit_default_models(robot: Robot, partitions: int | Sequence[int] | None = None,
                       method: str = "rls") -> BranchForceModels:
    """Fit (and cache per robot and settings) the six branch models on the reference data."""
    from ..urdf import robot_fingerprint

    key = (robot_fingerprint(robot), None if partitions is None else
           (partitions if isinstance(partitions, int) else tuple(partitions)), method)
    if key not in _CACHE:
        data = training_data(robot)
        _CACHE[key] = BranchForceModels.fit(data.poses, data.forces, partitions, method=method)
    return _CACHE[key]


def default_branch6_model(robot: Robot) -> TSFuzzyModel:
    """The branch-6 model the fuzzy-PI controller puts in its feedback (default partition)."""
    return fit_default_models(robot)[5]


@dataclass(frozen=True)
class PartitionScore:
    """Held-out score of one partition.

    Attributes:
        partitions: Fuzzy sets per input.
        rules: Rules stored (those that fire on the training data).
        parameters: Consequent parameters per branch.
        train_rmse: RMS error over all six branches on the training data [N].
        heldout_rmse: RMS error over all six branches on the validation trajectory [N].
        fit_s: Wall time of the fit of the six branches [s].
    """

    partitions: tuple[int, ...]
    rules: int
    parameters: int
    train_rmse: float
    heldout_rmse: float
    fit_s: float


def partition_candidates() -> list[tuple[int, ...]]:
    """Every K_i in {2, 3} per input, plus uniform K = 4 and the paper's K = 5."""
    import itertools

    return [tuple(p) for p in itertools.product((2, 3), repeat=5)] + [(4,) * 5, (5,) * 5]


def partition_search(robot: Robot, candidates: Sequence[Sequence[int]] | None = None,
                     method: str = "rls") -> list[PartitionScore]:
    """Score partitions by held-out RMSE (fit on the reference, test on the validation path).

    Returns:
        Scores sorted from the best held-out RMSE.
    """
    import time
    import warnings

    from .exceptions import IdentificationWarning

    train, held = training_data(robot, "reference"), training_data(robot, "validation")
    out = []
    for parts in (partition_candidates() if candidates is None else candidates):
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IdentificationWarning)
            m = BranchForceModels.fit(train.poses, train.forces, tuple(parts), method=method)
            fit_s = time.perf_counter() - t0
            e_tr = m.predict(train.poses) - train.forces
            e_va = m.predict(held.poses) - held.forces
        out.append(PartitionScore(tuple(int(k) for k in parts), int(m.rule_base.n_rules),
                                  int(m.consequents[:, :, 0].size),
                                  float(np.sqrt(np.mean(e_tr * e_tr))),
                                  float(np.sqrt(np.mean(e_va * e_va))), fit_s))
    return sorted(out, key=lambda r: r.heldout_rmse)
