"""The robot's default T–S force models, fitted on the training set of :mod:`.force_data`.

The generic T–S machinery (:mod:`pusupu.identification`) knows nothing of the robot; this module
is the bridge. The training set is the reference trajectory (the paper's data, the path the
controllers run) plus a space-filling excitation over the reference's box
(:func:`~pusupu.force_data.identification_set`); the fuzzy-PI controller's default feedback
model is branch 6 of these models (docs/identification.md says why it is trained there and not
on the reference path alone).
"""

from __future__ import annotations

from collections.abc import Sequence

from .description.robot import Robot
from .description.urdf import robot_fingerprint
from .force_data import DataSet, identification_set
from .identification.branches import BranchForceModels
from .identification.ts_fuzzy import TSFuzzyModel

_CACHE: dict[tuple, BranchForceModels] = {}


def fit_default_models(robot: Robot, partitions: int | Sequence[int] | None = None,
                       method: str = "rls", prior: str = "affine",
                       train: DataSet | None = None) -> BranchForceModels:
    """Fit (and cache per robot and settings) the six branch models on the training set.

    Args:
        robot: The robot.
        partitions: Fuzzy sets per input (None: the project's default).
        method: ``"rls"`` (Eqs. (43)-(44)) or ``"ls"``.
        prior: ``"affine"`` or ``"zero"`` (see :meth:`BranchForceModels.fit`).
        train: Another training set (e.g. with a user's trajectory,
            :func:`pusupu.force_data.with_trajectories`); ``None``: the robot's. A given set is
            fitted each call (not cached).

    Returns:
        The fitted models (shared when cached: do not mutate).
    """
    if train is not None:
        return BranchForceModels.fit(train.poses, train.forces, partitions, method=method,
                                     prior=prior)
    key = (robot_fingerprint(robot), None if partitions is None else
           (partitions if isinstance(partitions, int) else tuple(partitions)), method, prior)
    if key not in _CACHE:
        train = identification_set(robot, "train")
        _CACHE[key] = BranchForceModels.fit(train.poses, train.forces, partitions,
                                            method=method, prior=prior)
    return _CACHE[key]


def default_branch6_model(robot: Robot) -> TSFuzzyModel:
    """The branch-6 model the fuzzy-PI controller puts in its feedback (default partition)."""
    return fit_default_models(robot)[5]
