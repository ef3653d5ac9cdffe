"""The robot's identification data: three sets with three roles, Kane forces as outputs.

The T–S models map the platform pose to the six driving forces. Their data are the paper's kind
(Sect. 3): poses as inputs, the theoretical (Kane minimum-norm) driving forces at consistent
velocities and accelerations as outputs. The paper identifies on the planned trajectory only;
ours moves x, z and alpha in one cycle with phases 0, pi/2, pi/4, so
alpha/A_alpha = (x/A_x + z/A_z)/sqrt(2) on every sample: its centred poses have rank 4 and a
pose-only model must guess along the fifth direction. Hence three sets:

* **train**: the reference trajectory (the paper's m = 1400, the path the controllers run) plus
  a space-filling excitation: a Latin hypercube of :data:`TRAIN_STATES` poses over the
  reference's box widened by :data:`TRAIN_BOX_MARGIN`, with rates and accelerations drawn
  independently of the pose at the reference's RMS per coordinate. Full rank (tested).
* **validation**: the validation trajectory, :data:`VALIDATION_TRAJECTORIES` seeded random
  trajectories of the reference's family and :data:`VALIDATION_STATES` seeded random states in
  the reference's box. The partition and the prior are chosen here.
* **test**: :data:`TEST_TRAJECTORIES` other seeded random trajectories and :data:`TEST_STATES`
  other seeded random states. The reported held-out numbers are computed here and nothing is
  chosen on them.

Why states rather than more trajectories for the excitation: a trajectory is a curve in the
5-D pose space, and however many samples it has it pins a grid T–S model only along that curve;
with trajectories as the excitation the T–S fit was ill-posed off the curves (validation errors
of 1.6-5.5 N where an affine fit gets 0.95-1.1 N; docs/identification.md). A model's data can be any
consistent state of the Kane model; on the real robot a space-filling excitation would be a
sequence of short moves (not built here).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .description.robot import Robot
from .description.trajectory import (
    Trajectory,
    box_states,
    random_trajectory_specs,
    reference_spec,
    reference_trajectory,
    sample_trajectory,
    validation_trajectory,
)
from .description.urdf import robot_fingerprint
from .dynamics import KaneModel
from .errors import InputError

#: The roles of the three identification sets, in order.
ROLES = ("train", "validation", "test")

#: Widening of the training box over the reference's sweep [-]: the controllers' measured pose
#: lags the reference by a few mm and mrad and must stay inside the T–S training ranges.
TRAIN_BOX_MARGIN = 1.1
#: Space-filling training states (Latin hypercube over the widened box).
TRAIN_STATES = 2800
#: Seeded random trajectories of the validation set (besides the validation trajectory).
VALIDATION_TRAJECTORIES = 2
#: Seeded random states of the validation set.
VALIDATION_STATES = 1400
#: Seeded random trajectories of the test set.
TEST_TRAJECTORIES = 3
#: Seeded random states of the test set.
TEST_STATES = 2800
#: Samples per trajectory (the paper's m = 1400 over 7 s).
TRAJECTORY_SAMPLES = 1400
#: Seeds of the random parts of each set (independent draws, never shared between roles).
SEEDS = {"train": 19_001, "validation": 19_002, "test": 19_003}


@dataclass(frozen=True)
class TrainingData:
    """One source of identification samples: a trajectory or a set of states.

    Attributes:
        name: Label (the trajectory's name, or ``"states-<seed>"``).
        t: Sample times (N,) [s] of a trajectory; None for states (no time axis).
        poses: Platform poses (N, 5) [m, rad].
        forces: Kane minimum-norm driving forces (N, 6) [N] at the poses, rates and
            accelerations.
        vel: Task rates (N, 5) [m/s, rad/s].
        acc: Task accelerations (N, 5) [m/s^2, rad/s^2].
    """

    name: str
    t: np.ndarray | None
    poses: np.ndarray = field(repr=False)
    forces: np.ndarray = field(repr=False)
    vel: np.ndarray = field(repr=False)
    acc: np.ndarray = field(repr=False)

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.poses.shape[0])


@dataclass(frozen=True)
class DataSet:
    """The samples of one role, as the parts they were drawn from.

    Attributes:
        role: ``"train"``, ``"validation"`` or ``"test"``.
        parts: The trajectories and state sets, in order.
    """

    role: str
    parts: tuple[TrainingData, ...]

    def _stack(self, key: str) -> np.ndarray:
        return np.concatenate([getattr(p, key) for p in self.parts])

    @property
    def poses(self) -> np.ndarray:
        """All poses (N, 5) [m, rad], the parts one after another."""
        return self._stack("poses")

    @property
    def forces(self) -> np.ndarray:
        """All Kane forces (N, 6) [N]."""
        return self._stack("forces")

    @property
    def vel(self) -> np.ndarray:
        """All task rates (N, 5) [m/s, rad/s]."""
        return self._stack("vel")

    @property
    def acc(self) -> np.ndarray:
        """All task accelerations (N, 5) [m/s^2, rad/s^2]."""
        return self._stack("acc")

    @property
    def n_samples(self) -> int:
        """Number of samples over all parts."""
        return sum(p.n_samples for p in self.parts)

    def part(self, name: str) -> TrainingData:
        """The part called ``name``.

        Raises:
            InputError: If there is no such part (the message lists the parts).
        """
        for p in self.parts:
            if p.name == name:
                return p
        raise InputError(f"{self.role} set: no part {name!r}; parts: "
                         f"{', '.join(p.name for p in self.parts)}")

    def describe(self) -> list[dict]:
        """Name, kind (``"trajectory"`` / ``"states"``) and sample count of each part."""
        return [{"name": p.name, "kind": "states" if p.t is None else "trajectory",
                 "samples": p.n_samples} for p in self.parts]


@dataclass(frozen=True)
class DesignConditioning:
    """How well a set of poses spans the five pose directions.

    Computed on the centred poses with each coordinate divided by its standard deviation (unit
    free: metres and radians are not mixed).

    Attributes:
        singular_values: Singular values (5,) [-], largest first.
        rank: Numerical rank (singular values above 1e-10 of the largest).
        condition_number: Largest over smallest singular value [-] (inf if singular).
    """

    singular_values: np.ndarray
    rank: int
    condition_number: float


#: Relative singular-value threshold of :func:`design_conditioning`'s rank.
RANK_RTOL = 1e-10


def design_conditioning(poses: np.ndarray) -> DesignConditioning:
    """Rank and condition number of the centred, standardised poses (N, 5).

    Raises:
        InputError: If the poses are not (N, 5) with N >= 6 or a coordinate is constant.
    """
    x = np.asarray(poses, dtype=float)
    if x.ndim != 2 or x.shape[1] != 5 or x.shape[0] < 6:
        raise InputError(f"design conditioning: expected poses of shape (N >= 6, 5), got "
                         f"{x.shape}")
    std = x.std(axis=0)
    if np.any(std == 0):
        raise InputError(f"design conditioning: coordinate {int(np.argmin(std))} is constant")
    s = np.linalg.svd((x - x.mean(axis=0)) / std, compute_uv=False)
    rank = int(np.sum(s > RANK_RTOL * s[0]))
    return DesignConditioning(singular_values=s, rank=rank,
                              condition_number=float(s[0] / s[-1]) if s[-1] > 0 else np.inf)


@dataclass(frozen=True)
class IdentificationSets:
    """The three identification sets of a robot.

    Attributes:
        train: Fit data (reference trajectory + space-filling states).
        validation: Choice data (partition, prior).
        test: Report data (never used for a choice).
        rate_std: Standard deviation of the task rates of the random states (5,)
            [m/s, rad/s]: the reference trajectory's RMS rates.
        acc_std: Same for the accelerations (5,) [m/s^2, rad/s^2].
        box: Half-widths of the reference's sweep (5,) [m, rad]; the training states fill
            ``TRAIN_BOX_MARGIN`` times it, the validation and test states fill it.
    """

    train: DataSet
    validation: DataSet
    test: DataSet
    rate_std: np.ndarray = field(repr=False)
    acc_std: np.ndarray = field(repr=False)
    box: np.ndarray = field(repr=False)

    def role(self, role: str) -> DataSet:
        """The set of a role.

        Raises:
            InputError: If ``role`` is not one of :data:`ROLES`.
        """
        if role not in ROLES:
            raise InputError(f"identification sets: role must be one of {ROLES}, got {role!r}")
        return getattr(self, role)

    def to_dict(self) -> dict:
        """JSON-friendly description: parts per role and the training design's conditioning."""
        cond = design_conditioning(self.train.poses)
        return {**{r: self.role(r).describe() for r in ROLES},
                "train_rank": cond.rank, "train_condition_number": cond.condition_number,
                "box_half_widths": self.box.tolist(), "rate_std": self.rate_std.tolist(),
                "acc_std": self.acc_std.tolist(), "seeds": dict(SEEDS),
                "train_box_margin": TRAIN_BOX_MARGIN}


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=float)
    a.setflags(write=False)
    return a


def _part(kane: KaneModel, name: str, t: np.ndarray | None, pose: np.ndarray,
          vel: np.ndarray, acc: np.ndarray) -> TrainingData:
    forces = kane.inverse_dynamics(pose, vel, acc).forces
    return TrainingData(name=name, t=None if t is None else _frozen(t), poses=_frozen(pose),
                        forces=_frozen(forces), vel=_frozen(vel), acc=_frozen(acc))


def _from_trajectory(kane: KaneModel, tr: Trajectory) -> TrainingData:
    return _part(kane, tr.name, tr.t, tr.pose, tr.vel, tr.acc)


def _states(kane: KaneModel, robot: Robot, n: int, seed: int, box: np.ndarray,
            rate_std: np.ndarray, acc_std: np.ndarray, latin: bool) -> TrainingData:
    pose, vel, acc = box_states(robot, n, seed, box, rate_std, acc_std, latin=latin)
    return _part(kane, f"states-{seed}", None, pose, vel, acc)


def _trajectories(kane: KaneModel, robot: Robot, n: int, seed: int) -> list[TrainingData]:
    return [_from_trajectory(kane, sample_trajectory(spec, robot, TRAJECTORY_SAMPLES))
            for spec in random_trajectory_specs(robot, n, seed)]


def _motion_scales(robot: Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The reference's RMS rates (5,), RMS accelerations (5,) and sweep half-widths (5,)."""
    ref = reference_trajectory(robot, TRAJECTORY_SAMPLES)
    return (np.sqrt(np.mean(ref.vel ** 2, axis=0)), np.sqrt(np.mean(ref.acc ** 2, axis=0)),
            np.asarray(reference_spec(robot).amplitudes, dtype=float))


def _build(robot: Robot, role: str) -> DataSet:
    kane = KaneModel(robot)
    rate_std, acc_std, box = _motion_scales(robot)
    seed = SEEDS[role]
    if role == "train":
        parts = [_from_trajectory(kane, reference_trajectory(robot, TRAJECTORY_SAMPLES)),
                 _states(kane, robot, TRAIN_STATES, seed, TRAIN_BOX_MARGIN * box, rate_std,
                         acc_std, latin=True)]
    elif role == "validation":
        parts = [_from_trajectory(kane, validation_trajectory(robot, TRAJECTORY_SAMPLES)),
                 *_trajectories(kane, robot, VALIDATION_TRAJECTORIES, seed),
                 _states(kane, robot, VALIDATION_STATES, seed, box, rate_std, acc_std,
                         latin=False)]
    else:
        parts = [*_trajectories(kane, robot, TEST_TRAJECTORIES, seed),
                 _states(kane, robot, TEST_STATES, seed, box, rate_std, acc_std, latin=False)]
    return DataSet(role, tuple(parts))


_CACHE: dict[tuple[str, str], DataSet] = {}


def identification_set(robot: Robot, role: str) -> DataSet:
    """The data set of one role (cached per robot fingerprint and role; arrays read-only).

    The controllers' default model needs only the training set (4200 Kane samples, ~0.05 s).

    Raises:
        InputError: If ``role`` is not one of :data:`ROLES`.
    """
    if role not in ROLES:
        raise InputError(f"identification sets: role must be one of {ROLES}, got {role!r}")
    key = (robot_fingerprint(robot), role)
    if key not in _CACHE:
        _CACHE[key] = _build(robot, role)
    return _CACHE[key]


def identification_sets(robot: Robot) -> IdentificationSets:
    """The train, validation and test sets of a robot (about 17 000 Kane samples, ~0.2 s)."""
    rate_std, acc_std, box = _motion_scales(robot)
    return IdentificationSets(train=identification_set(robot, "train"),
                              validation=identification_set(robot, "validation"),
                              test=identification_set(robot, "test"),
                              rate_std=_frozen(rate_std), acc_std=_frozen(acc_std),
                              box=_frozen(box))


def trajectory_part(robot: Robot, trajectory: Trajectory) -> TrainingData:
    """A sampled trajectory (e.g. a user's file) as identification data: its Kane forces."""
    return _from_trajectory(KaneModel(robot), trajectory)


def with_trajectories(sets: IdentificationSets, robot: Robot,
                      train: Sequence[Trajectory] = (),
                      test: Sequence[Trajectory] = ()) -> IdentificationSets:
    """The sets with more trajectories appended: training data or held-out test data.

    A user's trajectory (:func:`pusupu.description.trajectory_file.file_trajectory_data`) in
    ``train``
    widens what the models see; in ``test`` it scores them on that path without being fitted
    on it. Part names must stay distinct within a set.

    Raises:
        InputError: A trajectory whose name is already a part of its set.
    """
    out = {}
    for role, extra in (("train", train), ("test", test)):
        base = sets.role(role)
        names = [p.name for p in base.parts]
        parts = list(base.parts)
        for tr in extra:
            if tr.name in names:
                raise InputError(f"{role} set: a part is already called {tr.name!r}; rename "
                                 f"the trajectory")
            names.append(tr.name)
            parts.append(trajectory_part(robot, tr))
        out[role] = DataSet(role, tuple(parts))
    return IdentificationSets(train=out["train"], validation=sets.validation, test=out["test"],
                              rate_std=sets.rate_std, acc_std=sets.acc_std, box=sets.box)


def training_data(robot: Robot, which: str = "reference") -> TrainingData:
    """Poses and Kane forces along the reference or the validation trajectory (1400 samples).

    Raises:
        InputError: If ``which`` is neither ``"reference"`` nor ``"validation"``.
    """
    if which not in ("reference", "validation"):
        raise InputError(f"training_data: which must be 'reference' or 'validation', got "
                         f"{which!r}")
    tr = (reference_trajectory if which == "reference" else validation_trajectory)(robot)
    return _from_trajectory(KaneModel(robot), tr)


def static_forces(robot: Robot, poses: np.ndarray) -> np.ndarray:
    """Kane forces at rest, F(q, 0, 0), of shape (N, 6) [N] for poses (N, 5) [m, rad].

    The physics floor of a pose-only model: the error of this baseline on a data set is
    exactly the part of the force due to the rates and accelerations.
    """
    pose = np.asarray(poses, dtype=float)
    zero = np.zeros_like(pose)
    return KaneModel(robot).inverse_dynamics(pose, zero, zero).forces
