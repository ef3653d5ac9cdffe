r"""Smooth rest-to-rest reference trajectories of the platform (the paper's Fig. 7 is not given).

Each task coordinate follows

.. math:: q_j(t) = q_{j,0} + A_j \sin(2\pi n_j \sigma(t)/T + \varphi_j),

with :math:`\sigma(t) = T (10\tau^3 - 15\tau^4 + 6\tau^5)`, :math:`\tau = t/T`, the minimum-jerk
time law. Velocity and acceleration vanish at both ends (rest to rest), the path returns to its
start because every :math:`n_j` is an integer, each coordinate sweeps the symmetric range
:math:`q_{j,0} \pm A_j` (so a held-out trajectory with smaller amplitudes stays inside the
training ranges), and all derivatives are analytic. The start pose is
:math:`q_{j,0} + A_j \sin\varphi_j`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InputError, SettingError
from ..schema import MAX_INT, Option
from ..validation import require_memory
from .robot import Robot, load_robot

#: Names of the five task coordinates.
POSE_NAMES = ("x", "y", "z", "alpha", "beta")

#: Half-widths of the random-state box around home: pose (x, y, z [m], alpha, beta [rad]),
#: then the standard deviations of the task rates [m/s, rad/s] and accelerations
#: [m/s^2, rad/s^2] (:func:`random_states`).
RANDOM_POSE_BOX = (0.05, 0.05, 0.05, 0.10, 0.10)
RANDOM_VEL_STD = (0.05, 0.05, 0.05, 0.2, 0.2)
RANDOM_ACC_STD = (0.5, 0.5, 0.5, 2.0, 2.0)

_DURATION = Option("TrajectorySpec.duration", float, unit="s", minimum=0.0, strict=True)
_FIVE = {"centre": ("m, rad", float), "amplitudes": ("m, rad", float), "cycles": ("-", int),
         "phases": ("rad", float)}
_COORDINATES = {key: Option(f"TrajectorySpec.{key}", tuple, elements=tuple(
    Option(n, kind, unit=unit) for n in POSE_NAMES)) for key, (unit, kind) in _FIVE.items()}
#: Sample counts and seeds (the paper uses 1400 samples).
#: Peak memory of a sampled trajectory per sample [bytes]: 3.25 kB measured with tracemalloc on
#: 2e4 and 1e5 samples (2026-12-15), mostly the workspace check.
SAMPLE_PEAK_BYTES = 3300
_N_SAMPLES = Option("n_samples", int, minimum=2, maximum=10**6)
_N_STATES = Option("n", int, minimum=1, maximum=10**6)
_SEED = Option("seed", int, minimum=0, maximum=MAX_INT)


@dataclass(frozen=True)
class TrajectorySpec:
    """Parameters of a rest-to-rest multi-sine trajectory.

    Attributes:
        name: Short label.
        duration: Length T in [s].
        centre: Centre pose q_0 (x, y, z [m], alpha, beta [rad]) of the sweep.
        amplitudes: A_j per coordinate in [m] or [rad].
        cycles: Integer n_j per coordinate (cycles over the whole trajectory).
        phases: phi_j per coordinate in [rad].
    """

    name: str
    duration: float
    centre: tuple[float, ...]
    amplitudes: tuple[float, ...]
    cycles: tuple[int, ...]
    phases: tuple[float, ...]

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise SettingError("TrajectorySpec.name", f"expected a string, got {self.name!r}")
        object.__setattr__(self, "duration", _DURATION.check(self.duration))
        for key, option in _COORDINATES.items():
            object.__setattr__(self, key, option.check(getattr(self, key)))

    def evaluate(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pose, velocity and acceleration at times ``t`` [s], each of shape (len(t), 5).

        Times outside [0, T] hold the end pose at rest.

        Raises:
            InputError: ``t`` is not a number or a 1-D array of numbers, or holds NaN or inf;
                or the motion overflows (a duration too short for its amplitudes).
        """
        try:
            t = np.atleast_1d(np.asarray(t, dtype=float))
        except (TypeError, ValueError) as exc:
            raise InputError(f"t: expected times [s] as numbers, got {type(t).__name__} "
                             f"({exc})") from None
        if t.ndim != 1:
            raise InputError(f"t: expected a 1-D array of times, got shape {t.shape}")
        if not np.isfinite(t).all():
            k = int(np.flatnonzero(~np.isfinite(t))[0])
            raise InputError(f"t: non-finite time {t[k]} at sample {k}")
        T = self.duration
        tau = np.clip(t / T, 0.0, 1.0)[:, None]
        inside = ((t > 0) & (t < T))[:, None]
        sig = T * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)
        sigd = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) * inside
        sigdd = (60 * tau - 180 * tau**2 + 120 * tau**3) / T * inside
        A = np.asarray(self.amplitudes)
        w = 2 * np.pi * np.asarray(self.cycles, dtype=float) / T
        ph = np.asarray(self.phases)
        with np.errstate(over="ignore", invalid="ignore"):
            arg = w * sig + ph
            pose = np.asarray(self.centre) + A * np.sin(arg)
            vel = A * np.cos(arg) * w * sigd
            acc = A * (np.cos(arg) * w * sigdd - np.sin(arg) * (w * sigd) ** 2)
        for name, a in (("pose", pose), ("velocity", vel), ("acceleration", acc)):
            if not np.isfinite(a).all():
                raise InputError(f"TrajectorySpec {self.name!r}: the {name} overflows (duration "
                                 f"{T:g} s too short for amplitudes {self.amplitudes}, or "
                                 f"values too large)")
        return pose, vel, acc


@dataclass(frozen=True)
class Trajectory:
    """A sampled trajectory.

    Attributes:
        spec: The analytic trajectory it samples (a :class:`TrajectorySpec`, or any path with
            ``name``, ``duration`` and ``evaluate``: a scaled one, a user's file).
        t: Sample times of shape (N,) [s].
        pose: Poses of shape (N, 5) [m, rad].
        vel: Task rates of shape (N, 5) [m/s, rad/s].
        acc: Task accelerations of shape (N, 5) [m/s^2, rad/s^2].
    """

    spec: TrajectorySpec | Any
    t: np.ndarray
    pose: np.ndarray = field(repr=False)
    vel: np.ndarray = field(repr=False)
    acc: np.ndarray = field(repr=False)

    @property
    def name(self) -> str:
        """The trajectory's label."""
        return self.spec.name

    def ranges(self) -> dict[str, tuple[float, float]]:
        """Min and max of each task coordinate over the samples."""
        return {n: (float(self.pose[:, j].min()), float(self.pose[:, j].max()))
                for j, n in enumerate(POSE_NAMES)}


def _sample(spec: TrajectorySpec | Any, n_samples: int, robot: Robot | None) -> Trajectory:
    n_samples = _N_SAMPLES.check(n_samples)
    require_memory(n_samples, SAMPLE_PEAK_BYTES, "n_samples", "trajectory samples")
    t = np.arange(n_samples) * (spec.duration / n_samples)
    pose, vel, acc = spec.evaluate(t)
    if robot is not None:
        robot.check_workspace(pose)
    return Trajectory(spec=spec, t=t, pose=pose, vel=vel, acc=acc)


def reference_spec(robot: Robot, duration: float = 7.0) -> TrajectorySpec:
    """The training trajectory: all five DOF, +-1.5 cm and +-2 deg about home.

    3 cm and 4 deg peak to peak; peak slider speed about 44 mm/s.
    """
    return TrajectorySpec(
        name="reference",
        duration=duration,
        centre=tuple(robot.home_pose),
        amplitudes=(0.015, 0.010, 0.010, np.deg2rad(2.0), np.deg2rad(1.5)),
        cycles=(1, 2, 1, 1, 2),
        phases=(0.0, 0.0, np.pi / 2, np.pi / 4, np.pi / 3),
    )


def validation_spec(robot: Robot, duration: float = 7.0) -> TrajectorySpec:
    """A different trajectory for held-out tests, inside the training ranges.

    Other frequencies and phases, 80 % of the reference's amplitudes.
    """
    return TrajectorySpec(
        name="validation",
        duration=duration,
        centre=tuple(robot.home_pose),
        amplitudes=(0.012, 0.008, 0.008, np.deg2rad(1.6), np.deg2rad(1.2)),
        cycles=(2, 1, 2, 1, 1),
        phases=(np.pi / 2, np.pi / 4, 0.0, 0.0, np.pi / 2),
    )


def hold_spec(robot: Robot, duration: float = 7.0) -> TrajectorySpec:
    """Rest at home for ``duration`` seconds (for step-response experiments)."""
    return TrajectorySpec(name="hold", duration=duration, centre=tuple(robot.home_pose),
                          amplitudes=(0.0,) * 5, cycles=(1,) * 5, phases=(0.0,) * 5)


@dataclass(frozen=True)
class FourierSpec:
    r"""A rest-to-rest finite Fourier series per coordinate (an identification excitation).

    :math:`q_j(t) = c_j + \sum_l A_{jl} \sin(l\,\theta(t) + \varphi_{jl})` with
    :math:`\theta = 2\pi k\,\sigma(t)/T` and :math:`\sigma` the quintic time warp of
    :class:`TrajectorySpec` (rest at both ends). ``A`` and ``phases`` have shape (5, L).

    Attributes:
        name: Short label.
        duration: Length T [s].
        centre: Centre pose (5,) [m, rad].
        amplitudes: A_jl per coordinate and harmonic [m, rad].
        phases: phi_jl [rad].
        base_cycles: Cycles k of the first harmonic over the trajectory.
    """

    name: str
    duration: float
    centre: tuple[float, ...]
    amplitudes: tuple[tuple[float, ...], ...]
    phases: tuple[tuple[float, ...], ...]
    base_cycles: int

    def evaluate(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pose, velocity and acceleration at times ``t`` [s], each of shape (len(t), 5)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        T = self.duration
        tau = np.clip(t / T, 0.0, 1.0)[:, None, None]
        inside = ((t > 0) & (t < T))[:, None, None]
        sig = T * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)
        sigd = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) * inside
        sigdd = (60 * tau - 180 * tau**2 + 120 * tau**3) / T * inside
        A = np.asarray(self.amplitudes, dtype=float)
        ph = np.asarray(self.phases, dtype=float)
        w = 2 * np.pi * self.base_cycles / T * np.arange(1, A.shape[1] + 1)  # (L,)
        arg = w * sig + ph
        pose = np.asarray(self.centre) + (A * np.sin(arg)).sum(axis=2)
        vel = (A * np.cos(arg) * w * sigd).sum(axis=2)
        acc = (A * (np.cos(arg) * w * sigdd - np.sin(arg) * (w * sigd) ** 2)).sum(axis=2)
        return pose, vel, acc


#: Harmonics of the built-in excitation and cycles of its first harmonic over 10 s.
EXCITATION_HARMONICS = 3
EXCITATION_BASE_CYCLES = 6
#: Phases of the built-in excitation (5, 3) [rad]: the lowest physics-regressor condition number
#: of a seeded random search (``pusupu.excitation.optimise_excitation``, which re-derives them).
EXCITATION_PHASES = (
    (1.7999503171930977, 2.564673546650259, 2.6307474180133035),
    (3.5605216935253856, 2.4720250146535907, 1.7972911831449168),
    (2.217173385122657, 2.7122546065392252, 6.256526047462331),
    (3.18835292879246, 3.539700665688324, 4.268738275328358),
    (2.218877385607834, 4.455281792704978, 2.265281047372943))


def excitation_spec(robot: Robot, duration: float = 10.0,
                    phases: tuple[tuple[float, ...], ...] = EXCITATION_PHASES) -> FourierSpec:
    """The identification excitation: three harmonics per coordinate in the reference's box.

    Each harmonic has a third of the reference's amplitude, so the pose stays inside the
    reference's sweep (the T–S training ranges); 6, 12 and 18 cycles over 10 s (0.6-1.8 Hz).
    """
    ref = np.asarray(reference_spec(robot).amplitudes, dtype=float)
    A = tuple(tuple(float(a / EXCITATION_HARMONICS) for _ in range(EXCITATION_HARMONICS))
              for a in ref)
    return FourierSpec(name="excitation", duration=duration, centre=tuple(robot.home_pose),
                       amplitudes=A, phases=tuple(tuple(float(x) for x in r) for r in phases),
                       base_cycles=EXCITATION_BASE_CYCLES)


_SCALE = Option("scale", float, minimum=0.0, strict=True)


@dataclass(frozen=True, eq=False)
class ScaledTrajectory:
    r"""A desired path run faster and wider: :math:`q(t) = c + a\,(q_b(s t) - c)`.

    The speed factor s compresses time (the path lasts ``duration / s``; rates scale by s,
    accelerations by s^2); the amplitude factor a scales every coordinate's excursion about
    the centre c (the home pose), rates and accelerations with it.

    Attributes:
        base: The path it scales (anything with ``name``, ``duration`` and ``evaluate``).
        speed: Speed factor s [-], > 0.
        amplitude: Amplitude factor a [-], > 0.
        centre: Centre pose c (5,) [m, rad].
    """

    base: TrajectorySpec | Any
    speed: float
    amplitude: float
    centre: tuple[float, ...]

    @property
    def name(self) -> str:
        """The base path's label with its factors."""
        return f"{self.base.name} (speed x{self.speed:g}, amplitude x{self.amplitude:g})"

    @property
    def duration(self) -> float:
        """Length [s]."""
        return float(self.base.duration) / self.speed

    def evaluate(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pose, velocity and acceleration at times ``t`` [s], each (len(t), 5)."""
        s, a = self.speed, self.amplitude
        c = np.asarray(self.centre)
        pose, vel, acc = self.base.evaluate(np.asarray(t, dtype=float) * s)
        return c + a * (pose - c), (a * s) * vel, (a * s * s) * acc


def scale_trajectory(spec: Any, robot: Robot, speed: float = 1.0,
                     amplitude: float = 1.0) -> Any:
    """``spec`` run ``speed`` times faster with ``amplitude`` times its excursion about home.

    Returns ``spec`` itself when both factors are 1 (the path is then exactly the same).

    Raises:
        SettingError: A factor that is not a finite number > 0.
    """
    speed, amplitude = _SCALE.check(speed), _SCALE.check(amplitude)
    if speed == 1.0 and amplitude == 1.0:
        return spec
    return ScaledTrajectory(base=spec, speed=speed, amplitude=amplitude,
                            centre=tuple(float(x) for x in robot.home_pose))


#: The spec of each desired trajectory of :data:`pusupu.options.TRAJECTORIES`, by name.
TRAJECTORY_SPECS: dict[str, Callable[..., Any]] = {
    "reference": reference_spec, "validation": validation_spec, "hold": hold_spec,
    "excitation": excitation_spec}


def desired_trajectory(robot: Robot, name: str, n_samples: int = 1400,
                       duration: float = 7.0) -> Trajectory:
    """The desired trajectory ``name`` (one of :data:`pusupu.options.TRAJECTORIES`), sampled.

    Raises:
        InputError: An unknown name.
    """
    if name not in TRAJECTORY_SPECS:
        raise InputError(f"trajectory: expected one of {list(TRAJECTORY_SPECS)}, got {name!r}")
    return _sample(TRAJECTORY_SPECS[name](robot, duration), n_samples, robot)


def reference_trajectory(robot: Robot | None = None, n_samples: int = 1400,
                         duration: float = 7.0) -> Trajectory:
    """The training trajectory sampled at ``n_samples`` points over ``duration`` seconds.

    The default, 1400 samples over 7 s (200 Hz), is the paper's m = 1400. Every sample is
    checked against the workspace.
    """
    robot = load_robot() if robot is None else robot
    return _sample(reference_spec(robot, duration), n_samples, robot)


def validation_trajectory(robot: Robot | None = None, n_samples: int = 1400,
                          duration: float = 7.0) -> Trajectory:
    """The held-out trajectory (different frequencies and phases), sampled like the reference."""
    robot = load_robot() if robot is None else robot
    return _sample(validation_spec(robot, duration), n_samples, robot)


def random_trajectory_specs(robot: Robot, n: int, seed: int, *, duration: float = 7.0,
                            amplitude_range: tuple[float, float] = (0.6, 1.0),
                            max_cycles: int = 2, name: str = "random"
                            ) -> tuple[TrajectorySpec, ...]:
    """Seeded multi-sine trajectories of the reference's family: other paths through its box.

    Each coordinate gets the reference's amplitude times a factor drawn uniformly in
    ``amplitude_range``, an integer number of cycles drawn uniformly in 1..``max_cycles`` and
    a phase drawn uniformly in [0, 2 pi); centre and duration are the reference's. With the
    default factors <= 1 every path stays inside the reference's coordinate ranges, at the
    reference's speeds (the reference runs 1 or 2 cycles per coordinate).

    Args:
        robot: The robot (its home pose is the centre).
        n: Number of trajectories, >= 1.
        seed: Seed of the generator.
        duration: Length of each trajectory [s].
        amplitude_range: Lower and upper amplitude factor [-], 0 < low <= high.
        max_cycles: Largest number of cycles per coordinate, >= 1.
        name: Label prefix; the specs are named ``f"{name}-{seed}-{i}"``.

    Returns:
        ``n`` specs.

    Raises:
        InputError: On a count < 1, an empty or non-positive amplitude range or
            ``max_cycles`` < 1.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise InputError(f"random trajectories: expected a count >= 1, got {n!r}")
    low, high = (float(a) for a in amplitude_range)
    if not 0.0 < low <= high:
        raise InputError(f"random trajectories: amplitude_range must satisfy 0 < low <= high, "
                         f"got {amplitude_range!r}")
    if max_cycles < 1:
        raise InputError(f"random trajectories: max_cycles must be >= 1, got {max_cycles}")
    ref = reference_spec(robot, duration)
    rng = np.random.default_rng(seed)
    specs = []
    for i in range(int(n)):
        factor = rng.uniform(low, high, 5)
        cycles = rng.integers(1, max_cycles + 1, 5)
        phases = rng.uniform(0.0, 2.0 * np.pi, 5)
        specs.append(TrajectorySpec(
            name=f"{name}-{seed}-{i}", duration=duration, centre=ref.centre,
            amplitudes=tuple(float(a) for a in np.asarray(ref.amplitudes) * factor),
            cycles=tuple(int(c) for c in cycles), phases=tuple(float(p) for p in phases)))
    return tuple(specs)


def sample_trajectory(spec: TrajectorySpec | Any, robot: Robot,
                      n_samples: int = 1400) -> Trajectory:
    """Any trajectory spec sampled at ``n_samples`` points over its duration, workspace-checked."""
    return _sample(spec, n_samples, robot)


def box_states(robot: Robot, n: int, seed: int, half_widths: np.ndarray | tuple[float, ...],
               vel_std: np.ndarray | tuple[float, ...], acc_std: np.ndarray | tuple[float, ...],
               latin: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Seeded states in a box around home: poses spread over it, rates and accelerations normal.

    The poses are uniform in ``home +- half_widths`` (``latin=False``) or a Latin hypercube
    over the box (``latin=True``: each coordinate's range is cut into ``n`` equal strata and
    every stratum holds exactly one sample, a space-filling design). Rates and accelerations
    are drawn independently of the pose, normal with the given standard deviations, so that
    no pose carries a systematic acceleration. Poses first, then rates, then accelerations
    from one generator. Every pose is checked against the workspace.

    Args:
        robot: The robot (its home pose is the box centre).
        n: Number of states, >= 1.
        seed: Seed of the generator.
        half_widths: Half-width of the box per coordinate (5,) [m, rad].
        vel_std: Standard deviation of the task rates (5,) [m/s, rad/s].
        acc_std: Standard deviation of the task accelerations (5,) [m/s^2, rad/s^2].
        latin: Latin hypercube instead of independent uniform poses.

    Returns:
        ``(pose, vel, acc)``, each of shape (n, 5).

    Raises:
        InputError: On a count < 1 or a vector that is not 5 finite values >= 0.
        WorkspaceError: If a pose of the box is outside the workspace.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise InputError(f"box states: expected a count >= 1, got {n!r}")
    vectors = {}
    for key, value in (("half_widths", half_widths), ("vel_std", vel_std),
                       ("acc_std", acc_std)):
        v = np.asarray(value, dtype=float)
        if v.shape != (5,) or not np.all(np.isfinite(v)) or np.any(v < 0):
            raise InputError(f"box states: {key} must be 5 finite values >= 0 (x, y, z, alpha, "
                             f"beta), got {value!r}")
        vectors[key] = v
    rng = np.random.default_rng(seed)
    if latin:
        strata = np.column_stack([rng.permutation(int(n)) for _ in range(5)])
        unit = 2.0 * (strata + rng.uniform(size=(int(n), 5))) / n - 1.0
    else:
        unit = rng.uniform(-1.0, 1.0, (int(n), 5))
    pose = robot.home_pose + unit * vectors["half_widths"]
    vel = rng.normal(size=(int(n), 5)) * vectors["vel_std"]
    acc = rng.normal(size=(int(n), 5)) * vectors["acc_std"]
    robot.check_workspace(pose)
    return pose, vel, acc


def random_states(robot: Robot, n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Seeded random (pose, vel, acc) in the box around home, each of shape (n, 5).

    Poses uniform within :data:`RANDOM_POSE_BOX` of home, rates and accelerations normal with
    :data:`RANDOM_VEL_STD` and :data:`RANDOM_ACC_STD`: the states of the dynamics cross-checks
    (``pusupu check``, the tests, the benchmarks).

    Args:
        robot: The robot (its home pose is the box centre).
        n: Number of states, >= 1.
        seed: Seed of the generator.

    Raises:
        SettingError: ``n`` not an integer >= 1 or ``seed`` not an integer >= 0 (named).
    """
    n = _N_STATES.check(n)
    seed = _SEED.check(seed)
    rng = np.random.default_rng(seed)
    pose = robot.home_pose + rng.uniform(-1.0, 1.0, (n, 5)) * np.asarray(RANDOM_POSE_BOX)
    vel = rng.normal(size=(n, 5)) * np.asarray(RANDOM_VEL_STD)
    acc = rng.normal(size=(n, 5)) * np.asarray(RANDOM_ACC_STD)
    return pose, vel, acc
